//! Gradient clipping by the global L2 norm over all parameters (PyTorch's
//! `clip_grad_norm_`, which MDM-style trainers use). burn's own `GradientClipping::Norm` clips each
//! tensor separately, which changes the update direction; this keeps it.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::Tensor;

/// Added to the norm before dividing (PyTorch's 1e-6): avoids 0/0 for all-zero gradients.
const NORM_EPS: f32 = 1e-6;

/// The global L2 norm of `grads` over the parameters of `module`.
pub fn global_grad_norm<M: Module>(module: &M, grads: &GradientsParams) -> f32 {
    let mut visitor = SquaredNorm { grads, total: None };
    module.visit(&mut visitor);
    visitor
        .total
        .map(|t| t.into_scalar::<f32>().sqrt())
        .unwrap_or(0.0)
}

/// Scales every gradient by min(1, max_norm / (‖g‖ + ε)) and returns the norm before clipping.
pub fn clip_grad_norm<M: Module>(module: &M, grads: &mut GradientsParams, max_norm: f32) -> f32 {
    let norm = global_grad_norm(module, grads);
    clip_to_max_norm(module, grads, norm, max_norm);
    norm
}

/// [`clip_grad_norm`] for gradients whose global norm `norm` is already known.
pub fn clip_to_max_norm<M: Module>(
    module: &M,
    grads: &mut GradientsParams,
    norm: f32,
    max_norm: f32,
) {
    let coef = max_norm / (norm + NORM_EPS);
    if coef < 1.0 {
        module.visit(&mut Scale { grads, coef });
    }
}

struct SquaredNorm<'a> {
    grads: &'a GradientsParams,
    total: Option<Tensor<1>>,
}

impl ModuleVisitor for SquaredNorm<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(grad) = self.grads.get::<D>(param.id) {
            let squared = grad.square().sum();
            self.total = Some(match self.total.take() {
                Some(total) => total + squared,
                None => squared,
            });
        }
    }
}

struct Scale<'a> {
    grads: &'a mut GradientsParams,
    coef: f32,
}

impl ModuleVisitor for Scale<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(grad) = self.grads.remove::<D>(param.id) {
            self.grads.register(param.id, grad.mul_scalar(self.coef));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{Linear, LinearConfig};
    use burn::tensor::Distribution;

    /// f32 round-off of a norm over a few dozen terms.
    const F32_TOLERANCE: f32 = 1e-4;

    fn grads() -> (Linear, GradientsParams) {
        let device = semboost_model::test_device().autodiff();
        let model = LinearConfig::new(4, 3).init(&device);
        let x = Tensor::<2>::random([5, 4], Distribution::Default, &device);
        let loss = model.forward(x).square().sum().mul_scalar(10.0);
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        (model, grads)
    }

    #[test]
    fn clipping_scales_the_global_norm_to_the_limit() {
        let (model, mut grads) = grads();
        let before = global_grad_norm(&model, &grads);
        assert!(before > 0.5, "test needs a large gradient, got {before}");
        let reported = clip_grad_norm(&model, &mut grads, 0.5);
        assert!((reported - before).abs() < F32_TOLERANCE);
        let after = global_grad_norm(&model, &grads);
        assert!((after - 0.5).abs() < F32_TOLERANCE, "{after}");
    }

    #[test]
    fn small_gradients_are_left_alone() {
        let (model, mut grads) = grads();
        let before = global_grad_norm(&model, &grads);
        clip_grad_norm(&model, &mut grads, before * 2.0);
        assert!((global_grad_norm(&model, &grads) - before).abs() < F32_TOLERANCE);
    }
}
