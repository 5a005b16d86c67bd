//! Checkpoints (docs/design.md §Checkpoints): one directory per checkpoint holding
//!
//! | file | what |
//! |---|---|
//! | `config.toml` | the whole [`ExperimentConfig`]: model, text encoder, diffusion, data, training |
//! | `model.bpk` | weights of [`TextDenoiser`] (denoiser + learned text encoder, burnpack) |
//! | `ema.bpk` | their moving average, when EMA is on (what generation samples with) |
//! | `optimizer.bpk`, `trainer.json` | AdamW moments, step, RNG and data position (resume only) |
//! | `tokenizer.json` | the learned encoder's vocabulary (absent with a frozen encoder, whose kind and weights path `config.toml` records) |
//! | `mean.npy`, `std.npy` | the feature statistics training normalised with |
//! | `meta.json` | step, loss, git revision, evaluation summary ([`CheckpointMeta`]) |
//!
//! A checkpoint is written into a temporary sibling directory and renamed into place, so a
//! crash never leaves a half-written one. Loading checks every tensor's name and shape against
//! the model the config builds. A run directory keeps the newest K step checkpoints and the best
//! one ([`retention`]).

mod config;
mod files;
pub mod import;
mod model;
pub mod retention;
mod source;
pub(crate) mod text;

pub use config::{ExperimentConfig, RunConfig, TextEncoderKind, TextSpec};
pub(crate) use files::ckpt_err;
pub use files::{
    read_meta, save_checkpoint, CheckpointMeta, CHECKPOINT_FILES, CONFIG_FILE, MEAN_FILE,
    META_FILE, STD_FILE, TOKENIZER_FILE,
};
pub use model::{LearnedConditioner, TextDenoiser, TokenCondition};
pub use source::SourceSpec;
pub use text::{
    encode_frozen, load_frozen_encoder, resolve_weights, CachedFrozenEncoder, FrozenConditioner,
    FrozenTextEncoder, TextConditioner, TextInput,
};
