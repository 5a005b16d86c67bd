//! What a sampler imposes on the model's x̂0 at every denoising step: the generalisation of
//! MDM's inpainting line (`model_output = model_output · ~mask + inpainted_motion · mask` in
//! `p_mean_variance`) to any projection of x̂0 onto a set of motions, as GMD's imputation and
//! OmniControl's spatial control do. Editing imposes [`crate::Inpainting`] (kept entries) and a
//! [`crate::RootPath`] (where the root is); trajectory control the root path alone.
//!
//! The noise is never constrained; the constrained x̂0 drives the DDPM/DDIM update, so the next
//! step's x_t agrees with it and the model adapts the free part, and the last step returns x̂0
//! itself, so a projection's targets hold exactly in the sample.

use burn::tensor::{Tensor, TensorData};

use crate::error::{DiffusionError, Result};
use crate::host::read_back;
use crate::inpaint::Inpainting;

/// A projection of x̂0, applied after every model call.
pub trait X0Constraint {
    /// `(B, N, F)` of the samples it was built for.
    fn dims(&self) -> [usize; 3];

    /// x̂0 with the constraint imposed.
    ///
    /// # Shapes
    /// - `x0`: [`X0Constraint::dims`]; output the same
    fn impose(&self, x0: Tensor<3>) -> Result<Tensor<3>>;

    /// Whether a DDIM step keeps the model's own noise estimate, so that the constraint's change
    /// of x̂0 reaches x_{t−1} in full. MDM's inpainting (`ddim_sample` after
    /// `p_mean_variance`) re-derives the noise from the constrained x̂0, which keeps only
    /// √ᾱ_{t−1} − √(1 − ᾱ_{t−1})·√ᾱ_t/√(1 − ᾱ_t) of the change: almost nothing until the last
    /// steps, so the body is denoised around the unconstrained root and the feet slide under the
    /// imposed one. [`crate::Inpainting`] keeps MDM's rule (editing matches the reference); the
    /// control projections propagate.
    fn propagates(&self) -> bool {
        false
    }
}

impl X0Constraint for Inpainting {
    fn dims(&self) -> [usize; 3] {
        Inpainting::dims(self)
    }

    fn impose(&self, x0: Tensor<3>) -> Result<Tensor<3>> {
        Ok(self.apply(x0))
    }
}

/// Several constraints, imposed in order (later ones see earlier ones' result).
pub struct Constraints<'a>(Vec<&'a dyn X0Constraint>);

impl<'a> Constraints<'a> {
    /// At least one constraint, all built for the same dims.
    pub fn new(all: impl IntoIterator<Item = &'a dyn X0Constraint>) -> Result<Self> {
        let all: Vec<_> = all.into_iter().collect();
        let Some(first) = all.first().map(|c| c.dims()) else {
            return Err(DiffusionError::input("no x̂0 constraint given"));
        };
        if let Some(other) = all.iter().find(|c| c.dims() != first) {
            return Err(DiffusionError::shape(
                "x̂0 constraints",
                format!("{first:?} for every constraint"),
                &other.dims(),
            ));
        }
        Ok(Self(all))
    }
}

impl X0Constraint for Constraints<'_> {
    fn dims(&self) -> [usize; 3] {
        self.0.first().map(|c| c.dims()).unwrap_or_default()
    }

    fn impose(&self, x0: Tensor<3>) -> Result<Tensor<3>> {
        self.0.iter().try_fold(x0, |x, c| c.impose(x))
    }

    fn propagates(&self) -> bool {
        self.0.iter().any(|c| c.propagates())
    }
}

/// A host-side projection's frame: x̂0's values (row-major `(B, N, F)`) read back, changed in
/// place by `change`, and sent back to x̂0's device.
pub(crate) fn on_host(x0: Tensor<3>, change: impl FnOnce(&mut [f32])) -> Result<Tensor<3>> {
    let device = x0.device();
    let dims = x0.dims();
    let mut values = read_back(x0)?;
    change(&mut values);
    Ok(Tensor::from_data(TensorData::new(values, dims), &device))
}
