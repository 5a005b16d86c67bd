//! What the server needs from a model ([`MotionModel`], implemented for a loaded checkpoint by
//! calling its own methods, so a download is what `semboost generate` makes). A trait rather
//! than the concrete type so tests can hand in a model they control.

use std::ops::ControlFlow;

use semboost_diffusion::pipeline::GeneratedMotion;
use semboost_diffusion::LoadedModel;
use semboost_diffusion::{DiffusionError, DoubleTake, SampleProgress, SamplerConfig};
use semboost_motion::control::ControlTargets;
use semboost_motion::skeleton::FPS;

/// A text-to-motion model a worker thread samples from.
pub trait MotionModel: Send + 'static {
    /// Longest motion, in frames.
    fn max_frames(&self) -> usize;
    /// Diffusion steps T of the model's schedule (the most denoising steps it can take).
    fn diffusion_steps(&self) -> usize;
    /// One line for the page: architecture, features, window.
    fn describe(&self) -> String;
    /// One motion of `frames` frames per caption (see [`LoadedModel::generate`]).
    fn generate(
        &self,
        texts: &[&str],
        frames: usize,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Vec<GeneratedMotion>, DiffusionError>;
    /// One continuous motion through `segments` (caption, frames) in order (see
    /// [`LoadedModel::generate_long`]: DoubleTake with SemanticBoost's handshake 20 and blend
    /// 10). Models that cannot make one say so.
    fn generate_long(
        &self,
        segments: &[(&str, usize)],
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<GeneratedMotion, DiffusionError> {
        let _ = (segments, sampler, progress);
        Err(DiffusionError::InvalidInput(
            "this model makes no long motions".into(),
        ))
    }
    /// One motion of `text` on world-space `targets` (see [`LoadedModel::generate_controlled`]).
    /// Models that cannot say so.
    fn generate_controlled(
        &self,
        text: &str,
        targets: &ControlTargets,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<GeneratedMotion, DiffusionError> {
        let _ = (text, targets, sampler, progress);
        Err(DiffusionError::InvalidInput(
            "this model takes no trajectories or joint targets".into(),
        ))
    }
}

impl MotionModel for LoadedModel {
    fn max_frames(&self) -> usize {
        LoadedModel::max_frames(self)
    }

    fn diffusion_steps(&self) -> usize {
        self.config.diffusion.steps
    }

    fn describe(&self) -> String {
        format!(
            "{:?}, {} features, up to {:.1} s, trained on {:?} captions",
            self.config.model.arch,
            self.config.data.features,
            self.max_frames() as f32 / FPS,
            self.config.data.captions,
        )
        .to_lowercase()
    }

    fn generate(
        &self,
        texts: &[&str],
        frames: usize,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Vec<GeneratedMotion>, DiffusionError> {
        LoadedModel::generate(self, texts, frames, sampler, progress)
    }

    fn generate_long(
        &self,
        segments: &[(&str, usize)],
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<GeneratedMotion, DiffusionError> {
        LoadedModel::generate_long(self, segments, DoubleTake::default(), sampler, progress)
            .map(|long| long.motion)
    }

    fn generate_controlled(
        &self,
        text: &str,
        targets: &ControlTargets,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<GeneratedMotion, DiffusionError> {
        LoadedModel::generate_controlled(self, text, targets, sampler, progress).map(|c| c.motion)
    }
}

/// A model and the name requests use for it (`[A-Za-z0-9_.-]`, 1 to 64 characters).
pub struct NamedModel {
    pub name: String,
    pub model: Box<dyn MotionModel>,
}

impl NamedModel {
    pub fn new(name: impl Into<String>, model: impl MotionModel) -> Self {
        Self {
            name: name.into(),
            model: Box::new(model),
        }
    }
}
