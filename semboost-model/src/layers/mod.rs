//! Building blocks shared by the MDM baseline and CAMD (one concept per file).

pub mod activation;
pub mod attention;
pub mod feed_forward;
pub mod norm;
pub mod refined_layer;
pub mod rope;
pub mod rows;
pub mod sinusoid;
pub mod timestep;

pub use activation::Activation;
pub use attention::{Attention, AttentionConfig};
pub use feed_forward::{FeedForward, FeedForwardConfig, FeedForwardKind};
pub use norm::{Norm, NormConfig, NormKind};
pub use refined_layer::{RefinedLayer, RefinedLayerConfig};
pub use rope::{RopeTable, RotaryPositions};
pub use rows::ForwardRows;
pub use sinusoid::sinusoid_table;
pub use timestep::{TimestepEmbedder, TimestepEmbedderConfig};
