//! Cost of a 3-caption DoubleTake long motion against one segment of the same length and steps,
//! at the paper's CAMD size (issue #19: at most 3.5×). A measurement, not a timed test: run with
//! `cargo test -p semboost-diffusion --test long_motion_cost -- --ignored --nocapture`.

use std::ops::ControlFlow;
use std::time::Instant;

use burn::tensor::{Distribution, Tensor, TensorData};
use semboost_diffusion::long_motion::double_take_sample;
use semboost_diffusion::{
    BetaSchedule, DoubleTake, LongPlan, NoiseSchedule, Respacing, Sampler, SamplerConfig,
    SamplerKind,
};
use semboost_model::{Arch, Denoiser, DenoiserSpec, TextCondition};

/// HumanML3D's window, CAMD's paper length.
const FRAMES: usize = 196;
const STEPS: usize = 20;

fn text(b: usize, device: &burn::tensor::Device) -> TextCondition {
    let normal = Distribution::Normal(0.0, 1.0);
    TextCondition {
        sentence: Tensor::random([b, 512], normal, device),
        words: Tensor::random([b, 77, 512], normal, device),
        word_mask: Tensor::from_data(TensorData::new(vec![true; b * 77], [b, 77]), device),
    }
}

#[test]
#[ignore = "a measurement (tens of seconds), not a test"]
fn three_segments_cost_at_most_three_and_a_half_segments() {
    let device = semboost_model::test_device();
    let model = DenoiserSpec::preset(Arch::Camd)
        .resolve()
        .unwrap()
        .init(&device)
        .unwrap();
    let base = NoiseSchedule::new(BetaSchedule::Cosine, 1000).unwrap();
    let sampler = Sampler::new(
        &base,
        SamplerConfig {
            kind: SamplerKind::Ddim,
            respacing: Respacing::Steps(STEPS),
            guidance_scale: Some(2.5),
            ..SamplerConfig::default()
        },
    )
    .unwrap();
    let go = &mut |_| ControlFlow::Continue(());
    let one = text(1, &device);
    let three = text(3, &device);
    let plan = LongPlan::new(&[FRAMES; 3], DoubleTake::default(), model.max_frames()).unwrap();
    let mut single = Vec::new();
    let mut long = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        let _ = sampler
            .sample(&model, &one, FRAMES, None, go)
            .unwrap()
            .into_data();
        single.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        double_take_sample(&model, &sampler, &three, &plan, go).unwrap();
        long.push(t.elapsed().as_secs_f64());
    }
    single.sort_by(f64::total_cmp);
    long.sort_by(f64::total_cmp);
    let (s, l) = (single[1], long[1]);
    eprintln!(
        "one 196-frame segment {s:.2} s, 3 segments {l:.2} s (medians of 3, alternating): {:.2}x; all {single:.2?} / {long:.2?}",
        l / s
    );
    assert!(l <= 3.5 * s, "3 segments cost {:.2}x one", l / s);
}
