//! Motion and dataset I/O.

pub mod atomic;
pub mod convert;
pub mod disk;
pub mod motion_npy;
pub mod npy;
pub mod output_group;

pub use atomic::{atomic_write, atomic_write_bytes};
pub use output_group::{check_output_path, check_output_paths, OutputError, OutputGroup};
