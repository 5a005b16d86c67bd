//! Procedural text–motion dataset (issue #4; docs/design.md §Dataset layout): clips of a small action
//! grammar animated on the HumanML3D target skeleton at 20 fps, with HumanML3D-style captions.
//!
//! HumanML3D itself cannot be redistributed (AMASS licence), so this gives the project something
//! honest to train, evaluate and generate on. Each clip is:
//!
//! 1. a [`action::Program`] of 1–3 actions (walk, jog, run, sidestep, walk backwards, turn, jump,
//!    squat, wave, raise arms, kick, stand idle, look around) with speeds, sides, angles and
//!    repetitions;
//! 2. a root trajectory, a footstep plan (stance feet stay exactly planted), body curves (arm
//!    swing, action poses, an independent head/forearm *style* layer), two-bone leg IK → local
//!    joint rotations in the docs/design.md convention → joints by [`semboost_motion::kinematics`];
//! 3. three paraphrased captions ([`caption`]) that state the actions but never the compass
//!    heading, the head direction or the forearm position, which the Semantic Enhancement
//!    (paper §3.1) can then add truthfully. The world heading at frame 0 is uniform, so compass
//!    directions vary too.
//!
//! Generation is deterministic: clip `i` of seed `s` uses its own ChaCha8 stream, so clips can be
//! generated in any order or in parallel.

pub mod action;
pub mod body;
pub mod caption;
pub mod compass;
pub mod dataset;
pub mod demo;
pub mod everyday;
pub mod gait;
pub mod mix;
pub mod pos;
pub mod rig;
pub mod trajectory;
pub mod wording;

use glam::{Quat, Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use action::{sample_program, ActionKind, Program};
use gait::{foot_target, plan_steps, FootTarget, ANKLE_HEIGHT};
use semboost_motion::kinematics::forward_kinematics_frame;
use semboost_motion::skeleton::{JOINTS, TARGET_OFFSETS};

pub use dataset::{write_dataset, write_dataset_mix, SynthConfig, SynthError, SynthStats};
pub use mix::Mix;
pub use wording::{Wording, CAPTIONS_PER_CLIP};

/// One generated clip.
#[derive(Debug, Clone)]
pub struct SynthClip {
    pub program: Program,
    /// World joint positions (T,22), floor at y = 0.
    pub joints: Vec<[Vec3; JOINTS]>,
    /// Local joint rotations (T,22), root in the world frame.
    pub rotations: Vec<[Quat; JOINTS]>,
    /// Root (pelvis) positions (T); equal to `joints[t][0]`.
    pub root: Vec<Vec3>,
    /// Whether the left (0) / right (1) foot is planted, per frame.
    pub planted: Vec<[bool; 2]>,
    /// Heading at frame 0 (radians about +Y; 0 faces +Z).
    pub initial_heading: f32,
    /// Paraphrases: [`CAPTIONS_PER_CLIP`], or [`Wording::captions_per_clip`] of the mix.
    pub captions: Vec<String>,
}

impl SynthClip {
    /// The action kinds in playing order.
    pub fn actions(&self) -> Vec<ActionKind> {
        self.program.kinds()
    }
}

/// The random stream of clip `index` under `seed`.
pub fn clip_rng(seed: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    rng
}

/// Generates clip `index` of dataset `seed`.
pub fn generate_clip(seed: u64, index: u64) -> SynthClip {
    let mut rng = clip_rng(seed, index);
    let program = sample_program(&mut rng);
    generate_program(program, &mut rng)
}

/// Generates clip `index` of dataset `seed` from the program distribution `mix`
/// ([`Mix::Full`] gives exactly [`generate_clip`]).
pub fn generate_clip_in(mix: Mix, seed: u64, index: u64) -> SynthClip {
    let mut rng = clip_rng(seed, index);
    let program = mix.sample(&mut rng);
    generate_program_in(program, mix.wording(), &mut rng)
}

/// Animates and captions a given program (in the classic wording).
pub fn generate_program(program: Program, rng: &mut impl Rng) -> SynthClip {
    generate_program_in(program, Wording::Classic, rng)
}

/// Animates a given program and captions it in the vocabulary `wording`.
pub fn generate_program_in(program: Program, wording: Wording, rng: &mut impl Rng) -> SynthClip {
    let heading = rng.random_range(0.0..std::f32::consts::TAU);
    let start = Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
    let half_width = rng.random_range(0.09..0.13);
    let traj = trajectory::plan_trajectory(&program, start, heading);
    let stand = rig::leg_length(0).min(rig::leg_length(1)) + ANKLE_HEIGHT;
    let body = body::body_curves(&program, stand, rng);
    let plan = plan_steps(&program, &traj, half_width);
    let feet: Vec<[FootTarget; 2]> = (0..program.frames)
        .map(|t| [0, 1].map(|leg| foot_target(&plan, leg, t, rig::foot_length(leg))))
        .collect();
    let pelvis_y = rig::reachable_pelvis_heights(&traj, &body, &feet);
    let mut joints = Vec::with_capacity(program.frames);
    let mut rotations = Vec::with_capacity(program.frames);
    let mut root = Vec::with_capacity(program.frames);
    for t in 0..program.frames {
        let input = rig::FrameInput {
            t,
            traj: &traj,
            body: &body,
            feet: feet[t],
            pelvis_y: pelvis_y[t],
        };
        let (local, pos) = rig::pose_frame(&input);
        joints.push(forward_kinematics_frame(&local, pos, &TARGET_OFFSETS));
        rotations.push(local);
        root.push(pos);
    }
    let captions = caption::captions_in(&program, wording.captions_per_clip(), wording, rng);
    SynthClip {
        program,
        joints,
        rotations,
        root,
        planted: feet.iter().map(|f| [f[0].planted, f[1].planted]).collect(),
        initial_heading: heading,
        captions,
    }
}
