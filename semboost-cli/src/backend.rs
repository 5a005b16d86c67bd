//! The device chosen with the global `--device` flag (issue #9), for every command that builds
//! tensors. Set once in `main` before dispatch; commands ask for it with [`device`].

use std::sync::OnceLock;

use anyhow::Context;
use burn::tensor::Device;
use semboost_model::DeviceKind;

static SELECTED: OnceLock<DeviceKind> = OnceLock::new();

/// Records the `--device` choice (the first call wins; `main` makes the only one).
pub fn select(kind: DeviceKind) {
    let _ = SELECTED.set(kind);
}

/// The selected kind (`cpu` when nothing was selected).
pub fn kind() -> DeviceKind {
    SELECTED.get().copied().unwrap_or_default()
}

/// The burn device for the selected kind, or why this binary cannot make it.
pub fn device() -> anyhow::Result<Device> {
    let kind = kind();
    semboost_model::device(kind).with_context(|| format!("--device {kind}"))
}
