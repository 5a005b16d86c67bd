//! Training: the x0 objective with condition dropout ([`crate::loss`]), AdamW with a warm-up +
//! cycled cosine learning rate ([`lr`]), global-norm gradient clipping ([`clip`]), EMA
//! ([`crate::ema`]) and a resumable loop ([`trainer`]) with its checkpoint state, on one process
//! or as one rank of a data-parallel group ([`data_parallel`]).

pub mod adamw;
pub mod clip;
pub mod condition;
pub mod config;
pub mod data_order;
pub mod data_parallel;
#[cfg(feature = "flex")]
mod flex_tensors;
pub mod grad_sum;
pub mod lr;
pub mod parallel;
pub mod run;
pub mod step;
pub mod trainer;

pub use adamw::{AdamWParams, FusedAdamW};
pub use condition::ConditionSource;
pub use config::{OptimizerConfig, TrainConfig};
pub use data_order::DataOrder;
pub use data_parallel::{AllReduce, AllReduceError};
pub use lr::LrScheduleConfig;
pub use run::{start_trainer, RunSummary, StartFrom, StartedRun, TrainingRun, LOG_FILE};
pub use step::{train_step, train_step_in_group, StepStats};
pub use trainer::{write_dir_atomically, BatchSource, Trainer, TrainerState};
