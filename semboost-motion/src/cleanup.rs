//! Foot-contact cleanup of generated joints (issue #22): what an animator does before using a
//! diffusion model's output, in six steps on the recovered `(T, 22, 3)` joints.
//!
//! 1. **Temporal smoothing** (Gaussian, σ = 1 frame = 0.05 s): a diffusion sample carries
//!    frame-to-frame jitter of a few centimetres that reads as trembling feet and hands. A
//!    Gaussian of σ frames keeps exp(−2π²σ²(f/20 Hz)²) of a motion at f Hz: with σ = 1 that is
//!    82 % of a 2 Hz wave's swing and of a step's rhythm, under 2 % of the 10 Hz alternation of
//!    frame jitter. (σ = 2, the first choice, kept 45 % of a wave: a fine-tuned model's
//!    5–12 swings per wave became 0–3, under the yardstick's three.)
//! 2. **Bone lengths**: each bone is set back to the skeleton's length along its own direction
//!    (root outward), since `recover_from_ric` positions do not enforce them.
//! 3. **Planted feet**: a foot joint near its lowest height (within 5 cm of its 5th percentile,
//!    the motion's own floor) that moves less than 4.5 cm in a frame is taken to be in contact,
//!    like HumanML3D's foot-contact rule (height and velocity thresholds); the whole body is then
//!    shifted horizontally by the opposite of the planted feet's mean slide, so a planted foot
//!    stays where it was put and the body's travel comes from pushing off it.
//! 4. **Floor level**: the whole motion is moved up or down by one offset so that its floor (the
//!    toes' 5th-percentile height) is y = 0.
//! 5. **Foot lock**: a foot (ankle and toe) near its lowest height is held where it touched down
//!    — the standard foot-locking step of animation clean-up — and the leg is re-solved by
//!    two-bone IK (the knee stays in its own bend plane). The hold ends when the foot rises, or
//!    when the hip moves beyond the leg's reach (the foot is then free for
//!    [`LOCK_BLEND_FRAMES`] frames: a step). Between two holds the foot swings from one to the
//!    next, leaving and landing at rest and lifted on the way, with the model's own swing shape
//!    laid over the straight line (a foot that moves is in the air; see `swing`); after the
//!    last hold it blends back to the model's path over [`LOCK_BLEND_FRAMES`] frames. Without
//!    the swing, a backward walk's feet came down still sliding ~2 m/s within 5 cm of the floor
//!    and skated 2.5× the real clips' speed (models/TRAINING.md, "Changelog").
//! 6. **Floor contact**: a frame whose lowest foot joint is still below y = 0 is lifted onto the
//!    floor.
//!
//! `semboost generate` applies it to every joint output (not to `--features`); `--raw-joints`
//! turns it off. models/TRAINING.md reports the shipped model's numbers both ways.

use glam::{DVec3, Vec3};

use crate::kinematics::two_bone_ik;
use crate::skeleton::{target_bone_length, JOINTS, PARENTS};
use crate::smoothing::gaussian_filter1d_nearest;

/// Foot joints: left ankle, left toe, right ankle, right toe (HumanML3D indices).
pub const FOOT_JOINTS: [usize; 4] = [7, 10, 8, 11];
/// Leg chains `[hip, knee, ankle, toe]`, left then right.
const LEGS: [[usize; 4]; 2] = [[1, 4, 7, 10], [2, 5, 8, 11]];
/// Frames over which a released foot blends from where it was held back to the model's path.
pub const LOCK_BLEND_FRAMES: usize = 4;
/// Share of the leg's length beyond which a held foot is released for a step.
const REACH_SHARE: f32 = 0.995;
/// Apex (m) of the lift a foot makes on its way from one hold to the next, or back to the model's
/// path (a walk's swing clears the floor by about this much)…
const STEP_LIFT_M: f32 = 0.06;
/// …and at most this share of the step's horizontal length (a 4 cm shuffle lifts 2 cm)…
const STEP_LIFT_PER_STEP: f32 = 0.5;
/// …reached (smoothstep) this many frames after a foot leaves a hold and kept until as many before
/// it lands.
const STEP_LIFT_RAMP_FRAMES: usize = 2;

/// Settings of [`clean_up`].
#[derive(Clone, Debug, PartialEq)]
pub struct CleanupConfig {
    /// Gaussian σ of the temporal smoothing, frames (0 = none).
    pub smooth_sigma_frames: f32,
    /// Reset bone lengths to the skeleton's.
    pub fix_bones: bool,
    /// A foot joint this close (m) to its lowest height may be in contact.
    pub contact_height_m: f32,
    /// …and moves less than this (m) from one frame to the next.
    pub contact_step_m: f32,
    /// Shift the body against the planted feet's slide (step 3). Off for a motion that must stay
    /// on a trajectory (spatial control): the shift moves the pelvis off it.
    pub pin_feet: bool,
    /// Hold feet in place while they touch the floor (IK foot lock).
    pub lock_feet: bool,
    /// Lift frames whose feet are below the floor.
    pub fix_floor: bool,
}

impl Default for CleanupConfig {
    fn default() -> Self {
        Self {
            smooth_sigma_frames: 1.0,
            fix_bones: true,
            contact_height_m: 0.05,
            contact_step_m: 0.045,
            pin_feet: true,
            lock_feet: true,
            fix_floor: true,
        }
    }
}

/// What [`clean_up`] changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CleanupReport {
    /// Frame pairs with at least one foot joint in contact.
    pub contact_frames: usize,
    /// Total horizontal shift applied to the last frame (m).
    pub final_shift_m: f32,
    /// Height (m) by which the whole motion was raised (negative: lowered) onto the floor.
    pub floor_offset_m: f32,
    /// Largest lift of one frame onto the floor after that (m).
    pub max_lift_m: f32,
}

/// Cleans `joints` in place (see the module docs); a motion shorter than 2 frames is left as is.
pub fn clean_up(joints: &mut [[Vec3; JOINTS]], config: &CleanupConfig) -> CleanupReport {
    if joints.len() < 2 {
        return CleanupReport::default();
    }
    if config.smooth_sigma_frames > 0.0 {
        smooth(joints, config.smooth_sigma_frames);
    }
    if config.fix_bones {
        for frame in joints.iter_mut() {
            fix_bone_lengths(frame);
        }
    }
    let contacts = foot_contacts(joints, config);
    let mut report = CleanupReport {
        contact_frames: contacts.iter().filter(|c| c.iter().any(|&x| x)).count(),
        ..CleanupReport::default()
    };
    if config.pin_feet {
        report.final_shift_m = pin_planted_feet(joints, &contacts);
    }
    if config.fix_floor {
        report.floor_offset_m = settle_on_floor(joints);
    }
    if config.lock_feet {
        lock_feet(joints, config);
    }
    if config.fix_floor {
        report.max_lift_m = lift_onto_floor(joints);
    }
    report
}

/// Step 5 alone: holds each foot where it touched down and re-solves the legs by two-bone IK;
/// the pelvis and everything above the hips stay where they are (spatial control runs it
/// after putting the pelvis on its trajectory).
pub fn lock_feet(joints: &mut [[Vec3; JOINTS]], config: &CleanupConfig) {
    if joints.len() < 2 {
        return;
    }
    for leg in LEGS {
        lock_foot(joints, leg, config.contact_height_m);
    }
}

/// Gaussian smoothing of every joint's path.
fn smooth(joints: &mut [[Vec3; JOINTS]], sigma: f32) {
    for j in 0..JOINTS {
        let path: Vec<DVec3> = joints.iter().map(|f| f[j].as_dvec3()).collect();
        for (frame, p) in joints
            .iter_mut()
            .zip(gaussian_filter1d_nearest(&path, sigma as f64))
        {
            frame[j] = p.as_vec3();
        }
    }
}

/// Each bone back to the skeleton's length along its current direction, root outward (a parent
/// always precedes its child in HumanML3D's joint order).
fn fix_bone_lengths(frame: &mut [Vec3; JOINTS]) {
    let original = *frame;
    for j in 1..JOINTS {
        let parent = PARENTS[j] as usize;
        let dir = (original[j] - original[parent]).normalize_or_zero();
        frame[j] = frame[parent] + dir * target_bone_length(j);
    }
}

/// `contacts[t][k]`: foot joint `FOOT_JOINTS[k]` planted from frame `t` to `t + 1`.
fn foot_contacts(joints: &[[Vec3; JOINTS]], config: &CleanupConfig) -> Vec<[bool; 4]> {
    let floors = FOOT_JOINTS.map(|j| lowest_height(joints, j));
    joints
        .windows(2)
        .map(|pair| {
            std::array::from_fn(|k| {
                let j = FOOT_JOINTS[k];
                let low = |f: &[Vec3; JOINTS]| f[j].y - floors[k] < config.contact_height_m;
                let step = horizontal(pair[1][j] - pair[0][j]).length();
                low(&pair[0]) && low(&pair[1]) && step < config.contact_step_m
            })
        })
        .collect()
}

/// The 5th percentile of joint `j`'s height (its resting height on the motion's floor).
fn lowest_height(joints: &[[Vec3; JOINTS]], j: usize) -> f32 {
    let mut ys: Vec<f32> = joints.iter().map(|f| f[j].y).collect();
    ys.sort_by(f32::total_cmp);
    ys[(ys.len() - 1) * 5 / 100]
}

fn horizontal(v: Vec3) -> Vec3 {
    Vec3::new(v.x, 0.0, v.z)
}

/// Shifts every frame by the opposite of the planted feet's accumulated slide; returns the length
/// of the last frame's shift.
fn pin_planted_feet(joints: &mut [[Vec3; JOINTS]], contacts: &[[bool; 4]]) -> f32 {
    let original = joints.to_vec();
    let mut shift = Vec3::ZERO;
    for (t, planted) in contacts.iter().enumerate() {
        let slides: Vec<Vec3> = (0..4)
            .filter(|&k| planted[k])
            .map(|k| horizontal(original[t + 1][FOOT_JOINTS[k]] - original[t][FOOT_JOINTS[k]]))
            .collect();
        if !slides.is_empty() {
            shift -= slides.iter().copied().sum::<Vec3>() / slides.len() as f32;
        }
        for p in joints[t + 1].iter_mut() {
            *p += shift;
        }
    }
    shift.length()
}

/// A run of frames `start..=end` over which a foot's ankle and toe are held at one place.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Hold {
    start: usize,
    end: usize,
    ankle: Vec3,
    toe: Vec3,
}

/// Holds the foot of `leg` (`[hip, knee, ankle, toe]`) where it touched down while it stays near
/// its lowest height, moves it between holds by [`swing`], and re-solves the knee by two-bone IK.
fn lock_foot(joints: &mut [[Vec3; JOINTS]], leg: [usize; 4], height: f32) {
    let [hip, knee, ankle, toe] = leg;
    let holds = foot_holds(joints, leg, height);
    let targets = foot_targets(joints, &holds, ankle, toe);
    let (thigh, shin) = (target_bone_length(knee), target_bone_length(ankle));
    for (frame, target) in joints.iter_mut().zip(targets) {
        let Some((a, o)) = target else { continue };
        let (new_knee, new_ankle) = two_bone_ik(frame[hip], frame[knee], a, thigh, shin);
        frame[knee] = new_knee;
        frame[ankle] = new_ankle;
        frame[toe] = toe_position(new_ankle, o, target_bone_length(toe));
    }
}

/// The toe hung from `ankle` towards `target` at the toe bone's `length`, turned up in its
/// vertical plane when that leaves it below the target's height. A swing lifts the ankle and the
/// toe targets by the same amount, but a foot that hangs steeper than the model's, under an ankle
/// that IK stops short, would otherwise brush the floor while it moves (40979ec: a circling
/// model's left toe swept 2 m/s at 3–4 cm, a flat foot under a lifted ankle).
fn toe_position(ankle: Vec3, target: Vec3, length: f32) -> Vec3 {
    let toe = ankle + (target - ankle).normalize_or_zero() * length;
    if toe.y >= target.y {
        return toe;
    }
    let Some(forward) = horizontal(target - ankle).try_normalize() else {
        return toe;
    };
    let rise = ((target.y - ankle.y) / length).clamp(-1.0, 1.0);
    ankle + (forward * (1.0 - rise * rise).sqrt() + Vec3::Y * rise) * length
}

/// Where the foot of `leg` is held: from the frame its ankle and toe both come within `height`
/// of their lowest heights, at that frame's place, until either rises or the hip moves beyond
/// the leg's reach (then the foot is free for [`LOCK_BLEND_FRAMES`] frames: a step).
fn foot_holds(joints: &[[Vec3; JOINTS]], leg: [usize; 4], height: f32) -> Vec<Hold> {
    let [hip, knee, ankle, toe] = leg;
    let floors = [lowest_height(joints, ankle), lowest_height(joints, toe)];
    let low = |f: &[Vec3; JOINTS]| f[ankle].y - floors[0] < height && f[toe].y - floors[1] < height;
    let reach = (target_bone_length(knee) + target_bone_length(ankle)) * REACH_SHARE;
    let mut holds = Vec::new();
    let mut current: Option<Hold> = None;
    let mut stepping = 0;
    for (t, frame) in joints.iter().enumerate() {
        if stepping > 0 {
            stepping -= 1;
            continue;
        }
        let out_of_reach = current.is_some_and(|h| (h.ankle - frame[hip]).length() > reach);
        if !low(frame) || out_of_reach {
            holds.extend(current.take());
            if out_of_reach {
                stepping = LOCK_BLEND_FRAMES;
            }
            continue;
        }
        let hold = current.get_or_insert(Hold {
            start: t,
            end: t,
            ankle: frame[ankle],
            toe: frame[toe],
        });
        hold.end = t;
    }
    holds.extend(current);
    holds
}

/// The (ankle, toe) target of every frame: the hold's place while held, a [`swing`] between two
/// holds, and a [`LOCK_BLEND_FRAMES`]-frame blend back to the model's foot after the last one.
fn foot_targets(
    joints: &[[Vec3; JOINTS]],
    holds: &[Hold],
    ankle: usize,
    toe: usize,
) -> Vec<Option<(Vec3, Vec3)>> {
    let mut out = vec![None; joints.len()];
    for hold in holds {
        for target in &mut out[hold.start..=hold.end] {
            *target = Some((hold.ankle, hold.toe));
        }
    }
    for pair in holds.windows(2) {
        for t in pair[0].end + 1..pair[1].start {
            out[t] = Some(swing(joints, t, &pair[0], &pair[1], ankle, toe));
        }
    }
    if let Some(last) = holds.last() {
        for (b, t) in (last.end + 1..joints.len())
            .take(LOCK_BLEND_FRAMES)
            .enumerate()
        {
            let w = (b + 1) as f32 / (LOCK_BLEND_FRAMES + 1) as f32;
            let lift = Vec3::Y * STEP_LIFT_M * (std::f32::consts::PI * w).sin();
            out[t] = Some((
                last.ankle.lerp(joints[t][ankle], w) + lift,
                last.toe.lerp(joints[t][toe], w) + lift,
            ));
        }
    }
    out
}

/// The foot at frame `t` on its way from hold `from` to hold `to`: it leaves and lands at rest.
///
/// The model's own foot often touches down still moving (a backward walk's heel slides ~2 m/s
/// within 5 cm of the floor), so the foot's progress from one hold to the next follows a
/// minimum-jerk profile (10s³ − 15s⁴ + 6s⁵: no speed at either end) along the straight line
/// between them, plus the model's own departure from its straight line (a kick's reach, the
/// swing's height), faded in and out by sin(πs). The foot clears the higher hold by a lift of up to
/// [`STEP_LIFT_M`] (half the step's length for short steps), reached [`STEP_LIFT_RAMP_FRAMES`]
/// after leaving and kept until as long before landing: a foot that moves is in the air. (A lift
/// of sin(πs) instead left the first and last quarters of a long swing, where a circling
/// model drags a foot along the floor for a second, within 5 cm of it.)
fn swing(
    joints: &[[Vec3; JOINTS]],
    t: usize,
    from: &Hold,
    to: &Hold,
    ankle: usize,
    toe: usize,
) -> (Vec3, Vec3) {
    let (t0, t1) = (from.end, to.start);
    let s = (t - t0) as f32 / (t1 - t0) as f32;
    let progress = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    let bump = (std::f32::consts::PI * s).sin();
    let step = horizontal(to.ankle - from.ankle).length();
    let ramp = ((t - t0).min(t1 - t) as f32 / STEP_LIFT_RAMP_FRAMES as f32).min(1.0);
    let lift = STEP_LIFT_M.min(STEP_LIFT_PER_STEP * step) * ramp * ramp * (3.0 - 2.0 * ramp);
    // The model's sideways departure starts a frame after the lift does and ends a frame before
    // it: the foot leaves and lands vertically instead of sliding its first and last frame.
    let frames_in = (t - t0).min(t1 - t) as f32;
    let airborne =
        ((frames_in - 1.0) / (STEP_LIFT_RAMP_FRAMES as f32 - 1.0).max(1.0)).clamp(0.0, 1.0);
    let place = |j: usize, a0: Vec3, a1: Vec3| {
        let line = a0.lerp(a1, progress);
        let model_line = joints[t0][j].lerp(joints[t1][j], s);
        let departure = (joints[t][j] - model_line) * bump;
        let mut p = line + horizontal(departure) * airborne + Vec3::Y * departure.y;
        // Clear the higher foothold, not the line between them: two holds can differ by a few
        // centimetres, and a foot moving over the floor at the lower one's height skates.
        p.y = p.y.max(a0.y.max(a1.y) + lift);
        p
    };
    (
        place(ankle, from.ankle, to.ankle),
        place(toe, from.toe, to.toe),
    )
}

/// Moves the whole motion up or down so that its floor (the lowest of the foot joints' resting
/// heights, [`lowest_height`]: the toes) is y = 0; returns the offset. One offset for all frames:
/// lifting frame by frame ([`lift_onto_floor`]) by different amounts would also move the planted
/// feet up and down against each other.
fn settle_on_floor(joints: &mut [[Vec3; JOINTS]]) -> f32 {
    let floor = FOOT_JOINTS
        .iter()
        .map(|&j| lowest_height(joints, j))
        .fold(f32::INFINITY, f32::min);
    for p in joints.iter_mut().flat_map(|f| f.iter_mut()) {
        p.y -= floor;
    }
    -floor
}

/// Lifts each frame whose lowest foot joint is below y = 0 onto the floor; returns the largest
/// lift.
fn lift_onto_floor(joints: &mut [[Vec3; JOINTS]]) -> f32 {
    let mut max_lift = 0.0f32;
    for frame in joints.iter_mut() {
        let lowest = FOOT_JOINTS
            .iter()
            .map(|&j| frame[j].y)
            .fold(f32::INFINITY, f32::min);
        if lowest < 0.0 {
            for p in frame.iter_mut() {
                p.y -= lowest;
            }
            max_lift = max_lift.max(-lowest);
        }
    }
    max_lift
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics_frame;
    use crate::skeleton::TARGET_OFFSETS;
    use glam::Quat;

    /// A standing T-pose whose root drifts `drift` m per frame along +X and sinks 2 cm below the
    /// floor, with both feet on the floor the whole time.
    fn sliding_stand(frames: usize, drift: f32) -> Vec<[Vec3; JOINTS]> {
        let rest = forward_kinematics_frame(&[Quat::IDENTITY; JOINTS], Vec3::ZERO, &TARGET_OFFSETS);
        let floor = FOOT_JOINTS
            .iter()
            .map(|&j| rest[j].y)
            .fold(f32::INFINITY, f32::min);
        (0..frames)
            .map(|t| rest.map(|p| p + Vec3::new(drift * t as f32, -floor - 0.02, 0.0)))
            .collect()
    }

    #[test]
    fn planted_feet_stop_sliding_and_rise_onto_the_floor() {
        let mut joints = sliding_stand(40, 0.01);
        let report = clean_up(&mut joints, &CleanupConfig::default());
        for t in 1..joints.len() {
            for &j in &FOOT_JOINTS {
                let slide = horizontal(joints[t][j] - joints[t - 1][j]).length();
                assert!(slide < 1e-4, "frame {t}, joint {j}: {slide}");
            }
        }
        assert_eq!(report.contact_frames, 39);
        assert!((report.final_shift_m - 0.39).abs() < 0.02, "{report:?}");
        // Sunk 2 cm on every frame: one offset raises it all, no frame needs a lift of its own.
        assert!((report.floor_offset_m - 0.02).abs() < 1e-3, "{report:?}");
        assert_eq!(report.max_lift_m, 0.0, "{report:?}");
        let lowest = joints
            .iter()
            .flat_map(|f| FOOT_JOINTS.map(|j| f[j].y))
            .fold(f32::INFINITY, f32::min);
        // On the floor, within the 0.1 % of the leg (0.8 mm) by which IK keeps a straight leg
        // short of full stretch.
        assert!((0.0..1e-3).contains(&lowest), "{lowest}");
    }

    #[test]
    fn fast_moving_feet_are_not_contacts_and_bones_get_their_lengths_back() {
        // 10 cm a frame is a step, not a slide: nothing is pinned.
        let mut joints = sliding_stand(30, 0.1);
        for frame in joints.iter_mut() {
            frame[21] += Vec3::new(0.0, 0.1, 0.0); // stretched right forearm
        }
        let config = CleanupConfig {
            smooth_sigma_frames: 0.0,
            ..CleanupConfig::default()
        };
        let before = joints[29][0];
        let report = clean_up(&mut joints, &config);
        assert_eq!(report.contact_frames, 0);
        assert!((joints[29][0].x - before.x).abs() < 1e-5);
        let forearm = (joints[5][21] - joints[5][PARENTS[21] as usize]).length();
        assert!((forearm - target_bone_length(21)).abs() < 1e-5);
    }

    #[test]
    fn a_skating_foot_is_held_where_it_landed_with_bones_intact() {
        use semboost_synth::action::{Action, Program};
        let program = Program::back_to_back(vec![Action::Idle], vec![40]);
        let mut rng = semboost_synth::clip_rng(3, 0);
        let mut joints = semboost_synth::generate_program(program, &mut rng).joints;
        let start = joints[0];
        // The left foot glides 5 mm a frame while the body stands: skating.
        for (t, frame) in joints.iter_mut().enumerate() {
            for j in [7, 10] {
                frame[j].x = start[j].x + 0.005 * t as f32;
            }
        }
        lock_foot(&mut joints, LEGS[0], 0.05);
        for frame in &joints {
            for j in [7, 10] {
                let slide = horizontal(frame[j] - start[j]).length();
                assert!(slide < 2e-3, "joint {j} slid {slide} m");
            }
            for j in [4, 7, 10] {
                let len = (frame[j] - frame[PARENTS[j] as usize]).length();
                assert!(
                    (len - target_bone_length(j)).abs() < 1e-4,
                    "bone {j}: {len}"
                );
            }
        }
    }

    #[test]
    fn a_foot_swings_from_hold_to_hold_leaving_and_landing_at_rest() {
        // The model's left foot slides along the floor at 0.1 m a frame (2 m/s) from frame 10
        // to frame 20 and is held before and after: it would land still sliding.
        let mut joints = sliding_stand(30, 0.0);
        let start = joints[0];
        for (t, frame) in joints.iter_mut().enumerate() {
            for j in [7, 10] {
                frame[j].x = start[j].x + 0.1 * (t.clamp(10, 20) - 10) as f32;
            }
        }
        let hold = |start: usize, end: usize| Hold {
            start,
            end,
            ankle: joints[start][7],
            toe: joints[start][10],
        };
        let holds = [hold(0, 10), hold(20, 29)];
        let ankle: Vec<Vec3> = foot_targets(&joints, &holds, 7, 10)
            .into_iter()
            .map(|target| target.expect("every frame has a target").0)
            .collect();
        let speed = |t: usize| horizontal(ankle[t + 1] - ankle[t]).length();
        assert_eq!((ankle[10], ankle[20]), (holds[0].ankle, holds[1].ankle));
        assert!(speed(10) < 0.01, "leaves at rest: {} m a frame", speed(10));
        assert!(speed(19) < 0.01, "lands at rest: {} m a frame", speed(19));
        assert!(speed(14) > 0.15, "fast mid-swing: {} m a frame", speed(14));
        // In the air from 2 frames after leaving to 2 frames before landing.
        for (t, a) in ankle.iter().enumerate().take(19).skip(12) {
            let clearance = a.y - start[7].y;
            assert!(
                (clearance - STEP_LIFT_M).abs() < 1e-5,
                "frame {t}: lifted {clearance} m"
            );
        }
    }

    #[test]
    fn a_foot_dragged_along_the_floor_steps_instead() {
        // The whole standing body glides 2 cm a frame with its feet on the floor: the left foot
        // is held until the hip leaves its reach, then steps to where the model's foot is.
        use semboost_synth::action::{Action, Program};
        let program = Program::back_to_back(vec![Action::Idle], vec![80]);
        let mut rng = semboost_synth::clip_rng(3, 0);
        let mut joints = semboost_synth::generate_program(program, &mut rng).joints;
        for (t, frame) in joints.iter_mut().enumerate() {
            for p in frame.iter_mut() {
                p.x += 0.02 * t as f32;
            }
        }
        let skating = |joints: &[[Vec3; JOINTS]]| {
            let floors = [7, 10].map(|j| lowest_height(joints, j));
            let low = |f: &[Vec3; JOINTS], k: usize| f[[7, 10][k]].y - floors[k] < 0.05;
            let (mut sum, mut n) = (0.0, 0);
            for pair in joints.windows(2) {
                for (k, j) in [7, 10].into_iter().enumerate() {
                    if low(&pair[0], k) && low(&pair[1], k) {
                        sum += horizontal(pair[1][j] - pair[0][j]).length();
                        n += 1;
                    }
                }
            }
            sum / n as f32
        };
        let before = skating(&joints);
        let holds = foot_holds(&joints, LEGS[0], 0.05);
        assert!(holds.len() >= 2, "the foot steps: {holds:?}");
        lock_foot(&mut joints, LEGS[0], 0.05);
        let after = skating(&joints);
        assert!(after < 0.2 * before, "skating {before} → {after} m a frame");
        for frame in &joints {
            for j in [4, 7, 10] {
                let len = (frame[j] - frame[PARENTS[j] as usize]).length();
                assert!(
                    (len - target_bone_length(j)).abs() < 1e-4,
                    "bone {j}: {len}"
                );
            }
        }
    }

    #[test]
    fn two_bone_ik_reaches_a_reachable_target_with_exact_bones() {
        let hip = Vec3::new(0.0, 0.9, 0.0);
        let knee = Vec3::new(0.0, 0.5, 0.1);
        let target = Vec3::new(0.1, 0.2, 0.05);
        let (k, a) = two_bone_ik(hip, knee, target, 0.4, 0.42);
        assert!((a - target).length() < 1e-5);
        assert!(((k - hip).length() - 0.4).abs() < 1e-5);
        assert!(((a - k).length() - 0.42).abs() < 1e-5);
        assert!(k.z > 0.0, "the knee stays on its side: {k}");
        // Out of reach: the ankle stops on the line to the target.
        let (_, a) = two_bone_ik(hip, knee, Vec3::new(0.0, -1.0, 0.0), 0.4, 0.42);
        assert!((a.y - (0.9 - 0.82 * 0.999)).abs() < 1e-4, "{a}");
    }

    #[test]
    fn smoothing_keeps_a_waves_swing_and_removes_frame_jitter() {
        // The right wrist swings ±0.1 m sideways at 2 Hz (a wave) and, separately, alternates
        // ±2 cm from frame to frame (jitter), on a still body.
        let base = sliding_stand(120, 0.0);
        let amplitude = |joints: &[[Vec3; JOINTS]]| {
            let xs: Vec<f32> = joints[20..100]
                .iter()
                .map(|f| f[21].x - base[0][21].x)
                .collect();
            let max = xs.iter().copied().fold(f32::MIN, f32::max);
            let min = xs.iter().copied().fold(f32::MAX, f32::min);
            (max - min) / 2.0
        };
        let with = |offset: &dyn Fn(usize) -> f32, sigma: f32| {
            let mut joints = base.clone();
            for (t, frame) in joints.iter_mut().enumerate() {
                frame[21].x += offset(t);
            }
            if sigma > 0.0 {
                smooth(&mut joints, sigma);
            }
            amplitude(&joints)
        };
        let sigma = CleanupConfig::default().smooth_sigma_frames;
        let wave = |t: usize| 0.1 * (std::f32::consts::TAU * 2.0 * t as f32 / 20.0).sin();
        let kept = with(&wave, sigma) / with(&wave, 0.0);
        assert!(
            kept > 0.8,
            "2 Hz swing kept {kept} (exp(-2π²σ²/100) = 0.82 for σ = 1)"
        );
        let jitter = |t: usize| if t % 2 == 0 { 0.02 } else { -0.02 };
        let left = with(&jitter, sigma) / with(&jitter, 0.0);
        assert!(left < 0.02, "jitter kept {left}");
    }

    #[test]
    fn a_swing_clears_the_higher_hold_and_leaves_and_lands_vertically() {
        // The left foot is held on the floor until frame 10 and 3 cm higher from frame 20; in
        // between the model's foot moves 4 cm a frame forward and wanders 5 cm to the side.
        let mut joints = sliding_stand(30, 0.0);
        let start = joints[0];
        for (t, frame) in joints.iter_mut().enumerate() {
            for j in [7, 10] {
                frame[j].x = start[j].x + 0.04 * (t.clamp(10, 20) - 10) as f32;
                frame[j].z = start[j].z + if (11..20).contains(&t) { 0.05 } else { 0.0 };
                frame[j].y = start[j].y + if t >= 20 { 0.03 } else { 0.0 };
            }
        }
        let hold = |start: usize, end: usize| Hold {
            start,
            end,
            ankle: joints[start][7],
            toe: joints[start][10],
        };
        let targets = foot_targets(&joints, &[hold(0, 10), hold(20, 29)], 7, 10);
        let ankle = |t: usize| targets[t].expect("every frame has a target").0;
        for t in [11, 19] {
            let sideways = (ankle(t).z - start[7].z).abs();
            assert!(
                sideways < 1e-6,
                "frame {t}: {sideways} m sideways next to a hold"
            );
        }
        for t in 12..=18 {
            let clearance = ankle(t).y - (start[7].y + 0.03);
            assert!(
                clearance > STEP_LIFT_M - 1e-5,
                "frame {t}: {clearance} m over the higher hold"
            );
        }
    }

    #[test]
    fn a_toe_hanging_below_its_target_turns_up_to_its_height() {
        let (ankle, length) = (Vec3::new(0.0, 0.17, 0.0), 0.14);
        // Steeper than the bone allows at that height: the toe would end 5 cm below its target.
        let target = Vec3::new(0.02, 0.10, 0.03);
        let toe = toe_position(ankle, target, length);
        assert!((toe.y - target.y).abs() < 1e-6, "{toe}");
        assert!(((toe - ankle).length() - length).abs() < 1e-6);
        let heading = horizontal(toe - ankle).normalize();
        assert!((heading - horizontal(target - ankle).normalize()).length() < 1e-6);
        // A toe that stays at its target's height or above is left where the bone points.
        let high = Vec3::new(0.2, 0.12, 0.0);
        let toe = toe_position(ankle, high, length);
        assert!((toe - (ankle + (high - ankle).normalize() * length)).length() < 1e-6);
    }

    #[test]
    fn one_frame_is_left_alone() {
        let mut joints = sliding_stand(1, 0.0);
        let copy = joints.clone();
        assert_eq!(
            clean_up(&mut joints, &CleanupConfig::default()),
            CleanupReport::default()
        );
        assert_eq!(joints, copy);
    }
}
