//! The fused CPU layers (`semboost_model::fused`) against the tensor-op layers they replace on
//! burn-flex: CAMD's pre-norm layer for every feed-forward kind, with and without
//! cross-attention, rotary positions and a word mask (one clip with every word masked), and
//! MDM's post-norm layer with and without a frame mask; batch 2.
#![cfg(feature = "flex")]

use burn::tensor::{Bool, Device, Distribution, Tensor, TensorData};
use semboost_model::fused;
use semboost_model::layers::{Activation, FeedForwardKind, NormKind, RefinedLayerConfig};
use semboost_model::mdm::MdmEncoderLayerConfig;

const D: usize = 64;
const HEADS: usize = 4;
const SEQ: usize = 13;
const WORDS: usize = 7;

fn layer_config(ffn: FeedForwardKind, cross: bool, rope: bool) -> RefinedLayerConfig {
    RefinedLayerConfig::new(D, HEADS, 96, ffn, NormKind::Rms, 1e-5, cross)
        .with_rope_rows(rope.then_some(2 * SEQ))
}

fn random(dims: [usize; 3], device: &Device) -> Tensor<3> {
    Tensor::random(dims, Distribution::Normal(0.0, 1.0), device)
}

/// Clip 0 attends to words 0..4, clip 1 to none.
fn word_mask(device: &Device) -> Tensor<2, Bool> {
    let excluded: Vec<bool> = (0..2 * WORDS).map(|i| i >= 4).collect();
    Tensor::from_data(TensorData::new(excluded, [2, WORDS]), device)
}

fn max_relative_gap(a: Tensor<3>, b: Tensor<3>) -> f32 {
    let a = a.into_data().try_to_vec::<f32>().expect("f32");
    let b = b.into_data().try_to_vec::<f32>().expect("f32");
    let scale = b.iter().fold(1.0f32, |m, v| m.max(v.abs()));
    a.iter()
        .zip(&b)
        .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

fn check(ffn: FeedForwardKind, cross: bool, rope: bool, masked: bool) {
    let device = Device::flex();
    let layer = layer_config(ffn, cross, rope).init(&device);
    let z = random([2, SEQ, D], &device);
    let memory = cross.then(|| random([2, WORDS, D], &device));
    let mask = (cross && masked).then(|| word_mask(&device));
    let fused = fused::refined_layer(&layer, &z, memory.as_ref(), mask.as_ref())
        .expect("the fused path covers RMSNorm layers on flex");
    let reference = layer.forward_tensor_ops(z, memory.as_ref(), mask);
    let gap = max_relative_gap(fused, reference);
    let case = format!("{ffn:?} cross={cross} rope={rope} masked={masked}");
    assert!(
        gap < 1e-5,
        "{case}: fused vs tensor ops differ by {gap:e} (relative)"
    );
}

#[test]
fn fused_layer_matches_tensor_ops_for_every_covered_kind() {
    let ffns = [
        FeedForwardKind::Swiglu,
        FeedForwardKind::Mlp(Activation::Relu),
        FeedForwardKind::Mlp(Activation::Silu),
    ];
    for ffn in ffns {
        for (cross, rope, masked) in [
            (false, false, false),
            (true, false, false),
            (true, false, true),
            (true, true, true),
            (false, true, false),
        ] {
            check(ffn, cross, rope, masked);
        }
    }
}

/// Clip 1's memory is one row repeated, as the unconditional half of a guidance pair: the fused
/// layer's shortcut for equal key rows must give what the full attention gives, with rotary
/// positions, with a mask keeping some of clip 1's keys, and with one masking all of them.
#[test]
fn memory_of_one_repeated_row_matches_tensor_ops() {
    let device = Device::flex();
    let keep_three: Vec<bool> = (0..2 * WORDS).map(|i| i % WORDS >= 3).collect();
    let masks = [
        None,
        Some(Tensor::from_data(
            TensorData::new(keep_three, [2, WORDS]),
            &device,
        )),
        Some(word_mask(&device)),
    ];
    for rope in [false, true] {
        for mask in &masks {
            let layer = layer_config(FeedForwardKind::Swiglu, true, rope).init(&device);
            let z = random([2, SEQ, D], &device);
            let row = random([1, 1, D], &device).expand([1, WORDS, D]);
            let memory = Tensor::cat(vec![random([1, WORDS, D], &device), row], 0);
            let fused = fused::refined_layer(&layer, &z, Some(&memory), mask.as_ref())
                .expect("the fused path covers RMSNorm layers on flex");
            let reference = layer.forward_tensor_ops(z, Some(&memory), mask.clone());
            let gap = max_relative_gap(fused, reference);
            assert!(
                gap < 1e-5,
                "rope={rope} mask={}: gap {gap:e}",
                mask.is_some()
            );
        }
    }
}

/// Rows ending in one shared block, as DEFE's fusion input `[frames; global token]`: the fused
/// layer projects the shared block once per clip and must still match the tensor ops.
#[test]
fn rows_sharing_their_last_columns_match_tensor_ops() {
    let device = Device::flex();
    for rope in [false, true] {
        let layer = layer_config(FeedForwardKind::Swiglu, false, rope).init(&device);
        let frames = random([2, SEQ, D / 2], &device);
        let global = random([2, 1, D / 2], &device).expand([2, SEQ, D / 2]);
        let z = Tensor::cat(vec![frames, global], 2);
        let fused = fused::refined_layer(&layer, &z, None, None)
            .expect("the fused path covers RMSNorm layers on flex");
        let reference = layer.forward_tensor_ops(z, None, None);
        let gap = max_relative_gap(fused, reference);
        assert!(gap < 1e-5, "rope={rope}: gap {gap:e}");
    }
}

#[test]
fn uncovered_layers_and_devices_fall_back_to_tensor_ops() {
    let device = Device::flex();
    let z = random([1, SEQ, D], &device);
    let gelu = layer_config(FeedForwardKind::Mlp(Activation::Gelu), false, false).init(&device);
    assert!(
        fused::refined_layer(&gelu, &z, None, None).is_none(),
        "exact GELU"
    );
    let layer_norm = RefinedLayerConfig::new(
        D,
        HEADS,
        96,
        FeedForwardKind::Swiglu,
        NormKind::Layer,
        1e-5,
        false,
    )
    .init(&device);
    assert!(
        fused::refined_layer(&layer_norm, &z, None, None).is_none(),
        "LayerNorm"
    );
    let autodiff = device.autodiff();
    let layer = layer_config(FeedForwardKind::Swiglu, false, false).init(&autodiff);
    let z = random([1, SEQ, D], &autodiff);
    assert!(
        fused::refined_layer(&layer, &z, None, None).is_none(),
        "autodiff"
    );
    // `forward` still works for all of them (the tensor-op version).
    assert_eq!(layer.forward(z, None, None).dims(), [1, SEQ, D]);
}

#[test]
fn mismatched_shapes_are_left_to_the_tensor_op_version() {
    let device = Device::flex();
    let layer = layer_config(FeedForwardKind::Swiglu, true, true).init(&device);
    let z = random([2, SEQ, D], &device);
    let words = random([2, WORDS, D], &device);
    let narrow = random([2, SEQ, D - 16], &device);
    assert!(
        fused::refined_layer(&layer, &narrow, Some(&words), None).is_none(),
        "width"
    );
    let other_batch = random([1, WORDS, D], &device);
    assert!(
        fused::refined_layer(&layer, &z, Some(&other_batch), None).is_none(),
        "batch"
    );
    let long = random([2, 2 * SEQ + 1, D], &device);
    assert!(
        fused::refined_layer(&layer, &long, Some(&words), None).is_none(),
        "rope rows"
    );
    let bad_mask: Tensor<2, Bool> = Tensor::from_data(
        TensorData::new(vec![false; 2 * (WORDS + 1)], [2, WORDS + 1]),
        &device,
    );
    let fused_out = fused::refined_layer(&layer, &z, Some(&words), Some(&bad_mask));
    assert!(fused_out.is_none(), "mask length");
    assert!(
        fused::refined_layer(&layer, &z, Some(&words), None).is_some(),
        "fitting shapes"
    );
}

#[test]
fn fused_mdm_layer_matches_tensor_ops_with_and_without_a_frame_mask() {
    let device = Device::flex();
    let layer = MdmEncoderLayerConfig::new(D, HEADS, 96).init(&device);
    let z = random([2, SEQ, D], &device);
    // Clip 0 keeps its first 9 frames, clip 1 all of them.
    let padded: Vec<bool> = (0..2 * SEQ).map(|i| (9..SEQ).contains(&i)).collect();
    let mask: Tensor<2, Bool> = Tensor::from_data(TensorData::new(padded, [2, SEQ]), &device);
    for mask in [None, Some(mask)] {
        let fused = fused::mdm_layer(&layer, &z, mask.as_ref()).expect("covered on flex");
        let reference = layer.forward_tensor_ops(z.clone(), mask.clone());
        let gap = max_relative_gap(fused, reference);
        assert!(
            gap < 1e-5,
            "mask={}: fused vs tensor ops differ by {gap:e}",
            mask.is_some()
        );
    }
    let narrow = random([2, SEQ, D - 16], &device);
    assert!(fused::mdm_layer(&layer, &narrow, None).is_none(), "width");
    let autodiff = device.autodiff();
    let layer = MdmEncoderLayerConfig::new(D, HEADS, 96).init(&autodiff);
    let z = random([1, SEQ, D], &autodiff);
    assert!(fused::mdm_layer(&layer, &z, None).is_none(), "autodiff");
}
