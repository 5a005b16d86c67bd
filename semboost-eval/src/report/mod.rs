//! `semboost eval`: generate for a test split with trained checkpoints ([`generator`]),
//! embed and measure ([`run`]), and report in the layout of the paper's Tables 1 and 2
//! ([`table`]), with the paper's two claims checked row against row ([`effects`]).

pub mod effects;
pub mod generator;
pub mod run;
pub mod table;

pub use effects::{effects_markdown, paper_effects, EffectCheck};
pub use generator::{CheckpointGenerator, MotionGenerator};
pub use run::{
    run_evaluation, EvalProgress, EvalRunOptions, ModelUnderTest, MultiModalityOptions,
    DEFAULT_MAX_EVAL_LENGTH, DEFAULT_MM_REPEATS, DEFAULT_MM_TEXTS, DEFAULT_REPLICATIONS,
};
pub use table::{format_stat, EvalReport, MetricRow, ReportSettings, TABLE_HEADER};
