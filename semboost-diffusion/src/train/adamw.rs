//! AdamW (Loshchilov & Hutter; PyTorch's `torch.optim.AdamW`, which MDM's and SemanticBoost's
//! trainers use) as one pass over each parameter on burn-flex (issue #21).
//!
//! Why: burn's [`AdamW`] composes the update from ten tensor ops, each a pass over the
//! parameter's memory and most of them a fresh buffer. At the paper's size (≈ 40 M parameters)
//! that took 100–220 ms of a 0.8–1.4 s training step on 2 cores, on one thread while the other
//! waited. Here every element's moments and weight are updated in one pass, the moments in
//! place, with large tensors split over rayon's workers.
//!
//! The arithmetic is burn's, operation for operation in `f32` (the same scalars, rounded the
//! same way, no fused multiply-add), so the result is the same to the bit
//! (`tests/adamw.rs` checks it against burn's optimiser over several steps). The state is burn's
//! [`AdamWState`], so `optimizer.bpk` files written before this stay loadable and the other way
//! round. A strided gradient is copied to a contiguous one first; every tensor this pass does
//! not cover — another backend, another dtype, AMSGrad's extra moment — goes to burn's
//! [`AdamW`] itself.

#[cfg(feature = "flex")]
use std::mem::MaybeUninit;

use burn::optim::{AdamW, AdamWConfig, AdamWState, LearningRate, Optimizer};
use burn::tensor::{Device, Tensor};

/// AdamW's hyper-parameters, as [`AdamWConfig`] takes them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamWParams {
    /// First-moment decay β₁.
    pub beta_1: f32,
    /// Second-moment decay β₂.
    pub beta_2: f32,
    /// Denominator offset ε.
    pub epsilon: f32,
    /// Decoupled weight decay λ (the weight shrinks by `lr · λ` per step).
    pub weight_decay: f32,
}

/// AdamW with a one-pass update on burn-flex and burn's [`AdamW`] everywhere else.
#[derive(Clone)]
pub struct FusedAdamW {
    #[cfg_attr(not(feature = "flex"), allow(dead_code))]
    params: AdamWParams,
    burn: AdamW,
}

impl FusedAdamW {
    /// The optimiser for `params`.
    pub fn new(params: AdamWParams) -> Self {
        let burn = AdamWConfig::new()
            .with_beta_1(params.beta_1)
            .with_beta_2(params.beta_2)
            .with_epsilon(params.epsilon)
            .with_weight_decay(params.weight_decay)
            .build();
        Self { params, burn }
    }
}

impl Optimizer for FusedAdamW {
    type State<const D: usize> = AdamWState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        #[cfg(feature = "flex")]
        let (tensor, grad, state) = match flex::step(&self.params, lr, tensor, grad, state) {
            Ok(done) => return done,
            Err(inputs) => inputs,
        };
        self.burn.step(lr, tensor, grad, state)
    }

    fn to_device<const D: usize>(state: Self::State<D>, device: &Device) -> Self::State<D> {
        AdamW::to_device(state, device)
    }
}

/// burn's bias corrections `1 − βᵗ` for step `time` (1-based), in `f32` as burn rounds them.
#[cfg(feature = "flex")]
fn bias_corrections(params: &AdamWParams, time: usize) -> (f32, f32) {
    let t = time as i32;
    (1f32 - params.beta_1.powi(t), 1f32 - params.beta_2.powi(t))
}

/// The scalars of one step of one parameter, rounded to `f32` where burn rounds them.
#[cfg(feature = "flex")]
#[derive(Clone, Copy, Debug)]
struct StepScalars {
    beta_1: f32,
    beta_2: f32,
    /// `1 − β₁`, `1 − β₂`.
    factor_1: f32,
    factor_2: f32,
    correction_1: f32,
    correction_2: f32,
    epsilon: f32,
    /// `1 − lr · λ` (1 when the decay is 0: burn then skips the product, and `w · 1 = w`).
    keep: f32,
    lr: f32,
    /// Whether the moments start here (burn's first step: `m = (1 − β₁) g`, `v = (1 − β₂) g²`).
    first: bool,
}

#[cfg(feature = "flex")]
impl StepScalars {
    fn new(params: &AdamWParams, lr: LearningRate, time: usize, first: bool) -> Self {
        let (correction_1, correction_2) = bias_corrections(params, time);
        let decay_rate = lr * params.weight_decay as f64;
        Self {
            beta_1: params.beta_1,
            beta_2: params.beta_2,
            factor_1: 1.0 - params.beta_1,
            factor_2: 1.0 - params.beta_2,
            correction_1,
            correction_2,
            epsilon: params.epsilon,
            keep: if decay_rate == 0.0 {
                1.0
            } else {
                (1.0 - decay_rate) as f32
            },
            lr: lr as f32,
            first,
        }
    }

    /// The new weight from the old `w` and the updated moments `m`, `v`, in burn's order of
    /// operations.
    #[inline(always)]
    fn weight(&self, w: f32, m: f32, v: f32) -> f32 {
        let m_hat = m / self.correction_1;
        let v_hat = v / self.correction_2;
        let delta = m_hat / (v_hat.sqrt() + self.epsilon);
        w * self.keep - delta * self.lr
    }
}

/// One parameter's buffers (or a chunk of them): the weights and gradients read, the moments
/// `m`, `v` updated in place, the new weights written to `out`. All are the same length.
#[cfg(feature = "flex")]
struct Buffers<'a> {
    weights: &'a [f32],
    grads: &'a [f32],
    m: &'a mut [f32],
    v: &'a mut [f32],
    out: &'a mut [MaybeUninit<f32>],
}

/// One element-wise pass over [`Buffers`].
#[cfg(feature = "flex")]
type UpdateKernel = fn(&StepScalars, Buffers<'_>);

/// Updates every element of `all`, in parallel chunks.
#[cfg(feature = "flex")]
fn update_all(scalars: &StepScalars, all: Buffers<'_>) {
    use crate::train::flex_tensors::ELEMENTS_PER_TASK;
    use rayon::prelude::*;
    let kernel = update_kernel();
    let n = ELEMENTS_PER_TASK;
    if all.weights.len() <= n {
        kernel(scalars, all);
        return;
    }
    all.weights
        .par_chunks(n)
        .zip(all.grads.par_chunks(n))
        .zip(all.m.par_chunks_mut(n))
        .zip(all.v.par_chunks_mut(n).zip(all.out.par_chunks_mut(n)))
        .for_each(|(((weights, grads), m), (v, out))| {
            kernel(
                scalars,
                Buffers {
                    weights,
                    grads,
                    m,
                    v,
                    out,
                },
            )
        });
}

/// The widest compiled variant of the update loop this CPU runs. Each is the same IEEE
/// arithmetic (the compiler may not contract `a·b + c` into a fused multiply-add), so all
/// give the same bits; only the vector width differs.
#[cfg(feature = "flex")]
fn update_kernel() -> UpdateKernel {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F (checked just above).
        return |s, b| unsafe { update_avx512(s, b) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return |s, b| unsafe { update_avx2(s, b) };
    }
    update_loop
}

/// Defines `$name`: [`update_loop`] compiled with the target features `$features` (the loop is
/// vectorised by the compiler at that width). Callers check the CPU has them.
macro_rules! update_compiled_for {
    ($name:ident, $features:literal) => {
        #[cfg(all(feature = "flex", target_arch = "x86_64"))]
        #[target_feature(enable = $features)]
        unsafe fn $name(s: &StepScalars, buffers: Buffers<'_>) {
            update_loop(s, buffers);
        }
    };
}

update_compiled_for!(update_avx512, "avx512f");
update_compiled_for!(update_avx2, "avx2");

/// The update of one chunk, branch-free inside its loops so that they vectorise.
#[cfg(feature = "flex")]
#[inline(always)]
fn update_loop(s: &StepScalars, b: Buffers<'_>) {
    let moments = b.m.iter_mut().zip(b.v.iter_mut());
    let elements = b
        .weights
        .iter()
        .zip(b.grads)
        .zip(moments)
        .zip(b.out.iter_mut());
    if s.first {
        for (((&w, &g), (m, v)), out) in elements {
            *m = g * s.factor_1;
            *v = (g * g) * s.factor_2;
            out.write(s.weight(w, *m, *v));
        }
    } else {
        for (((&w, &g), (m, v)), out) in elements {
            *m = *m * s.beta_1 + g * s.factor_1;
            *v = *v * s.beta_2 + (g * g) * s.factor_2;
            out.write(s.weight(w, *m, *v));
        }
    }
}

#[cfg(feature = "flex")]
mod flex {
    //! The one-pass update on burn-flex tensors.

    use super::*;
    use crate::train::flex_tensors::{contiguous_f32, from_flex, in_place, values};
    use burn::optim::AdaptiveMomentumState;
    use burn_flex::FlexTensor;

    /// The step's inputs handed back when they are not all `f32` burn-flex tensors of one
    /// shape (or the state carries AMSGrad's moment), for burn's optimiser to take.
    type Inputs<const D: usize> = (Tensor<D>, Tensor<D>, Option<AdamWState<D>>);
    type Done<const D: usize> = (Tensor<D>, Option<AdamWState<D>>);

    /// One step on burn-flex, or the inputs back untouched.
    pub(super) fn step<const D: usize>(
        params: &AdamWParams,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<AdamWState<D>>,
    ) -> Result<Done<D>, Inputs<D>> {
        let Some(inputs) = FlexInputs::of(&tensor, &grad, state.as_ref()) else {
            return Err((tensor, grad, state));
        };
        let time = state.as_ref().map_or(1, |s| s.momentum.time + 1);
        // The flex handles now hold the only other references: dropping these lets the
        // moments be updated in their own buffers.
        drop((tensor, grad, state));
        let shape = inputs.weights.layout().shape().clone();
        let scalars = StepScalars::new(params, lr, time, inputs.moments.is_none());
        let (mut m, mut v) = match inputs.moments {
            Some((m, v)) => (in_place(m), in_place(v)),
            None => (zeros_like(&inputs.grads), zeros_like(&inputs.grads)),
        };
        let len = shape.num_elements();
        let mut updated = Vec::with_capacity(len);
        update_all(
            &scalars,
            Buffers {
                weights: values(&inputs.weights),
                grads: values(&inputs.grads),
                m: m.storage_mut::<f32>(),
                v: v.storage_mut::<f32>(),
                out: &mut updated.spare_capacity_mut()[..len],
            },
        );
        // SAFETY: `update_all` wrote every one of the first `len` elements.
        unsafe { updated.set_len(len) };
        let updated = FlexTensor::from_data(burn::tensor::TensorData::new(updated, shape));
        let momentum = AdaptiveMomentumState::new(time, from_flex(m), from_flex(v));
        Ok((from_flex(updated), Some(AdamWState::new(momentum))))
    }

    /// A step's tensors as contiguous `f32` burn-flex tensors.
    struct FlexInputs {
        weights: FlexTensor,
        grads: FlexTensor,
        /// The moments, `None` on the first step.
        moments: Option<(FlexTensor, FlexTensor)>,
    }

    impl FlexInputs {
        /// The weight, its gradient and its moments (when there are any yet), if all are `f32`
        /// burn-flex tensors of one shape and there is no AMSGrad moment.
        fn of<const D: usize>(
            tensor: &Tensor<D>,
            grad: &Tensor<D>,
            state: Option<&AdamWState<D>>,
        ) -> Option<Self> {
            let shape = tensor.shape();
            let flex = |t: &Tensor<D>| (t.shape() == shape).then(|| contiguous_f32(t)).flatten();
            let moments = match state {
                None => None,
                Some(s) if s.momentum.max_moment_2.is_some() => return None,
                Some(s) => Some((flex(&s.momentum.moment_1)?, flex(&s.momentum.moment_2)?)),
            };
            Some(Self {
                weights: flex(tensor)?,
                grads: flex(grad)?,
                moments,
            })
        }
    }

    fn zeros_like(tensor: &FlexTensor) -> FlexTensor {
        FlexTensor::zeros(tensor.layout().shape().clone(), burn::tensor::DType::F32)
    }
}

#[cfg(all(test, feature = "flex"))]
mod tests {
    use super::*;

    const PARAMS: AdamWParams = AdamWParams {
        beta_1: 0.9,
        beta_2: 0.999,
        epsilon: 1e-8,
        weight_decay: 0.01,
    };

    /// `kernel`'s new weights for one step of `weights` from moments `m`, `v`.
    fn run(
        kernel: UpdateKernel,
        s: &StepScalars,
        weights: &[f32],
        grads: &[f32],
        m: &mut [f32],
        v: &mut [f32],
    ) -> Vec<f32> {
        let mut out = vec![MaybeUninit::new(f32::NAN); weights.len()];
        let buffers = Buffers {
            weights,
            grads,
            m,
            v,
            out: &mut out,
        };
        kernel(s, buffers);
        // SAFETY: every element was initialised above.
        out.iter().map(|o| unsafe { o.assume_init() }).collect()
    }

    #[test]
    fn bias_corrections_are_burns_f32_powers() {
        assert_eq!(bias_corrections(&PARAMS, 1), (1.0 - 0.9f32, 1.0 - 0.999f32));
        let (c1, c2) = bias_corrections(&PARAMS, 3);
        assert_eq!(c1, 1.0 - 0.9f32 * 0.9 * 0.9);
        assert_eq!(c2, 1.0 - 0.999f32.powi(3));
    }

    /// Adam's first step moves a weight by ≈ lr against its gradient's sign (m̂ / √v̂ is ±1 when
    /// m and v start from this gradient), after the decay.
    #[test]
    fn first_step_moves_each_weight_by_the_learning_rate() {
        let s = StepScalars::new(&PARAMS, 0.1, 1, true);
        let (mut m, mut v) = ([0.0], [0.0]);
        let w = run(update_loop, &s, &[2.0], &[-3.0], &mut m, &mut v)[0];
        let decayed = 2.0 * (1.0 - 0.1 * 0.01) as f32;
        assert!((w - (decayed + 0.1)).abs() < 1e-6, "{w}");
        assert!((m[0] - -0.3).abs() < 1e-6 && (v[0] - 9.0 * 0.001).abs() < 1e-6);
    }

    #[test]
    fn chunks_cover_every_element_once() {
        let n = 3 * crate::train::flex_tensors::ELEMENTS_PER_TASK + 5;
        let weights: Vec<f32> = (0..n).map(|i| i as f32).collect();
        let grads = vec![1.0; n];
        let (mut m, mut v) = (vec![0.0; n], vec![0.0; n]);
        let mut out = vec![MaybeUninit::new(f32::NAN); n];
        let scalars = StepScalars::new(&PARAMS, 0.0, 1, true);
        let buffers = Buffers {
            weights: &weights,
            grads: &grads,
            m: &mut m,
            v: &mut v,
            out: &mut out,
        };
        update_all(&scalars, buffers);
        for (i, o) in out.iter().enumerate() {
            // SAFETY: every element was initialised above.
            assert_eq!(unsafe { o.assume_init() }, i as f32, "element {i}");
        }
        assert!(m.iter().all(|&m| m == 1.0 - 0.9f32));
    }

    /// Every compiled variant this CPU can run, by name. Machines differ (AVX-512 on one, AVX2
    /// only on another), so each is checked where it runs; the ones skipped are printed.
    fn variants() -> Vec<(&'static str, UpdateKernel)> {
        let mut variants: Vec<(&'static str, UpdateKernel)> = vec![("scalar loop", update_loop)];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: only called on this CPU, which has AVX2.
                variants.push(("avx2", |s, b| unsafe { update_avx2(s, b) }));
            } else {
                eprintln!("NOTICE: CPU lacks AVX2: the avx2 AdamW kernel is not tested here");
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: only called on this CPU, which has AVX-512F.
                variants.push(("avx512f", |s, b| unsafe { update_avx512(s, b) }));
            } else {
                eprintln!("NOTICE: CPU lacks AVX-512F: the avx512 AdamW kernel is not tested here");
            }
        }
        variants.push(("dispatch", update_kernel()));
        variants
    }

    /// Each variant gives the scalar loop's bits, on a length that leaves a vector tail, for a
    /// first and a later step, with and without decay, with zero and huge gradients in.
    #[test]
    fn every_kernel_variant_gives_the_scalar_loops_bits() {
        let n = 1003;
        let w: Vec<f32> = (0..n).map(|i| (i as f32 * 0.7).sin()).collect();
        let mut g: Vec<f32> = (0..n).map(|i| (i as f32 * 1.3).cos() * 1e-3).collect();
        g[0] = 0.0;
        g[1] = 3e30;
        let m0: Vec<f32> = (0..n).map(|i| (i as f32 * 0.11).sin() * 1e-3).collect();
        let v0: Vec<f32> = (0..n)
            .map(|i| (i as f32 * 0.05).cos().abs() * 1e-6)
            .collect();
        for (lr, time, first) in [(1e-3, 1, true), (3e-4, 7, false), (0.0, 2, false)] {
            for params in [
                PARAMS,
                AdamWParams {
                    weight_decay: 0.0,
                    ..PARAMS
                },
            ] {
                let s = StepScalars::new(&params, lr, time, first);
                let (mut m, mut v) = (m0.clone(), v0.clone());
                let want = run(update_loop, &s, &w, &g, &mut m, &mut v);
                for (name, kernel) in variants() {
                    let (mut m2, mut v2) = (m0.clone(), v0.clone());
                    let got = run(kernel, &s, &w, &g, &mut m2, &mut v2);
                    let bits = |x: &[f32]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&got), bits(&want), "{name}: weights, {s:?}");
                    assert_eq!(bits(&m2), bits(&m), "{name}: first moments");
                    assert_eq!(bits(&v2), bits(&v), "{name}: second moments");
                }
            }
        }
    }
}
