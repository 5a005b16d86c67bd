//! The fused CPU layers (`semboost_model::fused`) against the tensor-op layers they replace on
//! burn-flex: CAMD's pre-norm layer for every feed-forward kind, with and without
//! cross-attention, rotary positions and a word mask (one clip with every word masked), and
//! MDM's post-norm layer with and without a frame mask; batch 2.
#![cfg(feature = "flex")]

use burn::tensor::{Bool, Device, Distribution, Tensor, TensorData};
use semboost_model::fused;
use semboost_model::layers::{
    Activation, FeedForwardKind, NormKind, RefinedLayerConfig, RotaryPositions,
};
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
    let fused = fused::refined_layer(layer.parts(), &z, memory.as_ref(), mask.as_ref())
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
            let fused = fused::refined_layer(layer.parts(), &z, Some(&memory), mask.as_ref())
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
        let fused = fused::refined_layer(layer.parts(), &z, None, None)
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
        fused::refined_layer(gelu.parts(), &z, None, None).is_none(),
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
        fused::refined_layer(layer_norm.parts(), &z, None, None).is_none(),
        "LayerNorm"
    );
    let autodiff = device.autodiff();
    let layer = layer_config(FeedForwardKind::Swiglu, false, false).init(&autodiff);
    let z = random([1, SEQ, D], &autodiff);
    assert!(
        fused::refined_layer(layer.parts(), &z, None, None).is_none(),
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
        fused::refined_layer(layer.parts(), &narrow, Some(&words), None).is_none(),
        "width"
    );
    let other_batch = random([1, WORDS, D], &device);
    assert!(
        fused::refined_layer(layer.parts(), &z, Some(&other_batch), None).is_none(),
        "batch"
    );
    let long = random([2, 2 * SEQ + 1, D], &device);
    assert!(
        fused::refined_layer(layer.parts(), &long, Some(&words), None).is_none(),
        "rope rows"
    );
    let bad_mask: Tensor<2, Bool> = Tensor::from_data(
        TensorData::new(vec![false; 2 * (WORDS + 1)], [2, WORDS + 1]),
        &device,
    );
    let fused_out = fused::refined_layer(layer.parts(), &z, Some(&words), Some(&bad_mask));
    assert!(fused_out.is_none(), "mask length");
    assert!(
        fused::refined_layer(layer.parts(), &z, Some(&words), None).is_some(),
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
        let fused = fused::mdm_layer(layer.parts(), &z, mask.as_ref()).expect("covered on flex");
        let reference = layer.forward_tensor_ops(z.clone(), mask.clone());
        let gap = max_relative_gap(fused, reference);
        assert!(
            gap < 1e-5,
            "mask={}: fused vs tensor ops differ by {gap:e}",
            mask.is_some()
        );
    }
    let narrow = random([2, SEQ, D - 16], &device);
    assert!(
        fused::mdm_layer(layer.parts(), &narrow, None).is_none(),
        "width"
    );
    let autodiff = device.autodiff();
    let layer = MdmEncoderLayerConfig::new(D, HEADS, 96).init(&autodiff);
    let z = random([1, SEQ, D], &autodiff);
    assert!(
        fused::mdm_layer(layer.parts(), &z, None).is_none(),
        "autodiff"
    );
}

/// Leaves of `Device::flex().autodiff()` holding the same values, one per path compared.
fn twin_leaves(dims: [usize; 4], device: &Device) -> (Tensor<4>, Tensor<4>) {
    let values = Tensor::<4>::random(dims, Distribution::Normal(0.0, 1.0), device).into_data();
    let leaf = || Tensor::<4>::from_data(values.clone(), device).require_grad();
    (leaf(), leaf())
}

fn max_relative_gap_4(a: Tensor<4>, b: Tensor<4>) -> f32 {
    let [n0, n1, n2, n3] = a.dims();
    max_relative_gap(a.reshape([n0 * n1, n2, n3]), b.reshape([n0 * n1, n2, n3]))
}

/// `Σ out ⊙ w` for a fixed random `w`, so every output element gets its own upstream gradient.
fn weighted_sum(out: Tensor<4>, weights: &Tensor<4>) -> Tensor<1> {
    (out * weights.clone()).sum()
}

#[test]
fn training_attention_matches_burn_attention_in_values_and_gradients() {
    use burn::tensor::module::attention;
    use burn::tensor::ops::AttentionModuleOptions;
    use semboost_model::layers::attention::scaled_dot_product;

    let device = Device::flex().autodiff();
    assert!(fused::is_flex_autodiff(&Tensor::<1>::zeros([1], &device)));
    for masked in [false, true] {
        let (q, q_ref) = twin_leaves([2, HEADS, SEQ, 16], &device);
        let (k, k_ref) = twin_leaves([2, HEADS, WORDS, 16], &device);
        let (v, v_ref) = twin_leaves([2, HEADS, WORDS, 16], &device);
        // Clip 1 has every word masked: its rows must come out zero, not NaN, on both paths.
        let mask = masked.then(|| word_mask(&device));
        let ours = scaled_dot_product(q.clone(), k.clone(), v.clone(), mask.clone());
        let expanded = mask.map(|m| m.reshape([2, 1, 1, WORDS]).expand([2, HEADS, SEQ, WORDS]));
        let reference = attention(
            q_ref.clone(),
            k_ref.clone(),
            v_ref.clone(),
            expanded,
            None,
            AttentionModuleOptions::default(),
        );
        let weights = Tensor::<4>::random(ours.dims(), Distribution::Normal(0.0, 1.0), &device);
        let gap = max_relative_gap_4(ours.clone(), reference.clone());
        assert!(gap < 1e-5, "masked={masked}: output gap {gap:e}");
        let grads = weighted_sum(ours, &weights).backward();
        let grads_ref = weighted_sum(reference, &weights).backward();
        for (name, leaf, leaf_ref) in [("q", &q, &q_ref), ("k", &k, &k_ref), ("v", &v, &v_ref)] {
            let ours = leaf.grad(&grads).expect("gradient of our path");
            let theirs = leaf_ref.grad(&grads_ref).expect("gradient of burn's path");
            let finite = ours.clone().into_data().try_to_vec::<f32>().expect("f32");
            assert!(
                finite.iter().all(|g| g.is_finite()),
                "masked={masked}: d{name} not finite"
            );
            let gap = max_relative_gap_4(ours, theirs);
            assert!(gap < 1e-5, "masked={masked}: d{name} gap {gap:e}");
        }
    }
}

#[test]
fn one_op_softmax_matches_burn_softmax_and_falls_back_off_autodiff() {
    use burn::tensor::activation::softmax;

    let device = Device::flex().autodiff();
    let (scores, scores_ref) = twin_leaves([2, HEADS, SEQ, WORDS], &device);
    let ours = fused::masked_softmax(scores.clone(), 0.5, None);
    let reference = softmax(scores_ref.clone().mul_scalar(0.5), 3);
    assert!(max_relative_gap_4(ours.clone(), reference.clone()) < 1e-5);
    let weights = Tensor::<4>::random(ours.dims(), Distribution::Normal(0.0, 1.0), &device);
    let grads = weighted_sum(ours, &weights).backward();
    let grads_ref = weighted_sum(reference, &weights).backward();
    let gap = max_relative_gap_4(
        scores.grad(&grads).expect("ours"),
        scores_ref.grad(&grads_ref).expect("burn's"),
    );
    assert!(gap < 1e-5, "dscores gap {gap:e}");

    // Off autodiff (and for a mask of the wrong width) the tensor-op version answers.
    let inference = Device::flex();
    assert!(!fused::is_flex_autodiff(&Tensor::<1>::zeros(
        [1],
        &inference
    )));
    let plain = Tensor::<4>::random([2, HEADS, SEQ, WORDS], Distribution::Default, &inference);
    let gap = max_relative_gap_4(
        fused::masked_softmax(plain.clone(), 2.0, None),
        softmax(plain.mul_scalar(2.0), 3),
    );
    assert!(gap < 1e-5, "inference fallback gap {gap:e}");
}

/// Leaves of `Device::flex().autodiff()` holding the same values, one per path compared.
fn twin_leaves_3(dims: [usize; 3], device: &Device) -> (Tensor<3>, Tensor<3>) {
    let values = random(dims, device).into_data();
    let leaf = || Tensor::<3>::from_data(values.clone(), device).require_grad();
    (leaf(), leaf())
}

fn assert_close(ours: Tensor<3>, theirs: Tensor<3>, what: &str) {
    let finite = ours.clone().into_data().try_to_vec::<f32>().expect("f32");
    assert!(finite.iter().all(|v| v.is_finite()), "{what}: not finite");
    let gap = max_relative_gap(ours, theirs);
    assert!(gap < 1e-5, "{what}: gap {gap:e}");
}

#[test]
fn one_op_swiglu_gate_matches_burn_in_values_and_gradients() {
    use burn::tensor::activation::silu;

    let device = Device::flex().autodiff();
    let (gate, gate_ref) = twin_leaves_3([2, SEQ, D], &device);
    let (up, up_ref) = twin_leaves_3([2, SEQ, D], &device);
    let ours = fused::swiglu_gate(gate.clone(), up.clone());
    let reference = silu(gate_ref.clone()) * up_ref.clone();
    assert_close(ours.clone(), reference.clone(), "output");
    let weights = random(ours.dims(), &device);
    let grads = (ours * weights.clone()).sum().backward();
    let grads_ref = (reference * weights).sum().backward();
    assert_close(
        gate.grad(&grads).unwrap(),
        gate_ref.grad(&grads_ref).unwrap(),
        "dgate",
    );
    assert_close(
        up.grad(&grads).unwrap(),
        up_ref.grad(&grads_ref).unwrap(),
        "dup",
    );
}

#[test]
fn one_op_rms_norm_matches_burn_in_values_and_gradients() {
    use burn::module::Param;
    use burn::nn::RmsNormConfig;

    let device = Device::flex().autodiff();
    let gamma = Tensor::<1>::random([D], Distribution::Normal(1.0, 0.5), &device).into_data();
    let norm = || {
        let mut norm = RmsNormConfig::new(D).init(&device);
        norm.gamma = Param::from_tensor(Tensor::from_data(gamma.clone(), &device));
        norm
    };
    let (ours_norm, reference_norm) = (norm(), norm());
    let (x, x_ref) = twin_leaves_3([2, SEQ, D], &device);
    let ours = fused::rms_norm(&ours_norm, x.clone());
    let reference = reference_norm.forward(x_ref.clone());
    assert_close(ours.clone(), reference.clone(), "output");
    let weights = random(ours.dims(), &device);
    let grads = (ours * weights.clone()).sum().backward();
    let grads_ref = (reference * weights).sum().backward();
    assert_close(
        x.grad(&grads).unwrap(),
        x_ref.grad(&grads_ref).unwrap(),
        "dx",
    );
    let d_gamma = ours_norm
        .gamma
        .val()
        .grad(&grads)
        .expect("dgamma")
        .reshape([1, 1, D]);
    let d_gamma_ref = reference_norm
        .gamma
        .val()
        .grad(&grads_ref)
        .unwrap()
        .reshape([1, 1, D]);
    assert_close(d_gamma, d_gamma_ref, "dgamma");

    // Off autodiff burn's module answers.
    let inference = Device::flex();
    let plain = RmsNormConfig::new(D).init(&inference);
    let x = random([2, SEQ, D], &inference);
    assert_close(
        fused::rms_norm(&plain, x.clone()),
        plain.forward(x),
        "inference",
    );
}

#[test]
fn one_op_linear_matches_burn_in_values_and_gradients() {
    use burn::module::Param;
    use burn::nn::{Linear, LinearConfig};

    let device = Device::flex().autodiff();
    for bias in [true, false] {
        let template = LinearConfig::new(D, 3 * D).with_bias(bias).init(&device);
        let twin = || Linear {
            weight: Param::from_tensor(Tensor::from_data(
                template.weight.val().into_data(),
                &device,
            )),
            bias: template
                .bias
                .as_ref()
                .map(|b| Param::from_tensor(Tensor::from_data(b.val().into_data(), &device))),
        };
        let (ours_linear, reference_linear) = (twin(), twin());
        let (x, x_ref) = twin_leaves_3([1, 2 * SEQ, D], &device);
        let rows = |t: Tensor<3>| t.reshape([2 * SEQ, D]);
        let ours = fused::linear(&ours_linear, rows(x.clone()));
        let reference = reference_linear.forward(rows(x_ref.clone()));
        let as_3 = |t: Tensor<2>| t.unsqueeze::<3>();
        assert_close(as_3(ours.clone()), as_3(reference.clone()), "output");
        let weights = random([1, 2 * SEQ, 3 * D], &device).reshape([2 * SEQ, 3 * D]);
        let grads = (ours * weights.clone()).sum().backward();
        let grads_ref = (reference * weights).sum().backward();
        assert_close(
            x.grad(&grads).unwrap(),
            x_ref.grad(&grads_ref).unwrap(),
            "dx",
        );
        let grad_of = |l: &Linear, g| as_3(l.weight.val().grad(g).expect("dW"));
        assert_close(
            grad_of(&ours_linear, &grads),
            grad_of(&reference_linear, &grads_ref),
            "dW",
        );
        let bias_grad = |l: &Linear, g| {
            l.bias
                .as_ref()
                .map(|b| b.val().grad(g).expect("db").reshape([1, 1, 3 * D]))
        };
        match (
            bias_grad(&ours_linear, &grads),
            bias_grad(&reference_linear, &grads_ref),
        ) {
            (Some(ours), Some(theirs)) => assert_close(ours, theirs, "db"),
            (None, None) => assert!(!bias),
            _ => panic!("the bias gradient exists on one side only"),
        }
    }

    // Off autodiff burn's module answers.
    let inference = Device::flex();
    let plain = LinearConfig::new(D, 2 * D).init(&inference);
    let x = random([1, SEQ, D], &inference).reshape([SEQ, D]);
    assert_close(
        fused::linear(&plain, x.clone()).unsqueeze::<3>(),
        plain.forward(x).unsqueeze::<3>(),
        "inference",
    );
}

#[test]
fn one_op_conv1d_matches_burn_in_values_and_gradients() {
    use burn::tensor::module::conv1d;
    use burn::tensor::ops::ConvOptions;

    let device = Device::flex().autodiff();
    // DEFE's shapes: kernel 3 stride 2 (the downsampling convs), kernel 3 stride 1 and kernel 1.
    for (kernel, stride, bias) in [(3, 2, true), (3, 1, false), (1, 1, true), (3, 2, false)] {
        let (c_in, c_out, len) = (D / 2, D, SEQ + kernel - 1);
        let (x, x_ref) = twin_leaves_3([2, c_in, len], &device);
        let (w, w_ref) = twin_leaves_3([c_out, c_in, kernel], &device);
        let (b, b_ref) = twin_leaves_3([1, 1, c_out], &device);
        let flat = |t: &Tensor<3>| t.clone().reshape([c_out]);
        let ours = fused::conv1d(&x, &w, bias.then(|| flat(&b)).as_ref(), stride)
            .expect("flex autodiff tensors take the fused op");
        let options = ConvOptions::new([stride], [0], [1], 1);
        let reference = conv1d(
            x_ref.clone(),
            w_ref.clone(),
            bias.then(|| flat(&b_ref)),
            options,
        );
        assert_eq!(ours.dims(), reference.dims());
        assert_close(ours.clone(), reference.clone(), "output");
        let weights = random(ours.dims(), &device);
        let grads = (ours * weights.clone()).sum().backward();
        let grads_ref = (reference * weights).sum().backward();
        let what = format!("kernel {kernel} stride {stride}");
        let grad = |t: &Tensor<3>, g| t.grad(g).expect("a gradient");
        assert_close(
            grad(&x, &grads),
            grad(&x_ref, &grads_ref),
            &format!("dx, {what}"),
        );
        assert_close(
            grad(&w, &grads),
            grad(&w_ref, &grads_ref),
            &format!("dW, {what}"),
        );
        if bias {
            assert_close(
                grad(&b, &grads),
                grad(&b_ref, &grads_ref),
                &format!("db, {what}"),
            );
        }
    }
    // Off autodiff, or a sequence shorter than the kernel, burn's op answers.
    let plain = random([1, 4, 5], &Device::flex());
    let kernel = random([2, 4, 3], &Device::flex());
    assert!(fused::conv1d(&plain, &kernel, None, 1).is_none());
    let short = random([1, 4, 2], &device);
    let kernel = random([2, 4, 3], &device);
    assert!(fused::conv1d(&short, &kernel, None, 1).is_none());
}

/// burn's attention on the split heads, with the rotary positions of `layers/rope.rs`: the
/// reference the one-op attention core must match.
fn composed_attention(
    (q, k, v): (Tensor<3>, Tensor<3>, Tensor<3>),
    rotary: Option<(&RotaryPositions, &RotaryPositions)>,
    mask: Option<Tensor<2, Bool>>,
) -> Tensor<3> {
    use burn::tensor::module::attention;
    use burn::tensor::ops::AttentionModuleOptions;
    use semboost_model::layers::attention::{merge_heads, split_heads};
    let (q, k, v) = (
        split_heads(q, HEADS),
        split_heads(k, HEADS),
        split_heads(v, HEADS),
    );
    let (q, k) = match rotary {
        Some((query, key)) => (query.rotate(q), key.rotate(k)),
        None => (q, k),
    };
    let mask = mask.map(|m| m.reshape([2, 1, 1, WORDS]).expand([2, HEADS, SEQ, WORDS]));
    merge_heads(attention(
        q,
        k,
        v,
        mask,
        None,
        AttentionModuleOptions::default(),
    ))
}

#[test]
fn one_op_attention_core_matches_burn_with_rotary_positions_and_masks() {
    use semboost_model::layers::rope::rope_table_values;

    let device = Device::flex().autodiff();
    // Twin leaves on the same device: the reference is burn's own ops end to end.
    let reference_device = device.clone();
    let head_dim = D / HEADS;
    let table_values = rope_table_values(SEQ, head_dim);
    let table = |device: &Device| {
        Tensor::<3>::from_data(
            TensorData::new(table_values.clone(), [SEQ, head_dim / 2, 2]),
            device,
        )
    };
    let twin = |dims: [usize; 3]| {
        let values = random(dims, &device).into_data();
        let ours = Tensor::<3>::from_data(values.clone(), &device).require_grad();
        let theirs = Tensor::<3>::from_data(values, &reference_device).require_grad();
        (ours, theirs)
    };
    for (rope, masked) in [(false, false), (true, false), (false, true), (true, true)] {
        let (q, q_ref) = twin([2, SEQ, D]);
        let (k, k_ref) = twin([2, WORDS, D]);
        let (v, v_ref) = twin([2, WORDS, D]);
        let what = format!("rope={rope} masked={masked}");
        let positions = |device: &Device| {
            let table = table(device);
            (
                RotaryPositions::from_table(&table, SEQ),
                RotaryPositions::from_table(&table, WORDS),
            )
        };
        let (ours_pos, ref_pos) = (positions(&device), positions(&reference_device));
        let angles = rope.then(|| fused::RotaryAngles {
            query: ours_pos.0.angles().unwrap(),
            key: ours_pos.1.angles().unwrap(),
        });
        // Clip 1 has every word masked: zeros and finite gradients on both paths.
        let mask = masked.then(|| word_mask(&device));
        let ours = fused::multi_head_attention((&q, &k, &v), HEADS, angles, mask.as_ref())
            .unwrap_or_else(|| panic!("{what}: the one-op version declined"));
        let reference = composed_attention(
            (q_ref.clone(), k_ref.clone(), v_ref.clone()),
            rope.then_some((&ref_pos.0, &ref_pos.1)),
            masked.then(|| word_mask(&reference_device)),
        );
        let on_ours = |t: Tensor<3>| Tensor::<3>::from_data(t.into_data(), &device);
        assert_close(
            ours.clone(),
            on_ours(reference.clone()),
            &format!("{what}: output"),
        );
        let weights = random(ours.dims(), &device);
        let weights_ref = Tensor::<3>::from_data(weights.clone().into_data(), &reference_device);
        let grads = (ours * weights).sum().backward();
        let grads_ref = (reference * weights_ref).sum().backward();
        for (name, leaf, leaf_ref) in [("q", &q, &q_ref), ("k", &k, &k_ref), ("v", &v, &v_ref)] {
            assert_close(
                leaf.grad(&grads).expect("gradient of the one-op path"),
                on_ours(leaf_ref.grad(&grads_ref).expect("gradient of burn's path")),
                &format!("{what}: d{name}"),
            );
        }
    }
    // Off autodiff it declines, and the caller keeps burn's ops.
    let plain = random([2, SEQ, D], &Device::flex());
    assert!(fused::multi_head_attention((&plain, &plain, &plain), HEADS, None, None).is_none());
}
