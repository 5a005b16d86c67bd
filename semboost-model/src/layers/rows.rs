//! A [`Linear`] applied to a `(..., d_in)` tensor as one `(rows, d_in) × (d_in, d_out)` product,
//! as PyTorch's `F.linear` runs it (issue #21: the training step).
//!
//! Why: burn's `linear` keeps a `(B, T, d_in)` input batched whenever `T` is not a multiple of its
//! 32-row tile and folding would make the output less square (burn-std's
//! `MatmulTransformPolicy::BetterTiling`), which holds for every frame count of the models here
//! (`T` = 121, 197, …). On burn's autodiff backend the weight's gradient is then `B` products of
//! depth `T` against the broadcast weight and a sum of `B` `(d_in, d_out)` matrices; folded, it is
//! one product of depth `B·T`. The forward's values are the same dot products either way.

use burn::nn::Linear;
use burn::tensor::Tensor;

/// [`Linear::forward`] over the rows of every leading dimension at once.
pub trait ForwardRows {
    /// `x · W + b` for every row of `x`.
    ///
    /// # Shapes
    /// - `x`: `(..., d_in)`
    /// - output: `(..., d_out)`
    fn forward_rows<const D: usize>(&self, x: Tensor<D>) -> Tensor<D>;
}

impl ForwardRows for Linear {
    fn forward_rows<const D: usize>(&self, x: Tensor<D>) -> Tensor<D> {
        let mut dims = x.dims();
        let rows = dims[..D - 1].iter().product();
        let y = linear_rows(self, x.reshape([rows, dims[D - 1]]));
        dims[D - 1] = y.dims()[1];
        y.reshape(dims)
    }
}

/// The fused training op on burn-flex's autodiff backend ([`crate::fused::linear`]), burn's
/// module elsewhere.
fn linear_rows(linear: &Linear, x: Tensor<2>) -> Tensor<2> {
    #[cfg(feature = "flex")]
    return crate::fused::linear(linear, x);
    #[cfg(not(feature = "flex"))]
    linear.forward(x)
}

#[cfg(test)]
mod tests {
    use burn::nn::LinearConfig;
    use burn::tensor::{Distribution, Tensor, Tolerance};

    use super::ForwardRows;
    use crate::backend::test_device;

    #[test]
    fn folded_rows_give_the_batched_values_and_gradients() {
        let device = test_device().autodiff();
        let linear = LinearConfig::new(6, 5).init(&device);
        let x =
            Tensor::<3>::random([3, 7, 6], Distribution::Normal(0.0, 1.0), &device).require_grad();
        let batched = linear.forward(x.clone());
        let folded = linear.forward_rows(x.clone());
        assert_eq!(folded.dims(), [3, 7, 5]);
        folded
            .to_data()
            .assert_approx_eq::<f32>(&batched.to_data(), Tolerance::absolute(1e-6));
        let weight_grad = |y: Tensor<3>| {
            let grads = (y.clone() * y).sum().backward();
            linear.weight.grad(&grads).expect("the weight is trained")
        };
        weight_grad(folded)
            .to_data()
            .assert_approx_eq::<f32>(&weight_grad(batched).to_data(), Tolerance::absolute(1e-5));
    }
}
