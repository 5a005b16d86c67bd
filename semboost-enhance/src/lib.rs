//! # semboost-enhance
//!
//! The data side of [SemanticBoost](https://arxiv.org/abs/2310.20323) (He et al., 2023): the
//! HumanML3D skeleton, quaternion / 6D helpers, the 263- and 269-dimensional motion features,
//! motion and dataset I/O, rotation augmentation and the Semantic Enhancement module (paper §3.1)
//! that turns a motion into extra caption text.
//!
//! This crate has no tensor-library dependency: plain slices and [`glam`] keep it fast to build
//! and usable from any program.

pub mod augment;
pub mod bvh;
pub mod cleanup;
pub mod dataset;
pub mod enhance;
pub mod features;
pub mod io;
pub mod kinematics;
pub mod limits;
pub mod quaternion;
pub mod skeleton;
pub mod smoothing;
pub mod synth;
pub mod testing;
