//! # semboost-motion
//!
//! The motion toolkit every other semboost crate stands on: the HumanML3D skeleton, quaternion /
//! 6D helpers, forward kinematics, the 263- and 269-dimensional motion features of
//! [SemanticBoost](https://arxiv.org/abs/2310.20323) (He et al., 2023) with their [`Features`]
//! type, rotation augmentation, smoothing and the foot-contact cleanup, motion / BVH / dataset
//! I/O with all-or-nothing output groups, and the stated input [`limits`] (docs/design.md
//! §Errors and limits).
//!
//! This crate has no tensor-library dependency: plain slices and [`glam`] keep it fast to build
//! and usable from any program. The procedural world is `semboost-synth`, Semantic Enhancement
//! is `semboost-enhance`.

pub mod augment;
pub mod bvh;
pub mod cleanup;
pub mod control;
pub mod dataset;
pub mod features;
pub mod io;
pub mod kinematics;
pub mod limits;
pub mod quaternion;
pub mod skeleton;
pub mod smoothing;
pub mod splice;
pub mod testing;

pub use features::Features;
