//! Training: the x0 objective with condition dropout ([`crate::loss`]), AdamW with a warm-up +
//! cycled cosine learning rate ([`lr`]), global-norm gradient clipping ([`clip`]), EMA
//! ([`crate::ema`]) and a resumable loop ([`trainer`]) with its checkpoint state, on one process
//! or as one rank of a data-parallel group ([`data_parallel`]).

pub mod adamw;
pub mod clip;
pub mod config;
pub mod data_order;
pub mod data_parallel;
#[cfg(feature = "flex")]
mod flex_tensors;
pub mod grad_sum;
pub mod lr;
pub mod parallel;
pub mod step;
pub mod trainer;

pub use adamw::{AdamWParams, FusedAdamW};
pub use config::{OptimizerConfig, TrainConfig};
pub use data_order::DataOrder;
pub use data_parallel::{AllReduce, AllReduceError};
pub use lr::LrScheduleConfig;
pub use step::{train_step, train_step_in_group, ConditionSource, StepStats};
pub use trainer::{write_dir_atomically, BatchSource, Trainer, TrainerState};
