//! The sum of the batch-parallel chunks' gradients ([`crate::train::parallel`], issue #21).
//!
//! Why not burn's `GradientsAccumulator`: it adds each parameter's gradients with one
//! single-threaded tensor op, which took 40–80 ms of a paper-size step (≈ 40 M parameters) with
//! the second core idle. Here the additions on burn-flex run over both cores, into the first
//! chunk's buffer. Every element is still `g₀ + g₁ (+ g₂ …)` in chunk order, so the sum is the
//! same to the bit as burn's. The last addition also sums the squares of what it writes, so the
//! step's global gradient norm needs no pass of its own (11–20 ms at the paper's size).

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::Tensor;

/// The chunks' gradients summed.
pub struct SummedGradients {
    /// Σ of the parts, per parameter.
    pub grads: GradientsParams,
    /// The global L2 norm of `grads`, when every summed parameter's squares were taken on the
    /// way (burn-flex, two or more parts); `None` otherwise.
    pub norm: Option<f32>,
}

/// Σ of `parts` (in order) for every parameter of `model` that has a gradient in any part.
pub fn sum_gradients<M: Module>(model: &M, parts: Vec<GradientsParams>) -> SummedGradients {
    let mut visitor = SumParts {
        parts,
        sum: GradientsParams::new(),
        squares: Some(0.0),
    };
    model.visit(&mut visitor);
    SummedGradients {
        grads: visitor.sum,
        norm: visitor.squares.map(|s| s.sqrt() as f32),
    }
}

struct SumParts {
    parts: Vec<GradientsParams>,
    sum: GradientsParams,
    /// Σ of the squares of every gradient summed so far; `None` once one was not measured.
    squares: Option<f64>,
}

impl ModuleVisitor for SumParts {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let mut grads: Vec<Tensor<D>> = self
            .parts
            .iter_mut()
            .filter_map(|part| part.remove::<D>(param.id))
            .collect();
        let Some(last) = grads.pop() else {
            return;
        };
        let (sum, squares) = match grads.into_iter().reduce(add) {
            Some(sum) => add_measuring(sum, last),
            None => (last, None),
        };
        self.squares = self.squares.zip(squares).map(|(total, s)| total + s);
        self.sum.register(param.id, sum);
    }
}

/// `sum + next`, on both cores and in `sum`'s buffer where it can be.
fn add<const D: usize>(sum: Tensor<D>, next: Tensor<D>) -> Tensor<D> {
    add_measuring(sum, next).0
}

/// [`add`], with the sum of the squares of the result when it ran on burn-flex.
fn add_measuring<const D: usize>(sum: Tensor<D>, next: Tensor<D>) -> (Tensor<D>, Option<f64>) {
    #[cfg(feature = "flex")]
    let (sum, next) = match flex::add(sum, next) {
        Ok((total, squares)) => return (total, Some(squares)),
        Err(operands) => operands,
    };
    (sum.add(next), None)
}

#[cfg(feature = "flex")]
mod flex {
    use burn::tensor::Tensor;
    use rayon::prelude::*;

    use crate::train::flex_tensors::{
        contiguous_f32, from_flex, in_place, values, ELEMENTS_PER_TASK,
    };

    /// `sum + next` and the sum of its squares, for `f32` burn-flex tensors of one shape; else
    /// the operands back.
    pub(super) fn add<const D: usize>(
        sum: Tensor<D>,
        next: Tensor<D>,
    ) -> Result<(Tensor<D>, f64), (Tensor<D>, Tensor<D>)> {
        let operands = (sum.shape() == next.shape())
            .then(|| Some((contiguous_f32(&sum)?, contiguous_f32(&next)?)))
            .flatten();
        let Some((total, next_flex)) = operands else {
            return Err((sum, next));
        };
        // The flex handles now hold the only other references, so `total` may be written in
        // its own buffer.
        drop((sum, next));
        let mut total = in_place(total);
        let squares = add_into(total.storage_mut::<f32>(), values(&next_flex));
        Ok((from_flex(total), squares))
    }

    /// `total[i] += next[i]`, in chunks over rayon's workers; returns Σ total[i]², summed in
    /// `f64` chunk by chunk in order, so it does not depend on which thread ran which chunk.
    /// Each square is taken in `f32`, as burn's norm takes it: a gradient element past
    /// ≈ 1.8e19 still makes the norm infinite, and the step stops with a non-finite gradient
    /// instead of letting AdamW's second moment overflow.
    pub(super) fn add_into(total: &mut [f32], next: &[f32]) -> f64 {
        let add = |(t, n): (&mut [f32], &[f32])| {
            t.iter_mut().zip(n).fold(0.0f64, |squares, (t, n)| {
                *t += *n;
                squares + f64::from(*t * *t)
            })
        };
        if total.len() <= ELEMENTS_PER_TASK {
            return add((total, next));
        }
        let partial: Vec<f64> = total
            .par_chunks_mut(ELEMENTS_PER_TASK)
            .zip(next.par_chunks(ELEMENTS_PER_TASK))
            .map(add)
            .collect();
        partial.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{Linear, LinearConfig};
    use burn::optim::GradientsAccumulator;
    use burn::tensor::TensorData;

    /// Three chunks' gradients of a layer with more weights than one parallel chunk.
    fn parts() -> (Linear, Vec<GradientsParams>) {
        let device = semboost_model::test_device().autodiff();
        let model = LinearConfig::new(256, 160).init(&device);
        let parts = (0..3)
            .map(|p| {
                let x: Vec<f32> = (0..3 * 256).map(|i| ((i * (p + 2)) as f32).sin()).collect();
                let x = Tensor::<2>::from_data(TensorData::new(x, [3, 256]), &device);
                let loss = model.forward(x).powi_scalar(2).mean();
                GradientsParams::from_grads(loss.backward(), &model)
            })
            .collect();
        (model, parts)
    }

    fn bits<const D: usize>(grads: &GradientsParams, param: &Param<Tensor<D>>) -> Vec<u32> {
        let values = grads.get::<D>(param.id).expect("gradient").into_data();
        let values = values.try_to_vec::<f32>().expect("f32");
        values.iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn the_sum_is_burns_accumulated_gradients_to_the_bit() {
        let (model, parts) = parts();
        let mut accumulated = GradientsAccumulator::<Linear>::new();
        let mut copies = Vec::new();
        for part in parts {
            let mut copy = GradientsParams::new();
            let weight = part.get::<2>(model.weight.id).expect("weight gradient");
            copy.register(model.weight.id, weight);
            let bias = model.bias.as_ref().expect("bias");
            copy.register(bias.id, part.get::<1>(bias.id).expect("bias gradient"));
            copies.push(copy);
            accumulated.accumulate(&model, part);
        }
        let want = accumulated.grads();
        let summed = sum_gradients(&model, copies);
        let on_flex = cfg!(feature = "flex")
            && semboost_model::backend::test_device_kind() == semboost_model::DeviceKind::Cpu;
        match summed.norm {
            Some(norm) => {
                let reference = crate::train::clip::global_grad_norm(&model, &want);
                let gap = (norm - reference).abs();
                assert!(gap <= 1e-6 * reference, "{norm} vs {reference}");
            }
            None => assert!(!on_flex, "burn-flex measures the norm on the way"),
        }
        let got = summed.grads;
        assert_eq!(bits(&got, &model.weight), bits(&want, &model.weight));
        let bias = model.bias.as_ref().expect("bias");
        assert_eq!(bits(&got, bias), bits(&want, bias));
    }

    #[cfg(feature = "flex")]
    #[test]
    fn chunked_addition_adds_every_element_once() {
        let n = 2 * crate::train::flex_tensors::ELEMENTS_PER_TASK + 3;
        let mut total: Vec<f32> = (0..n).map(|i| i as f32).collect();
        let next = vec![0.5; n];
        let squares = flex::add_into(&mut total, &next);
        assert!(total.iter().enumerate().all(|(i, t)| *t == i as f32 + 0.5));
        let want: f64 = (0..n).map(|i| (i as f64 + 0.5).powi(2)).sum();
        assert!((squares - want).abs() <= 1e-7 * want, "{squares} vs {want}");
        let mut huge = vec![0.0f32, 2e19];
        let overflowing = flex::add_into(&mut huge, &[0.0, 0.0]);
        assert!(overflowing.is_infinite(), "{overflowing}");
    }
}
