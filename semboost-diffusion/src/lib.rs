//! # semboost-diffusion
//!
//! The diffusion side of [SemanticBoost](https://arxiv.org/abs/2310.20323) (paper §3.1), following
//! improved-diffusion / MDM: noise [schedules](schedule) (cosine, linear), timestep
//! [respacing](respace), the Gaussian forward process and posterior ([`gaussian`]),
//! [samplers](sampler) (DDPM, DDIM with η) with classifier-free [guidance], and reproducible
//! seeded [noise], [inpainting](inpaint) and [root paths](root_path) imposed on x̂0
//! ([`constraint`]) for [editing](edit) and control, DoubleTake
//! [long motions](long_motion), the masked-L2 x0 [loss], [EMA](ema) and a resumable
//! [training loop](train). Everything works through the [`semboost_model::Denoiser`] trait, so MDM,
//! DEFE-only, SAD-only and CAMD are interchangeable.

mod canonical_pose;
pub mod checkpoint;
pub mod constraint;
pub mod data;
pub mod edit;
pub mod ema;
pub mod error;
pub mod foot_lock;
pub mod gaussian;
pub mod guidance;
mod host;
pub mod inpaint;
pub mod joint_targets;
pub mod long_motion;
pub mod loss;
pub mod noise;
pub mod pipeline;
pub mod respace;
pub mod root_path;
pub mod sampler;
pub mod sampling;
pub mod schedule;
pub mod train;

pub use constraint::{Constraints, X0Constraint};
pub use ema::{Ema, EmaConfig};
pub use error::{DiffusionError, Result};
pub use guidance::GuidedDenoiser;
pub use inpaint::{Inpainting, KeepMask};
pub use joint_targets::{JointTarget, JointTargets};
pub use long_motion::{DoubleTake, LongMotion, LongPlan};
pub use loss::{
    diffusion_loss, masked_l2, noise_batch, per_sample_loss, velocity_l2, DiffusionBatch,
    NoisedBatch,
};
pub use noise::{RngState, SeededRng};
pub use pipeline::{frames_for_seconds, GeneratedMotion, LoadedModel};
pub use respace::{Respacing, SpacedSchedule};
pub use root_path::{RootPath, RootTargets};
pub use sampler::{SampleProgress, Sampler, SamplerConfig, SamplerKind};
pub use sampling::{SamplingError, SamplingSettings};
pub use schedule::{BetaSchedule, NoiseSchedule, ScheduleConfig};
pub use train::{
    BatchSource, ConditionSource, LrScheduleConfig, OptimizerConfig, StepStats, TrainConfig,
    Trainer,
};
