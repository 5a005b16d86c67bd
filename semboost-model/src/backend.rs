//! Runtime backend selection (issue #9): one code path for every burn device.
//!
//! burn 0.22 has no backend type parameter; the backend is a runtime [`Device`]. Which devices
//! exist depends on the cargo features the crate was built with (`flex`, the default; `ndarray`;
//! `wgpu`; `cuda`, issue #21). [`Device::default()`] picks the *first enabled* backend in burn's own order (wgpu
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
    /// burn's `flex` CPU backend: the fastest CPU backend burn 0.22 offers (docs/design.md §burn).
    #[default]
    Cpu,
    /// burn's (deprecated) `ndarray` CPU backend.
    Ndarray,
    /// burn's `wgpu` backend on the best adapter wgpu finds (a GPU, or lavapipe on CPU).
    Wgpu,
    /// burn's CUDA backend on the GPU with this index (`cuda` = `cuda:0`).
    Cuda(usize),
}

impl DeviceKind {
    /// Every kind (CUDA's first GPU), in the order the CLI lists them.
    pub const ALL: [DeviceKind; 4] = [
        DeviceKind::Cpu,
        DeviceKind::Ndarray,
        DeviceKind::Wgpu,
        DeviceKind::Cuda(0),
    ];

    /// The backend's name on the command line and in `SEMBOOST_TEST_DEVICE` (without a CUDA
    /// device index; [`fmt::Display`] adds it).
    pub fn name(self) -> &'static str {
        match self {
            DeviceKind::Cpu => "cpu",
            DeviceKind::Ndarray => "ndarray",
            DeviceKind::Wgpu => "wgpu",
            DeviceKind::Cuda(_) => "cuda",
        }
    }

    /// Whether this is a GPU backend (results reorder float sums: see [`test_tolerance`]).
    pub fn is_gpu(self) -> bool {
        matches!(self, DeviceKind::Wgpu | DeviceKind::Cuda(_))
    }

    /// The cargo feature that compiles this backend in.
    pub fn feature(self) -> &'static str {
        match self {
            DeviceKind::Cpu => "flex",
            DeviceKind::Ndarray => "ndarray",
            DeviceKind::Wgpu => "wgpu",
            DeviceKind::Cuda(_) => "cuda",
        }
    }

    /// Whether this build contains the backend.
    pub fn is_compiled(self) -> bool {
        match self {
            DeviceKind::Cpu => cfg!(feature = "flex"),
            DeviceKind::Ndarray => cfg!(feature = "ndarray"),
            DeviceKind::Wgpu => cfg!(feature = "wgpu"),
            DeviceKind::Cuda(_) => cfg!(feature = "cuda"),
        }
    }
}

impl fmt::Display for DeviceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeviceKind::Cuda(index) if *index > 0 => write!(f, "cuda:{index}"),
            _ => f.write_str(self.name()),
        }
    }
}

impl FromStr for DeviceKind {
    type Err = BackendError;

    /// `cpu` (alias `flex`), `ndarray`, `wgpu`, `cuda` or `cuda:N`, case-insensitive.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let name = s.trim().to_ascii_lowercase();
        match name.as_str() {
            "cpu" | "flex" => Ok(DeviceKind::Cpu),
            "ndarray" => Ok(DeviceKind::Ndarray),
            "wgpu" => Ok(DeviceKind::Wgpu),
            "cuda" => Ok(DeviceKind::Cuda(0)),
            _ => match name.strip_prefix("cuda:").map(str::parse::<usize>) {
                Some(Ok(index)) if index <= MAX_CUDA_INDEX => Ok(DeviceKind::Cuda(index)),
                _ => Err(BackendError::Unknown(s.to_string())),
            },
        }
    }
}

/// Largest CUDA device index `cuda:N` accepts (a bound for the parser, not a GPU count).
pub const MAX_CUDA_INDEX: usize = 255;

/// Why a device could not be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BackendError {
    /// The name is not one of the known devices.
    #[error(
        "unknown device `{0}` (expected cpu, flex, ndarray, wgpu, cuda or cuda:N with N ≤ 255)"
    )]
    Unknown(String),

    /// The CUDA backend is compiled in but this machine cannot run it.
    #[error("device `{kind}` is not available: {reason}")]
    Unavailable {
        /// The device asked for.
        kind: DeviceKind,
        /// What is missing (driver library, NVRTC, the GPU index).
        reason: String,
    },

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
        #[allow(deprecated)] // still a supported comparison backend (docs/design.md §burn)
        DeviceKind::Ndarray => Ok(Device::ndarray()),
        #[cfg(feature = "wgpu")]
        DeviceKind::Wgpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        #[cfg(feature = "cuda")]
        DeviceKind::Cuda(index) => {
            cuda::check_available(index)
                .map_err(|reason| BackendError::Unavailable { kind, reason })?;
            Ok(Device::cuda(index))
        }
        #[allow(unreachable_patterns)] // reachable exactly for the backends not compiled in
        _ => Err(BackendError::NotCompiled {
            kind,
            feature: kind.feature(),
        }),
    }
}

/// Run-time checks of the CUDA backend: burn's CUDA runtime loads the driver (`libcuda`) and
/// NVRTC (`libnvrtc`, which compiles its kernels) when the first tensor is made and panics when
/// either is missing, so both — and the GPU index — are checked first and reported as an error.
#[cfg(feature = "cuda")]
mod cuda {
    /// `Ok` when GPU `index` can be used, else what is missing.
    pub fn check_available(index: usize) -> Result<(), String> {
        // SAFETY: `is_culib_present` only tries to dlopen the library (cudarc's loader).
        if !unsafe { cudarc::driver::sys::is_culib_present() } {
            return Err(
                "the NVIDIA driver library (libcuda.so) was not found: this machine has \
                 no NVIDIA driver; use --device cpu or wgpu"
                    .into(),
            );
        }
        if !unsafe { cudarc::nvrtc::sys::is_culib_present() } {
            return Err(
                "NVRTC (libnvrtc.so, from the CUDA toolkit) was not found: burn's CUDA \
                 backend compiles its kernels with it at run time"
                    .into(),
            );
        }
        cudarc::driver::result::init()
            .map_err(|e| format!("the CUDA driver failed to start: {e}"))?;
        let count = cudarc::driver::result::device::get_count()
            .map_err(|e| format!("could not count the GPUs: {e}"))?;
        if index >= count as usize {
            return Err(format!(
                "GPU index {index} asked for, but the driver sees {count} GPU(s) (0..{count})"
            ));
        }
        Ok(())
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
/// [`WGPU_TOLERANCE`] on the GPU backends.
pub fn test_tolerance(cpu: f32) -> f32 {
    if test_device_kind().is_gpu() {
        cpu.max(WGPU_TOLERANCE)
    } else {
        cpu
    }
}

/// `true` (after printing `skipped on <device>: <test>: <reason>` to stderr) when the test device
/// is a GPU backend (wgpu, cuda) and the test cannot run there; call as
/// `if skip_on_wgpu(..) { return; }`.
///
/// For tests only: the skip must be visible in the test log, never a silent pass.
pub fn skip_on_wgpu(test: &str, reason: &str) -> bool {
    let kind = test_device_kind();
    let skip = kind.is_gpu();
    if skip {
        eprintln!("skipped on {kind}: {test}: {reason}");
    }
    skip
}

/// Whether tensors on `device` run on a CPU backend without autodiff (the case worth
/// splitting).
pub fn is_cpu_inference(device: &Device) -> bool {
    !device.is_autodiff() && is_cpu(device)
}

/// Whether tensors on `device` run on a CPU backend, with or without autodiff (the batch-parallel
/// training step splits only there: GPU backends parallelise inside each kernel).
pub fn is_cpu(device: &Device) -> bool {
    let device = device.clone().without_autodiff();
    #[cfg(feature = "flex")]
    if device == Device::flex() {
        return true;
    }
    #[cfg(feature = "ndarray")]
    #[allow(deprecated)] // still a supported comparison backend (docs/design.md §burn)
    if device == Device::ndarray() {
        return true;
    }
    let _ = device;
    false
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
        for name in ["tpu", "cuda:", "cuda:x", "cuda:-1", "cuda:256", "cuda0"] {
            let err = name.parse::<DeviceKind>().unwrap_err();
            assert_eq!(err, BackendError::Unknown(name.into()));
            assert!(err
                .to_string()
                .contains("expected cpu, flex, ndarray, wgpu, cuda or cuda:N"));
        }
    }

    #[test]
    fn cuda_names_carry_the_gpu_index() {
        assert_eq!("cuda".parse::<DeviceKind>(), Ok(DeviceKind::Cuda(0)));
        assert_eq!("CUDA:3".parse::<DeviceKind>(), Ok(DeviceKind::Cuda(3)));
        assert_eq!(DeviceKind::Cuda(3).to_string(), "cuda:3");
        assert_eq!(DeviceKind::Cuda(0).to_string(), "cuda");
        assert!(DeviceKind::Cuda(1).is_gpu() && !DeviceKind::Cpu.is_gpu());
    }

    #[test]
    fn missing_feature_is_a_typed_error_naming_the_feature() {
        for kind in DeviceKind::ALL {
            match device(kind) {
                Ok(_) => assert!(kind.is_compiled()),
                Err(BackendError::Unavailable { .. }) if kind.is_compiled() => {
                    // Compiled in, no GPU here (CUDA on a machine without a driver).
                    assert_eq!(kind, DeviceKind::Cuda(0));
                }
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
            DeviceKind::Wgpu | DeviceKind::Cuda(_) => assert!(!is_flex && !is_ndarray, "{name}"),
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
