//! No code: a dependency of every workspace crate whose only job is to pin one feature set for
//! the shared third-party crates (serde, syn, proc-macro2, libc, …), as cargo-hakari
//! generates it (`.config/hakari.toml`, `cargo hakari generate`).
//!
//! CI builds the workspace three ways: the CPU pass, the wgpu pass and the cuda check
//! (`.ci/run`). Cargo compiles a crate once per feature set, so without this crate the wgpu
//! pass compiled serde with `rc`, syn with `visit-mut` and about 30 more crates a second time,
//! and with them everything above them. `.ci/check-shared-features` fails when a dependency
//! change brings that back.
