//! Evaluation on a HumanML3D-layout dataset (issue #8): the split's clips and captions
//! ([`clips`]), word features without GloVe ([`word_features`]) or with the reference's
//! ([`evaluator_words`]), an evaluator bundled with its statistics ([`dataset_evaluator`]) —
//! ours, or the reference's official one ([`official_evaluator`]) — and its contrastive
//! training from the dataset ([`train`]).

pub mod clips;
pub mod dataset_evaluator;
pub mod evaluator_words;
pub mod official_evaluator;
pub mod train;
pub mod word_features;

pub use clips::{pair_captions, EvalCaption, EvalClip, EvalSet, EvalSetOptions};
pub use dataset_evaluator::{
    check_stats, normalized, DatasetEvaluator, EMBED_BATCH, EVALUATOR_FILES, EVALUATOR_MEAN_FILE,
    EVALUATOR_STD_FILE,
};
pub use evaluator_words::EvaluatorWords;
pub use official_evaluator::EvaluatorSource;
pub use train::{
    train_evaluator_on_dataset, DatasetTrainingOptions, EvaluatorStep, TrainedEvaluator,
    DEFAULT_EVALUATOR_BATCH, DEFAULT_EVALUATOR_MAX_MOTION_LENGTH, LOSS_WINDOW,
};
pub use word_features::{
    fallback_tokens, HashedWordVectors, WordFeatureSpec, DEFAULT_WORD_DIM, WORD_FEATURES_FILE,
};
