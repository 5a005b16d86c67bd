//! Motion and dataset I/O.

pub mod atomic;
pub mod convert;
pub mod disk;
pub mod motion_npy;
pub mod npy;
pub mod output_dir;
pub mod output_error;
pub mod output_group;
pub mod output_paths;
pub mod temp;
pub mod text_file;

pub use atomic::{atomic_write, atomic_write_bytes};
pub use output_dir::{check_new_dataset_dir, check_output_dir, write_dir, MANIFEST_FILE};
pub use output_error::OutputError;
pub use output_group::OutputGroup;
pub use output_paths::{check_extension, check_output_path, check_outputs, same_file, OutputSpec};
pub use text_file::{read_bounded, read_text};
