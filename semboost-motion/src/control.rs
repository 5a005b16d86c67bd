//! Spatial control targets (issue #40): where joints of a motion should be, in the world, at
//! some frames — OmniControl's hint (`(T, 22, 3)` joint positions in metres, NaN = free), with
//! a pelvis trajectory (`(T, 2)` x/z or `(T, 3)` x/y/z) as the common case. Sparse waypoints
//! are a trajectory with few rows set.
//!
//! Targets are checked against what a body can do before anything is generated: a pelvis faster
//! than a sprinter between two of its targets, a joint farther from a pelvis target of the same
//! frame than the limbs reach, a joint below the floor, are errors naming the frames.

use glam::Vec3;

use crate::skeleton::{joint, FPS, JOINTS, JOINT_NAMES, PARENTS, TARGET_OFFSETS};

/// Fastest pelvis speed between two targets (m/s): a sprinter's peak is ~12.4 m/s.
pub const MAX_PELVIS_SPEED_MPS: f32 = 12.5;
/// Fastest speed of any other joint between two of its targets (m/s): a hand in a throw or a
/// punch peaks at ~15–20 m/s.
pub const MAX_JOINT_SPEED_MPS: f32 = 25.0;
/// Slack (m) on the reach of a limb from the pelvis (the skeleton's bone lengths summed), for
/// bodies a little larger than the target skeleton.
pub const REACH_SLACK_M: f32 = 0.1;
/// Lowest height (m) a target may have: the floor is y = 0, a foot joint sits a few cm above it.
pub const MIN_TARGET_HEIGHT_M: f32 = -0.05;

/// One target: a world position, the height free when `y` is `None` (a ground trajectory).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    pub x: f32,
    pub y: Option<f32>,
    pub z: f32,
}

/// Why control targets cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error("a trajectory is (T, 2) pelvis x/z or (T, 3) x/y/z and control targets are (T, 22, 3), in metres; got shape {0:?}")]
    Shape(Vec<usize>),
    #[error("frame {frame}, joint {joint}: a target has all three coordinates or none (NaN), got {values:?}")]
    PartialTarget {
        frame: usize,
        joint: &'static str,
        values: [f32; 3],
    },
    #[error("no target is set: every row is NaN")]
    Empty,
    #[error("{joint} would move {speed:.1} m/s between its targets at frames {from} and {to}; a body manages at most {limit} m/s")]
    TooFast {
        joint: &'static str,
        from: usize,
        to: usize,
        speed: f32,
        limit: f32,
    },
    #[error("frame {frame}: {joint} is {distance:.2} m from the pelvis target, farther than the limbs reach ({reach:.2} m)")]
    OutOfReach {
        joint: &'static str,
        frame: usize,
        distance: f32,
        reach: f32,
    },
    #[error("frame {frame}: {joint}'s target is at y = {y:.2} m, below the floor (y = 0)")]
    BelowFloor {
        joint: &'static str,
        frame: usize,
        y: f32,
    },
}

/// Targets per frame and joint.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlTargets {
    targets: Vec<[Option<Target>; JOINTS]>,
}

impl ControlTargets {
    /// From an array: `(T, 2)` / `(T, 3)` pelvis trajectory or `(T, 22, 3)` joint targets
    /// (row-major `data`), NaN rows free.
    pub fn from_array(shape: &[usize], data: &[f32]) -> Result<Self, ControlError> {
        if data.len() != shape.iter().product::<usize>() {
            return Err(ControlError::Shape(shape.to_vec()));
        }
        let targets = match *shape {
            [frames, 2] | [frames, 3] if frames > 0 => {
                let width = shape[1];
                (0..frames)
                    .map(|t| {
                        let row = &data[t * width..(t + 1) * width];
                        let values = match width {
                            2 => [row[0], f32::NAN, row[1]],
                            _ => [row[0], row[1], row[2]],
                        };
                        let mut frame = [None; JOINTS];
                        frame[joint::PELVIS] = target(values, width == 2)
                            .map_err(|values| partial(t, joint::PELVIS, values))?;
                        Ok(frame)
                    })
                    .collect::<Result<Vec<_>, _>>()?
            }
            [frames, JOINTS, 3] if frames > 0 => (0..frames)
                .map(|t| {
                    let mut frame = [None; JOINTS];
                    for (j, slot) in frame.iter_mut().enumerate() {
                        let k = (t * JOINTS + j) * 3;
                        let values = [data[k], data[k + 1], data[k + 2]];
                        *slot = target(values, false).map_err(|v| partial(t, j, v))?;
                    }
                    Ok(frame)
                })
                .collect::<Result<Vec<_>, _>>()?,
            _ => return Err(ControlError::Shape(shape.to_vec())),
        };
        let targets = Self { targets };
        if targets.count() == 0 {
            return Err(ControlError::Empty);
        }
        Ok(targets)
    }

    /// A pelvis trajectory from ground points (x, z) per frame (`None` = free).
    pub fn trajectory(points: &[Option<[f32; 2]>]) -> Self {
        let targets = points
            .iter()
            .map(|p| {
                let mut frame = [None; JOINTS];
                frame[joint::PELVIS] = p.map(|[x, z]| Target { x, y: None, z });
                frame
            })
            .collect();
        Self { targets }
    }

    /// Frames the targets span (the motion's length unless given otherwise).
    pub fn frames(&self) -> usize {
        self.targets.len()
    }

    /// The target of joint `j` at frame `t`.
    pub fn get(&self, t: usize, j: usize) -> Option<Target> {
        self.targets.get(t).and_then(|f| f[j])
    }

    /// How many (frame, joint) targets are set.
    pub fn count(&self) -> usize {
        self.targets
            .iter()
            .flatten()
            .filter(|t| t.is_some())
            .count()
    }

    /// Whether any joint other than the pelvis has a target.
    pub fn has_joint_targets(&self) -> bool {
        self.targets
            .iter()
            .any(|f| f.iter().skip(1).any(Option::is_some))
    }

    /// The same targets over `frames` frames (cut, or padded with free frames).
    pub fn with_frames(mut self, frames: usize) -> Self {
        self.targets.resize(frames, [None; JOINTS]);
        self
    }

    /// Errors when a body cannot follow the targets (module docs).
    pub fn check_reachable(&self) -> Result<(), ControlError> {
        for j in 0..JOINTS {
            self.check_speed(j)?;
        }
        for (t, frame) in self.targets.iter().enumerate() {
            for (j, target) in frame.iter().enumerate() {
                if let Some(y) = target.and_then(|p| p.y) {
                    if y < MIN_TARGET_HEIGHT_M {
                        return Err(ControlError::BelowFloor {
                            joint: JOINT_NAMES[j],
                            frame: t,
                            y,
                        });
                    }
                }
            }
            let Some(pelvis) = frame[joint::PELVIS] else {
                continue;
            };
            for j in 1..JOINTS {
                let Some(p) = frame[j] else { continue };
                let horizontal = Vec3::new(p.x - pelvis.x, 0.0, p.z - pelvis.z);
                let offset = match (p.y, pelvis.y) {
                    (Some(a), Some(b)) => horizontal + Vec3::Y * (a - b),
                    _ => horizontal,
                };
                let reach = reach_from_pelvis(j) + REACH_SLACK_M;
                if offset.length() > reach {
                    return Err(ControlError::OutOfReach {
                        joint: JOINT_NAMES[j],
                        frame: t,
                        distance: offset.length(),
                        reach,
                    });
                }
            }
        }
        Ok(())
    }

    fn check_speed(&self, j: usize) -> Result<(), ControlError> {
        let limit = if j == joint::PELVIS {
            MAX_PELVIS_SPEED_MPS
        } else {
            MAX_JOINT_SPEED_MPS
        };
        let set: Vec<(usize, Target)> = (0..self.frames())
            .filter_map(|t| self.get(t, j).map(|p| (t, p)))
            .collect();
        for w in set.windows(2) {
            let ((a, p), (b, q)) = (w[0], w[1]);
            let dy = match (p.y, q.y) {
                (Some(u), Some(v)) => v - u,
                _ => 0.0,
            };
            let distance = Vec3::new(q.x - p.x, dy, q.z - p.z).length();
            let speed = distance * FPS / (b - a) as f32;
            if speed > limit {
                return Err(ControlError::TooFast {
                    joint: JOINT_NAMES[j],
                    from: a,
                    to: b,
                    speed,
                    limit,
                });
            }
        }
        Ok(())
    }
}

/// The skeleton's bone lengths from the pelvis to `j`, summed (the farthest `j` can be from the
/// pelvis with every joint straight).
pub fn reach_from_pelvis(j: usize) -> f32 {
    let mut reach = 0.0;
    let mut n = j;
    while n != joint::PELVIS {
        let [x, y, z] = TARGET_OFFSETS[n];
        reach += (x * x + y * y + z * z).sqrt();
        n = PARENTS[n] as usize;
    }
    reach
}

/// A target from three values: all NaN is free, all finite is a target (`ground`: y is free).
fn target(values: [f32; 3], ground: bool) -> Result<Option<Target>, [f32; 3]> {
    let [x, y, z] = values;
    let set = |v: f32| v.is_finite();
    match (set(x), set(y) || ground, set(z)) {
        (true, true, true) => Ok(Some(Target {
            x,
            y: (!ground).then_some(y),
            z,
        })),
        _ if values.iter().all(|v| v.is_nan()) => Ok(None),
        _ => Err(values),
    }
}

fn partial(frame: usize, j: usize, values: [f32; 3]) -> ControlError {
    ControlError::PartialTarget {
        frame,
        joint: JOINT_NAMES[j],
        values,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectories_and_joint_targets_read_with_nan_as_free() {
        let data = [0.0, 0.0, f32::NAN, f32::NAN, 1.0, 2.0];
        let c = ControlTargets::from_array(&[3, 2], &data).unwrap();
        assert_eq!(c.count(), 2);
        assert_eq!(c.get(2, 0).unwrap().z, 2.0);
        assert!(c.get(1, 0).is_none() && !c.has_joint_targets());
        let mut joints = vec![f32::NAN; 2 * JOINTS * 3];
        joints[(JOINTS + joint::RIGHT_WRIST) * 3..][..3].copy_from_slice(&[0.3, 1.2, 0.4]);
        let c = ControlTargets::from_array(&[2, JOINTS, 3], &joints).unwrap();
        assert!(c.has_joint_targets());
        assert_eq!(c.get(1, joint::RIGHT_WRIST).unwrap().y, Some(1.2));
    }

    #[test]
    fn impossible_targets_name_the_frames() {
        crate::assert_err!(
            ControlTargets::from_array(&[2, 4], &[0.0; 8]),
            Err(ControlError::Shape(_))
        );
        crate::assert_err!(
            ControlTargets::from_array(&[1, 3], &[0.0, f32::NAN, 1.0]),
            Err(ControlError::PartialTarget { frame: 0, .. })
        );
        crate::assert_err!(
            ControlTargets::from_array(&[1, 2], &[f32::NAN; 2]),
            Err(ControlError::Empty)
        );
        // 2 m in one frame at 20 fps is 40 m/s.
        let sprint = ControlTargets::trajectory(&[Some([0.0, 0.0]), None, Some([0.0, 4.0])]);
        crate::assert_err!(
            sprint.check_reachable(),
            Err(ControlError::TooFast { from: 0, to: 2, .. })
        );
        let walk = ControlTargets::trajectory(&[Some([0.0, 0.0]), None, Some([0.0, 0.1])]);
        assert!(walk.check_reachable().is_ok());
        let mut far = vec![f32::NAN; JOINTS * 3];
        far[..3].copy_from_slice(&[0.0, 0.9, 0.0]);
        far[joint::LEFT_WRIST * 3..][..3].copy_from_slice(&[2.0, 0.9, 0.0]);
        let far = ControlTargets::from_array(&[1, JOINTS, 3], &far).unwrap();
        crate::assert_err!(
            far.check_reachable(),
            Err(ControlError::OutOfReach { frame: 0, .. })
        );
    }

    #[test]
    fn a_wrist_reaches_about_a_metre() {
        let reach = reach_from_pelvis(joint::LEFT_WRIST);
        assert!((0.7..1.2).contains(&reach), "{reach}");
    }
}
