//! # semboost-model
//!
//! burn modules of [SemanticBoost](https://arxiv.org/abs/2310.20323): the [`Denoiser`] plugin
//! trait with the MDM baseline and the Context-Attuned Motion Denoiser (CAMD, paper §3.2) built
//! from the Dynamic-Enrich Feature Encoder and the Semantically Aligned Decoder, text encoders,
//! and import of the reference checkpoints.

pub mod any_denoiser;
pub mod backend;
pub mod batch_parallel;
pub mod camd;
pub mod config;
pub mod denoiser;
pub mod error;
pub mod finite_weights;
#[cfg(feature = "flex")]
pub mod fused;
pub mod import;
pub mod layers;
pub mod mdm;
pub mod params;
pub mod reference;
pub mod text;

pub use any_denoiser::AnyDenoiser;
pub use backend::{device, test_device, BackendError, DeviceKind};
pub use config::{Arch, DenoiserConfig, DenoiserSpec};
pub use denoiser::{
    check_denoise_inputs, denoise_guided, Denoiser, GuidedPrediction, TextCondition,
};
pub use error::{ModelError, Result};
