//! Runtime backend selection (issue #9): one code path for every burn device.
//!
//! burn 0.22 has no backend type parameter; the backend is a runtime [`Device`]. Which devices
//! exist depends on the cargo features the crate was built with (`flex`, the default; `ndarray`;
//! `wgpu`). [`Device::default()`] picks the *first enabled* backend in burn's own order (wgpu
//! before flex), so with `--features wgpu` it silently moves everything to the GPU; ask for a
//! device by [`DeviceKind`] instead.
//!
//! Tests build their device with [`test_device`], which reads [`TEST_DEVICE_ENV`] so the same
//! suites can run a second time on wgpu (CI does so over Mesa's lavapipe, see `.ci/run`).

use std::fmt;
use std::str::FromStr;

use burn::tensor::Device;

/// Environment variable naming the device tests run on (`cpu` when unset).
pub const TEST_DEVICE_ENV: &str = "SEMBOOST_TEST_DEVICE";

/// Tolerance floor for comparisons on wgpu: GPU reductions split and reorder sums (and lavapipe
/// vectorises them differently again), so f32 results drift ~1e-4 from the sequential CPU order.
pub const WGPU_TOLERANCE: f32 = 5e-4;

/// A burn device the user can ask for by name (`--device`, `SEMBOOST_TEST_DEVICE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DeviceKind {
    /// burn's `flex` CPU backend: the fastest CPU backend burn 0.22 offers (DESIGN.md §burn).
    #[default]
    Cpu,
    /// burn's (deprecated) `ndarray` CPU backend.
    Ndarray,
    /// burn's `wgpu` backend on the best adapter wgpu finds (a GPU, or lavapipe on CPU).
    Wgpu,
}

impl DeviceKind {
    /// Every kind, in the order the CLI lists them.
    pub const ALL: [DeviceKind; 3] = [DeviceKind::Cpu, DeviceKind::Ndarray, DeviceKind::Wgpu];

    /// The name used on the command line and in `SEMBOOST_TEST_DEVICE`.
    pub fn name(self) -> &'static str {
        match self {
            DeviceKind::Cpu => "cpu",
            DeviceKind::Ndarray => "ndarray",
            DeviceKind::Wgpu => "wgpu",
        }
    }

    /// The cargo feature that compiles this backend in.
    pub fn feature(self) -> &'static str {
        match self {
            DeviceKind::Cpu => "flex",
            DeviceKind::Ndarray => "ndarray",
            DeviceKind::Wgpu => "wgpu",
        }
    }

    /// Whether this build contains the backend.
    pub fn is_compiled(self) -> bool {
        match self {
            DeviceKind::Cpu => cfg!(feature = "flex"),
            DeviceKind::Ndarray => cfg!(feature = "ndarray"),
            DeviceKind::Wgpu => cfg!(feature = "wgpu"),
        }
    }
}

impl fmt::Display for DeviceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for DeviceKind {
    type Err = BackendError;

    /// `cpu` (alias `flex`), `ndarray` or `wgpu`, case-insensitive.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "cpu" | "flex" => Ok(DeviceKind::Cpu),
            "ndarray" => Ok(DeviceKind::Ndarray),
            "wgpu" => Ok(DeviceKind::Wgpu),
            _ => Err(BackendError::Unknown(s.to_string())),
        }
    }
}

/// Why a device could not be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BackendError {
    /// The name is not one of the known devices.
    #[error("unknown device `{0}` (expected cpu, flex, ndarray or wgpu)")]
    Unknown(String),

    /// The backend exists but this binary was compiled without it.
    #[error(
        "device `{kind}` is not available: built without the `{feature}` feature; rebuild with \
         --features {feature}"
    )]
    NotCompiled {
        /// The device asked for.
        kind: DeviceKind,
        /// The cargo feature that would provide it.
        feature: &'static str,
    },
}

/// The burn device of `kind` (no autodiff; call `.autodiff()` on it for training).
///
/// wgpu devices are lazy: the adapter is looked up on the first tensor operation.
pub fn device(kind: DeviceKind) -> Result<Device, BackendError> {
    match kind {
        #[cfg(feature = "flex")]
        DeviceKind::Cpu => Ok(Device::flex()),
        #[cfg(feature = "ndarray")]
        #[allow(deprecated)] // still a supported comparison backend (DESIGN.md §burn)
        DeviceKind::Ndarray => Ok(Device::ndarray()),
        #[cfg(feature = "wgpu")]
        DeviceKind::Wgpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        #[allow(unreachable_patterns)] // reachable exactly for the backends not compiled in
        _ => Err(BackendError::NotCompiled {
            kind,
            feature: kind.feature(),
        }),
    }
}

/// The default device: the fastest CPU backend ([`DeviceKind::Cpu`], burn's `flex`).
pub fn default_device() -> Result<Device, BackendError> {
    device(DeviceKind::default())
}

/// The device kind tests run on: [`TEST_DEVICE_ENV`], `cpu` when unset or empty.
///
/// # Panics
/// On an unknown name or a backend this test binary was built without: a suite asked to run on
/// wgpu must fail loudly rather than quietly run on the CPU again.
pub fn test_device_kind() -> DeviceKind {
    match std::env::var(TEST_DEVICE_ENV) {
        Ok(name) if !name.trim().is_empty() => name
            .parse()
            .unwrap_or_else(|err| panic!("{TEST_DEVICE_ENV}={name}: {err}")),
        _ => DeviceKind::default(),
    }
}

/// The device tests run on (see [`test_device_kind`]).
///
/// # Panics
/// As [`test_device_kind`], or when the backend is not compiled in.
pub fn test_device() -> Device {
    let kind = test_device_kind();
    device(kind).unwrap_or_else(|err| panic!("{TEST_DEVICE_ENV}={kind}: {err}"))
}

/// A test's tolerance on the test device: `cpu` itself on CPU backends, at least
/// [`WGPU_TOLERANCE`] on wgpu.
pub fn test_tolerance(cpu: f32) -> f32 {
    match test_device_kind() {
        DeviceKind::Wgpu => cpu.max(WGPU_TOLERANCE),
        DeviceKind::Cpu | DeviceKind::Ndarray => cpu,
    }
}

/// `true` (after printing `skipped on wgpu: <test>: <reason>` to stderr) when the test device is
/// wgpu and the test cannot run there; call as `if skip_on_wgpu(..) { return; }`.
///
/// For tests only: the skip must be visible in the test log, never a silent pass.
pub fn skip_on_wgpu(test: &str, reason: &str) -> bool {
    let skip = test_device_kind() == DeviceKind::Wgpu;
    if skip {
        eprintln!("skipped on wgpu: {test}: {reason}");
    }
    skip
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_flex_is_cpu() {
        for kind in DeviceKind::ALL {
            assert_eq!(kind.name().parse::<DeviceKind>(), Ok(kind));
        }
        assert_eq!("flex".parse::<DeviceKind>(), Ok(DeviceKind::Cpu));
        assert_eq!(" WGPU ".parse::<DeviceKind>(), Ok(DeviceKind::Wgpu));
        assert_eq!(DeviceKind::default(), DeviceKind::Cpu);
    }

    #[test]
    fn unknown_name_is_a_typed_error() {
        let err = "cuda".parse::<DeviceKind>().unwrap_err();
        assert_eq!(err, BackendError::Unknown("cuda".into()));
        assert!(err
            .to_string()
            .contains("expected cpu, flex, ndarray or wgpu"));
    }

    #[test]
    fn missing_feature_is_a_typed_error_naming_the_feature() {
        for kind in DeviceKind::ALL {
            match device(kind) {
                Ok(_) => assert!(kind.is_compiled()),
                Err(err) => {
                    assert!(!kind.is_compiled());
                    let feature = kind.feature();
                    assert_eq!(err, BackendError::NotCompiled { kind, feature });
                    assert!(err.to_string().contains(&format!(
                        "built without the `{feature}` feature; rebuild with --features {feature}"
                    )));
                }
            }
        }
    }

    #[test]
    fn test_device_is_the_backend_the_environment_names() {
        let kind = test_device_kind();
        let device = test_device();
        let name = format!("{device:?}");
        eprintln!("{TEST_DEVICE_ENV}: {kind} -> {name}");
        let is_flex = name.contains("Flex");
        let is_ndarray = name.contains("NdArray");
        match kind {
            DeviceKind::Cpu => assert!(is_flex, "{name}"),
            DeviceKind::Ndarray => assert!(is_ndarray, "{name}"),
            DeviceKind::Wgpu => assert!(!is_flex && !is_ndarray, "{name}"),
        }
        let t = burn::tensor::Tensor::<1>::from_floats([1.0, 2.0, 3.0], &device);
        assert_eq!(t.sum().into_scalar::<f32>(), 6.0);
    }

    #[test]
    fn cpu_device_runs_a_tensor_op() {
        if !DeviceKind::Cpu.is_compiled() {
            return;
        }
        let device = default_device().unwrap();
        let t = burn::tensor::Tensor::<1>::from_floats([1.0, 2.0, 3.0], &device);
        assert_eq!(t.sum().into_scalar::<f32>(), 6.0);
    }
}
