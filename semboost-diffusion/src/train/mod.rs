//! Training: the x0 objective with condition dropout ([`crate::loss`]), AdamW with a warm-up +
//! cycled cosine learning rate ([`lr`]), global-norm gradient clipping ([`clip`]), EMA
//! ([`crate::ema`]) and a resumable loop ([`trainer`]) with its checkpoint state.

pub mod clip;
pub mod config;
pub mod data_order;
pub mod lr;
pub mod parallel;
pub mod step;
pub mod trainer;

pub use config::{OptimizerConfig, TrainConfig};
pub use data_order::DataOrder;
pub use lr::LrScheduleConfig;
pub use step::{train_step, ConditionSource, StepStats};
pub use trainer::{write_dir_atomically, BatchSource, Trainer, TrainerState};
