//! The one-pass AdamW (`semboost_diffusion::train::FusedAdamW`) against burn's `AdamW`: the same
//! weights and moments to the bit over several steps, and either one resuming the other's
//! saved state (issue #21: training results must not change).

use burn::module::Param;
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use semboost_diffusion::train::OptimizerConfig;

/// 256 × 160 weights: more elements than one of the update's parallel chunks, so the split
/// over threads is exercised too.
const INPUTS: usize = 256;
const OUTPUTS: usize = 160;

fn config(weight_decay: f32) -> OptimizerConfig {
    OptimizerConfig {
        weight_decay,
        ..OptimizerConfig::default()
    }
}

fn burns(config: &OptimizerConfig) -> ModuleOptimizer {
    AdamWConfig::new()
        .with_beta_1(config.beta1)
        .with_beta_2(config.beta2)
        .with_epsilon(config.epsilon)
        .with_weight_decay(config.weight_decay)
        .init()
}

fn device() -> Device {
    semboost_model::test_device().autodiff()
}

/// A layer with weights and biases `sin(i) / 10`, so every run starts from the same numbers.
fn layer(device: &Device) -> Linear {
    let mut linear = LinearConfig::new(INPUTS, OUTPUTS).init(device);
    let sines = |n: usize| (0..n).map(|i| (i as f32).sin() * 0.1).collect::<Vec<f32>>();
    linear.weight = Param::from_tensor(Tensor::from_data(
        TensorData::new(sines(INPUTS * OUTPUTS), [INPUTS, OUTPUTS]),
        device,
    ));
    linear.bias = Some(Param::from_tensor(Tensor::from_data(
        TensorData::new(sines(OUTPUTS), [OUTPUTS]),
        device,
    )));
    linear
}

/// The gradients of a loss that differs from step to step (so the moments do too).
fn gradients(linear: &Linear, step: usize, device: &Device) -> GradientsParams {
    let x: Vec<f32> = (0..4 * INPUTS)
        .map(|i| ((i * (step + 3)) as f32 * 0.37).cos())
        .collect();
    let x = Tensor::<2>::from_data(TensorData::new(x, [4, INPUTS]), device);
    let loss = linear.forward(x).powi_scalar(2).mean();
    GradientsParams::from_grads(loss.backward(), linear)
}

fn step(optimizer: &mut ModuleOptimizer, linear: Linear, step: usize, device: &Device) -> Linear {
    let grads = gradients(&linear, step, device);
    let lr = 1e-3 / (1.0 + step as f64);
    optimizer.step(lr, linear, grads)
}

fn values(linear: &Linear) -> Vec<f32> {
    let mut v = linear
        .weight
        .val()
        .into_data()
        .try_to_vec::<f32>()
        .expect("f32");
    let bias = linear.bias.as_ref().expect("bias").val();
    v.extend(bias.into_data().try_to_vec::<f32>().expect("f32"));
    v
}

fn assert_same_bits(a: &Linear, b: &Linear, what: &str) {
    let (a, b) = (values(a), values(b));
    let differing = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .count();
    assert_eq!(
        differing,
        0,
        "{what}: {differing} of {} weights differ",
        a.len()
    );
}

#[test]
fn one_pass_adamw_gives_burns_weights_to_the_bit() {
    let device = device();
    for decay in [0.0, 0.01] {
        let config = config(decay);
        let (mut fused, mut reference) = (config.init(), burns(&config));
        let (mut a, mut b) = (layer(&device), layer(&device));
        for s in 0..6 {
            a = step(&mut fused, a, s, &device);
            b = step(&mut reference, b, s, &device);
            assert_same_bits(&a, &b, &format!("decay {decay}, step {s}"));
        }
        assert!(values(&a) != values(&layer(&device)), "the weights moved");
    }
}

#[test]
fn each_resumes_the_others_saved_state() {
    let device = device();
    let config = config(0.01);
    // Two steps with burn's, then its state continued by the fused one, and the reverse.
    for fused_first in [false, true] {
        let first = || {
            if fused_first {
                config.init()
            } else {
                burns(&config)
            }
        };
        let second = || {
            if fused_first {
                burns(&config)
            } else {
                config.init()
            }
        };
        let mut start = first();
        let mut model = layer(&device);
        for s in 0..2 {
            model = step(&mut start, model, s, &device);
        }
        let record = start.to_record();
        let mut resumed = second().load_record(record);
        let mut continued = start;
        let (mut a, mut b) = (model.clone(), model);
        for s in 2..5 {
            a = step(&mut resumed, a, s, &device);
            b = step(&mut continued, b, s, &device);
        }
        assert_same_bits(&a, &b, &format!("fused first: {fused_first}"));
    }
}

/// Adam's first step moves every weight that has a gradient by about the learning rate against
/// the gradient's sign (on any backend: in the wgpu CI pass the update is burn's own).
#[test]
fn the_step_moves_weights_against_the_gradient() {
    let device = device();
    let mut optimizer = config(0.0).init();
    let model = layer(&device);
    let before = values(&model);
    let grads = gradients(&model, 0, &device);
    let g = grads
        .get::<2>(model.weight.id)
        .expect("weight gradient")
        .into_data()
        .try_to_vec::<f32>()
        .expect("f32");
    let after = values(&optimizer.step(1e-3, model.clone(), grads));
    let against = before
        .iter()
        .zip(&after)
        .zip(&g)
        .filter(|((b, a), g)| **g != 0.0 && (*a - *b) * g.signum() < 0.0)
        .count();
    let moved = g.iter().filter(|g| **g != 0.0).count();
    assert!(moved > 0);
    assert_eq!(
        against, moved,
        "every weight with a gradient steps against it"
    );
}
