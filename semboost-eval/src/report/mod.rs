//! `semboost eval`: generate for a test split with trained checkpoints ([`generator`]),
//! embed and measure ([`run`]), and report in the layout of the paper's Tables 1 and 2
//! ([`table`]), with the paper's two claims checked row against row ([`effects`]).

pub mod effects;
pub mod generator;
pub mod rows;
pub mod run;
pub mod settings;
pub mod table;

pub use effects::{effects_markdown, paper_effects, EffectCheck};
pub use generator::{CheckpointGenerator, MotionGenerator};
pub use rows::{format_stat, MetricRow, TABLE_HEADER};
pub use run::{
    run_evaluation, EvalProgress, EvalRunOptions, ModelUnderTest, DEFAULT_MAX_EVAL_LENGTH,
    DEFAULT_MM_REPEATS, DEFAULT_MM_TEXTS, DEFAULT_REPLICATIONS,
};
pub use settings::{MultiModalityOptions, ReportSettings};
pub use table::EvalReport;
