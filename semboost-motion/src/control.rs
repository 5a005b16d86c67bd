//! Spatial control targets (issue #40): where joints of a motion should be, in the world, at
//! some frames — OmniControl's hint (`(T, 22, 3)` joint positions in metres, NaN = free; a NaN
//! y beside finite x/z leaves the height free), with a pelvis trajectory (`(T, 2)` x/z or
//! `(T, 3)` x/y/z) as the common case. Sparse waypoints are a trajectory with few rows set.
//!
//! Targets are checked against what a body can do before anything is generated: a pelvis faster
//! than a sprinter between two of its targets, a joint farther from a pelvis target of the same
//! frame than the limbs reach, a joint below the floor, are errors naming the frames.

use glam::Vec3;

use crate::kinematics::two_bone_ik;
use crate::limits::MAX_ABS_COORD_M;
use crate::skeleton::{
    joint, target_bone_length, FPS, JOINTS, JOINT_NAMES, PARENTS, TARGET_OFFSETS,
};

/// Fastest pelvis speed between two targets (m/s): a sprinter's peak is ~12.4 m/s.
pub const MAX_PELVIS_SPEED_MPS: f32 = 12.5;
/// Fastest speed of any other joint between two of its targets (m/s): a hand in a throw or a
/// punch peaks at ~15–20 m/s.
pub const MAX_JOINT_SPEED_MPS: f32 = 25.0;
/// Frames over which a keyframe's correction fades out on either side (0.5 s at 20 fps), so a
/// hand pulled to a target at frame 60 moves there and back instead of jumping for one frame.
pub const KEYFRAME_FADE_FRAMES: usize = 10;
/// A target missed by more than this (m) is reported ([`ControlErrors::warning`]).
pub const MISSED_TARGET_M: f64 = 0.02;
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
    #[error("frame {frame}, joint {joint}: a target has finite x and z (y may be NaN: height free) or is all NaN (free), got {values:?}")]
    PartialTarget {
        frame: usize,
        joint: &'static str,
        values: [f32; 3],
    },
    #[error("no target is set: every row is NaN")]
    Empty,
    #[error("frame {frame}, joint {joint}: {value} m is beyond the ±{MAX_ABS_COORD_M} m a motion may span (a target in another unit?)")]
    OutOfBounds {
        frame: usize,
        joint: &'static str,
        value: f32,
    },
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

/// How far joints are from their targets.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlErrors {
    /// Targets compared.
    pub count: usize,
    /// Mean distance (m) over them.
    pub mean_m: f64,
    /// Largest distance (m).
    pub max_m: f64,
    /// Frame and joint of the largest distance.
    pub worst: Option<(usize, usize)>,
}

impl ControlErrors {
    /// A warning naming the worst target when it was missed by more than [`MISSED_TARGET_M`]
    /// (a limb that cannot reach it from where the body stands).
    pub fn warning(&self) -> Option<String> {
        let (frame, j) = self.worst?;
        (self.max_m > MISSED_TARGET_M).then(|| {
            format!(
                "{} at frame {frame} is {:.1} cm from its target: the body cannot reach it from where it stands (targets are met within {:.0} cm otherwise)",
                JOINT_NAMES[j],
                100.0 * self.max_m,
                100.0 * MISSED_TARGET_M
            )
        })
    }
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
        if !matches!(shape.len(), 2 | 3) {
            return Err(ControlError::Shape(shape.to_vec()));
        }
        let width: usize = shape[1..].iter().product();
        if let Some(i) = data.iter().position(|v| v.abs() > MAX_ABS_COORD_M) {
            let joint = if shape.len() == 3 {
                (i % width) / 3
            } else {
                joint::PELVIS
            };
            return Err(ControlError::OutOfBounds {
                frame: i / width.max(1),
                joint: JOINT_NAMES[joint],
                value: data[i],
            });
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

    /// Targets from a function of (frame, joint), for `frames` frames.
    pub fn from_fn(frames: usize, target: impl Fn(usize, usize) -> Option<Target>) -> Self {
        Self {
            targets: (0..frames)
                .map(|t| std::array::from_fn(|j| target(t, j)))
                .collect(),
        }
    }

    /// The targets as `--control` takes them: `(T, 22, 3)` values, NaN where free (a free
    /// height is a NaN y beside finite x/z).
    pub fn to_array(&self) -> Vec<f32> {
        self.targets
            .iter()
            .flat_map(|f| f.iter())
            .flat_map(|t| match t {
                Some(t) => [t.x, t.y.unwrap_or(f32::NAN), t.z],
                None => [f32::NAN; 3],
            })
            .collect()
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

    /// Distances between each target and the joint in `joints` (a free height is not
    /// compared: a ground trajectory measures x/z only). Frames past `joints` are not compared.
    pub fn errors(&self, joints: &[[Vec3; JOINTS]]) -> ControlErrors {
        let mut e = ControlErrors::default();
        for (t, (frame, targets)) in joints.iter().zip(&self.targets).enumerate() {
            for (j, (p, target)) in frame.iter().zip(targets).enumerate() {
                let Some(goal) = target else { continue };
                let goal = Vec3::new(goal.x, goal.y.unwrap_or(p.y), goal.z);
                let d = (*p - goal).length() as f64;
                e.count += 1;
                e.mean_m += d;
                if e.worst.is_none() || d > e.max_m {
                    e.max_m = d;
                    e.worst = Some((t, j));
                }
            }
        }
        if e.count > 0 {
            e.mean_m /= e.count as f64;
        }
        e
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

/// Limbs whose end is placed by two-bone IK from the joint two above it: `[root, middle, end]`
/// (shoulder–elbow–wrist, hip–knee–ankle), so a target on the end moves the limb, not one joint.
const LIMBS: [[usize; 3]; 4] = [
    [joint::LEFT_SHOULDER, joint::LEFT_ELBOW, joint::LEFT_WRIST],
    [
        joint::RIGHT_SHOULDER,
        joint::RIGHT_ELBOW,
        joint::RIGHT_WRIST,
    ],
    [joint::LEFT_HIP, joint::LEFT_KNEE, joint::LEFT_ANKLE],
    [joint::RIGHT_HIP, joint::RIGHT_KNEE, joint::RIGHT_ANKLE],
];

/// Moves `joints` onto `targets` (same coordinates): at each target frame the joint is where the
/// target says (a free height left as it is), and the correction fades out over
/// [`KEYFRAME_FADE_FRAMES`] on either side — interpolated between two targets of the joint that
/// close. A pelvis target moves the whole body; a wrist or ankle target moves its limb by
/// two-bone IK (elbow / knee in its own bend plane) and the joints below it with it; any other
/// joint moves with the joints below it.
///
/// # Shapes
/// `joints`: (T, 22), T ≥ `targets.frames()` or not (frames beyond either are left alone).
pub fn reach_targets(joints: &mut [[Vec3; JOINTS]], targets: &ControlTargets) {
    let frames = joints.len().min(targets.frames());
    // The pelvis first: it moves everything, the other joints' corrections are measured after.
    for j in std::iter::once(joint::PELVIS).chain(1..JOINTS) {
        let keys: Vec<(usize, Vec3)> = (0..frames)
            .filter_map(|t| {
                let p = targets.get(t, j)?;
                let now = joints[t][j];
                Some((t, Vec3::new(p.x, p.y.unwrap_or(now.y), p.z) - now))
            })
            .collect();
        if keys.is_empty() {
            continue;
        }
        for (t, frame) in joints.iter_mut().enumerate().take(frames) {
            if let Some(delta) = faded_correction(&keys, t) {
                move_joint(frame, j, delta);
            }
        }
    }
}

/// The correction at frame `t` from the keyframes' corrections `keys` (sorted by frame).
fn faded_correction(keys: &[(usize, Vec3)], t: usize) -> Option<Vec3> {
    let fade = KEYFRAME_FADE_FRAMES;
    let next = keys.partition_point(|(k, _)| *k < t);
    let after = keys.get(next);
    let before = next.checked_sub(1).map(|i| keys[i]);
    match (before, after) {
        (_, Some(&(k, d))) if k == t => Some(d),
        (Some((a, da)), Some(&(b, db))) if b - a <= 2 * fade => {
            Some(da.lerp(db, (t - a) as f32 / (b - a) as f32))
        }
        _ => {
            let near = [before, after.copied()]
                .into_iter()
                .flatten()
                .min_by_key(|(k, _)| k.abs_diff(t))?;
            let d = near.0.abs_diff(t);
            (d < fade).then(|| {
                let w = 0.5 * (1.0 + (std::f32::consts::PI * d as f32 / fade as f32).cos());
                near.1 * w
            })
        }
    }
}

/// Moves joint `j` of `frame` by `delta` (module docs of [`reach_targets`]).
fn move_joint(frame: &mut [Vec3; JOINTS], j: usize, delta: Vec3) {
    if j == joint::PELVIS {
        frame.iter_mut().for_each(|p| *p += delta);
        return;
    }
    let before = frame[j];
    if let Some(&[root, middle, end]) = LIMBS.iter().find(|l| l[2] == j) {
        let (upper, lower) = (target_bone_length(middle), target_bone_length(end));
        let (m, e) = two_bone_ik(frame[root], frame[middle], before + delta, upper, lower);
        frame[middle] = m;
        frame[end] = e;
    } else {
        frame[j] = before + delta;
    }
    let moved = frame[j] - before;
    for d in descendants(j) {
        frame[d] += moved;
    }
}

/// Joints below `j` in the skeleton.
fn descendants(j: usize) -> Vec<usize> {
    (0..JOINTS)
        .filter(|&d| {
            let mut n = d;
            while let Ok(p) = usize::try_from(PARENTS[n]) {
                if p == j {
                    return true;
                }
                n = p;
            }
            false
        })
        .collect()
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

/// A target from three values: all NaN is free, finite x/z a target whose height is free when y
/// is NaN (always, for a `ground` trajectory of x/z only).
fn target(values: [f32; 3], ground: bool) -> Result<Option<Target>, [f32; 3]> {
    let [x, y, z] = values;
    if values.iter().all(|v| v.is_nan()) {
        return Ok(None);
    }
    let free_height = ground || y.is_nan();
    if !(x.is_finite() && z.is_finite() && (free_height || y.is_finite())) {
        return Err(values);
    }
    Ok(Some(Target {
        x,
        y: (!free_height).then_some(y),
        z,
    }))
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
            ControlTargets::from_array(&[1, 3], &[0.0, 1.0, f32::NAN]),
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
    fn targets_are_reached_and_fade_out() {
        let rest = crate::kinematics::forward_kinematics_frame(
            &[glam::Quat::IDENTITY; JOINTS],
            Vec3::new(0.0, 0.95, 0.0),
            &TARGET_OFFSETS,
        );
        let mut joints = vec![rest; 30];
        let mut data = vec![f32::NAN; 30 * JOINTS * 3];
        let goal = rest[joint::RIGHT_WRIST] + Vec3::new(0.1, 0.3, 0.2);
        data[(15 * JOINTS + joint::RIGHT_WRIST) * 3..][..3].copy_from_slice(&goal.to_array());
        let targets = ControlTargets::from_array(&[30, JOINTS, 3], &data).unwrap();
        reach_targets(&mut joints, &targets);
        assert!((joints[15][joint::RIGHT_WRIST] - goal).length() < 1e-4);
        // The elbow moved with it and the forearm kept its length.
        let forearm = joints[15][joint::RIGHT_WRIST] - joints[15][joint::RIGHT_ELBOW];
        assert!((forearm.length() - target_bone_length(joint::RIGHT_WRIST)).abs() < 1e-4);
        assert!(joints[10][joint::RIGHT_WRIST].y > rest[joint::RIGHT_WRIST].y);
        assert_eq!(joints[0], rest);
        assert_eq!(joints[29], rest);
    }

    #[test]
    fn a_wrist_reaches_about_a_metre() {
        let reach = reach_from_pelvis(joint::LEFT_WRIST);
        assert!((0.7..1.2).contains(&reach), "{reach}");
    }
}
