//! Contract tests of every denoiser configuration: output shapes (full and short clips), the
//! condition-drop contract, burn-recorder round trips, checkpoint mismatch errors, and parameter
//! counts at the paper's size checked against hand-computed numbers.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::tensor::{Bool, Device, Distribution, Int, Tensor, TensorData};
use semboost_model::camd::CamdConfig;
use semboost_model::params::param_report;
use semboost_model::reference::Fixture;
use semboost_model::{
    AnyDenoiser, Arch, Denoiser, DenoiserConfig, DenoiserSpec, ModelError, TextCondition,
};

const ALL_ARCHS: [Arch; 5] = [
    Arch::Mdm,
    Arch::DefeOnly,
    Arch::SadOnly,
    Arch::Camd,
    Arch::Ncamd,
];
/// Tiny sizes so each forward takes milliseconds.
const FEATS: usize = 11;
const TEXT_DIM: usize = 8;
const WORDS: usize = 5;
const FRAMES: usize = 20;

fn tiny(arch: Arch) -> DenoiserConfig {
    let mut spec = DenoiserSpec::preset(arch);
    spec.input_feats = Some(FEATS);
    spec.latent_dim = Some(16);
    spec.num_layers = Some(2);
    spec.num_heads = Some(2);
    spec.ff_size = Some(32);
    spec.text_dim = Some(TEXT_DIM);
    if arch != Arch::Mdm {
        spec.num_frames = Some(FRAMES);
    }
    spec.resolve().expect("tiny config is valid")
}

fn text(b: usize, device: &Device) -> TextCondition {
    TextCondition {
        sentence: Tensor::random([b, TEXT_DIM], Distribution::Normal(0.0, 1.0), device),
        words: Tensor::random([b, WORDS, TEXT_DIM], Distribution::Normal(0.0, 1.0), device),
        word_mask: Tensor::from_data(TensorData::new(vec![true; b * WORDS], [b, WORDS]), device),
    }
}

fn run(model: &AnyDenoiser, x: Tensor<3>, text: &TextCondition, drop: bool) -> Tensor<3> {
    let device = x.device();
    let b = x.dims()[0];
    let t =
        Tensor::<1, Int>::from_data(TensorData::new(vec![3i64, 900][..b].to_vec(), [b]), &device);
    let drop = Tensor::<1, Bool>::from_data(TensorData::new(vec![drop; b], [b]), &device);
    model.denoise(x, t, text, drop, None)
}

fn values(t: Tensor<3>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("f32")
}

#[test]
fn every_arch_maps_b_n_f_to_b_n_f() {
    let device = semboost_model::test_device();
    for arch in ALL_ARCHS {
        let model = tiny(arch).init(&device).unwrap();
        assert_eq!(model.feature_dim(), FEATS, "{arch:?}");
        for n in [FRAMES, 7] {
            let x = Tensor::random([2, n, FEATS], Distribution::Normal(0.0, 1.0), &device);
            let out = run(&model, x, &text(2, &device), false);
            assert_eq!(out.dims(), [2, n, FEATS], "{arch:?} n={n}");
            assert!(values(out).iter().all(|v| v.is_finite()), "{arch:?} finite");
        }
    }
}

#[test]
fn dropped_condition_ignores_the_text() {
    let device = semboost_model::test_device();
    for arch in ALL_ARCHS {
        let model = tiny(arch).init(&device).unwrap();
        let x: Tensor<3> = Tensor::random([2, 9, FEATS], Distribution::Normal(0.0, 1.0), &device);
        let a = values(run(&model, x.clone(), &text(2, &device), true));
        let b = values(run(&model, x.clone(), &text(2, &device), true));
        assert_eq!(a, b, "{arch:?}: uncond output depends on the text");
        let c = values(run(&model, x, &text(2, &device), false));
        assert_ne!(a, c, "{arch:?}: cond output ignores the text");
    }
}

#[test]
fn burn_record_round_trip_gives_identical_outputs() {
    let device = semboost_model::test_device();
    let dir = tempfile::tempdir().unwrap();
    for arch in ALL_ARCHS {
        let config = tiny(arch);
        let model = config.init(&device).unwrap();
        let x: Tensor<3> = Tensor::random([2, 12, FEATS], Distribution::Normal(0.0, 1.0), &device);
        let cond = text(2, &device);
        let before = values(run(&model, x.clone(), &cond, false));
        let path = dir.path().join(format!("{arch:?}.bpk"));
        model.save_file(&path).expect("save");
        let loaded = config
            .init(&device)
            .unwrap()
            .try_load_file(&path)
            .expect("load");
        let after = values(run(&loaded, x, &cond, false));
        assert_eq!(before, after, "{arch:?}");
    }
}

/// Each clip of `x` run in one batch call against the same clip run alone.
fn assert_each_clip_as_alone(arch: Arch, x: Tensor<3>, steps: &[i64], drops: &[bool]) {
    let model = tiny(arch).init(&x.device()).unwrap();
    let device = x.device();
    let tolerance = semboost_model::backend::test_tolerance(1e-5);
    let [b, n, _] = x.dims();
    let cond = text(b, &device);
    let t = Tensor::<1, Int>::from_data(TensorData::new(steps.to_vec(), [b]), &device);
    let drop = Tensor::<1, Bool>::from_data(TensorData::new(drops.to_vec(), [b]), &device);
    let batched = values(model.denoise(x.clone(), t, &cond, drop, None));
    for clip in 0..b {
        let alone = TextCondition {
            sentence: cond.sentence.clone().narrow(0, clip, 1),
            words: cond.words.clone().narrow(0, clip, 1),
            word_mask: cond.word_mask.clone().narrow(0, clip, 1),
        };
        let t = Tensor::<1, Int>::from_data(TensorData::new(vec![steps[clip]], [1]), &device);
        let drop = Tensor::<1, Bool>::from_data(TensorData::new(vec![drops[clip]], [1]), &device);
        let x1 = x.clone().narrow(0, clip, 1);
        let single = values(model.denoise(x1, t, &alone, drop, None));
        let per_clip = n * FEATS;
        let err = batched[clip * per_clip..(clip + 1) * per_clip]
            .iter()
            .zip(&single)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(
            err <= tolerance,
            "{arch:?} clip {clip}: max abs err {err:e}"
        );
    }
}

/// A batch is a set of independent clips: each clip's output equals the output it gets alone.
/// On CPU backends the batch call is split across the worker threads (`batch_parallel`), so this
/// also checks that the split pieces are put back in clip order.
#[test]
fn a_batch_gives_each_clip_what_it_gets_alone() {
    let device = semboost_model::test_device();
    for arch in ALL_ARCHS {
        let x: Tensor<3> = Tensor::random([3, 10, FEATS], Distribution::Normal(0.0, 1.0), &device);
        assert_each_clip_as_alone(arch, x, &[5, 400, 999], &[false, true, false]);
    }
}

/// Clips sharing `x_t`, as guidance pairs do, share CAMD's frame tokens on CPU backends
/// (`batch_parallel::camd_sharing_frames`): each still gets what it gets alone, whatever the order.
#[test]
fn clips_sharing_their_motion_give_each_clip_what_it_gets_alone() {
    let device = semboost_model::test_device();
    for arch in ALL_ARCHS {
        let a: Tensor<3> = Tensor::random([1, 10, FEATS], Distribution::Normal(0.0, 1.0), &device);
        let b: Tensor<3> = Tensor::random([1, 10, FEATS], Distribution::Normal(0.0, 1.0), &device);
        let x = Tensor::cat(vec![a.clone(), a.clone(), b, a], 0);
        let drops = [false, true, false, true];
        assert_each_clip_as_alone(arch, x, &[7, 7, 300, 650], &drops);
    }
}

fn fixture_dir(name: &str) -> PathBuf {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../testdata/reference/denoisers"
    ))
    .join(name)
}

#[test]
fn checkpoint_of_other_size_names_first_mismatching_tensor_and_both_shapes() {
    let device = semboost_model::test_device();
    let fixture = Fixture::open(&fixture_dir("camd")).unwrap();
    let DenoiserConfig::Camd(c) = fixture.config.clone() else {
        panic!("camd fixture is CAMD-family")
    };
    let wider = DenoiserConfig::Camd(c.clone().with_latent_dim(c.latent_dim * 2));
    let err = wider
        .load_reference(&fixture.dir.join("weights.safetensors"), &device)
        .unwrap_err();
    let ModelError::ShapeMismatch {
        name,
        expected,
        found,
        ..
    } = &err
    else {
        panic!("expected a shape mismatch, got {err}")
    };
    assert_eq!(name, "input_process.poseEmbedding.weight");
    assert_eq!(expected, &vec![2 * c.latent_dim, c.input_feats]);
    assert_eq!(found, &vec![c.latent_dim, c.input_feats]);
    let msg = err.to_string();
    assert!(
        msg.contains("weights.safetensors") && msg.contains(name),
        "{msg}"
    );
}

#[test]
fn checkpoint_of_other_variant_lists_missing_and_unknown_names() {
    let device = semboost_model::test_device();
    let fixture = Fixture::open(&fixture_dir("camd")).unwrap();
    let DenoiserConfig::Camd(c) = fixture.config.clone() else {
        panic!("camd fixture is CAMD-family")
    };
    // One decoder layer fewer: layer 1's tensors are unknown.
    let shallower = DenoiserConfig::Camd(c.clone().with_num_layers(c.num_layers - 1));
    let err = shallower
        .load_reference(&fixture.dir.join("weights.safetensors"), &device)
        .unwrap_err();
    let ModelError::KeyMismatch {
        missing, unknown, ..
    } = &err
    else {
        panic!("expected a key mismatch, got {err}")
    };
    assert!(missing.is_empty(), "{missing:?}");
    let last = format!("seqTransEncoder.layers.{}.", c.num_layers - 1);
    assert!(
        !unknown.is_empty() && unknown.iter().all(|k| k.starts_with(&last)),
        "{unknown:?}"
    );

    // The ncamd structure on camd weights: the fusion layer and RoPE tables are missing.
    let ncamd = DenoiserConfig::Camd(
        CamdConfig::ncamd()
            .with_input_feats(c.input_feats)
            .with_latent_dim(c.latent_dim)
            .with_num_layers(c.num_layers)
            .with_num_heads(c.num_heads)
            .with_ff_size(c.ff_size)
            .with_num_frames(c.num_frames)
            .with_conv_norm(c.conv_norm)
            .with_conv_bias(c.conv_bias),
    );
    let err = ncamd
        .load_reference(&fixture.dir.join("weights.safetensors"), &device)
        .unwrap_err();
    let ModelError::KeyMismatch { missing, .. } = &err else {
        panic!("expected a key mismatch, got {err}")
    };
    assert!(
        missing.iter().any(|k| k.starts_with("condition_compress.")),
        "{missing:?}"
    );
    assert!(
        missing.iter().any(|k| k.ends_with("freqs_cis")),
        "{missing:?}"
    );
}

// Hand-computed parameter counts at the paper's size: D = 512, 8 layers, 4 heads, ff 1024
// (SwiGLU hidden 256·ceil(682/256) = 768), CLIP text 512, F = 263 (MDM) / 269 (CAMD).
const D: usize = 512;
const L: usize = 8;
const HID: usize = 768;
const TIME: usize = 2 * (D * D + D); // time_embed.0 and .2
const TEXT: usize = 512 * D + D; // embed_text
const POSE_269: usize = 269 * D + D + (D * 269 + 269); // poseEmbedding + poseFinal
/// code_full without biases, RMSNorm weight only: first conv 269→D k3, then 6 × (conv k3 +
/// ResBlock conv1 k3 + conv2 k1 + 2 norms).
const CONV_CAMD: usize = D * 269 * 3 + 6 * (D * D * 3 + D * D * 3 + D * D + 2 * D);
/// ncamd adds conv biases (7 + 6·2 convs) and LayerNorm biases (6·2 norms).
const CONV_NCAMD: usize = CONV_CAMD + 19 * D + 12 * D;
/// A 2D-wide fusion RefinedLayer (4 bias-free projections, 2 RMSNorms, SwiGLU) + Linear 2D→D.
const FUSE_2D: usize = 4 * (2 * D) * (2 * D) + 2 * (2 * D) + 3 * (2 * D) * HID + (2 * D * D + D);
/// SAD layer: self- and cross-attention (4 projections each), 3 RMSNorms, SwiGLU.
const SAD_LAYER: usize = 2 * 4 * D * D + 3 * D + 3 * D * HID;
/// Without cross-attention: one attention and two norms.
const SELF_ONLY_LAYER: usize = 4 * D * D + 2 * D + 3 * D * HID;
/// RoPE tables: per layer (2·196, hd/2 = 64, 2).
const ROPE_TABLES: usize = L * 392 * 64 * 2;

fn paper_counts(arch: Arch) -> (usize, usize) {
    let config = DenoiserSpec::preset(arch).resolve().unwrap();
    let report = param_report(&config.init(&semboost_model::test_device()).unwrap());
    (report.trainable, report.fixed)
}

#[test]
fn paper_size_parameter_counts_match_hand_computation() {
    let mdm_layer = (3 * D * D + 3 * D) + (D * D + D) + (D * 1024 + 1024) + (1024 * D + D) + 4 * D;
    let mdm = (263 * D + D) + TIME + TEXT + L * mdm_layer + (D * 263 + 263);
    assert_eq!(mdm, 17_880_327);
    assert_eq!(paper_counts(Arch::Mdm), (mdm, 0));

    let camd = POSE_269 + CONV_CAMD + FUSE_2D + TIME + TEXT + L * SAD_LAYER;
    assert_eq!(paper_counts(Arch::Camd), (camd, 0));
    let ncamd = POSE_269 + CONV_NCAMD + FUSE_2D + TIME + TEXT + FUSE_2D + L * SAD_LAYER;
    assert_eq!(paper_counts(Arch::Ncamd), (ncamd, ROPE_TABLES));
    let defe_only = POSE_269 + CONV_CAMD + FUSE_2D + TIME + TEXT + L * SELF_ONLY_LAYER;
    assert_eq!(paper_counts(Arch::DefeOnly), (defe_only, 0));
    let sad_only = POSE_269 + TIME + TEXT + L * SAD_LAYER;
    assert_eq!(paper_counts(Arch::SadOnly), (sad_only, 0));
    // Independent tally (python) of the same formulas.
    assert_eq!(
        (camd, ncamd, defe_only, sad_only),
        (45_800_717, 52_897_037, 37_408_013, 27_290_893)
    );
}

#[test]
fn bad_input_shapes_are_errors_not_panics() {
    use semboost_model::check_denoise_inputs;
    let device = semboost_model::test_device();
    let model = tiny(Arch::Camd).init(&device).unwrap();
    let text = text(2, &device);
    let t = Tensor::<1, Int>::from_data(TensorData::new(vec![1i64, 2], [2]), &device);
    let drop = Tensor::<1, Bool>::from_data(TensorData::new(vec![false, true], [2]), &device);
    let ok: Tensor<3> = Tensor::zeros([2, FRAMES, FEATS], &device);
    assert!(check_denoise_inputs(&model, &ok, &t, &text, &drop, None).is_ok());
    let too_long: Tensor<3> = Tensor::zeros([2, FRAMES + 1, FEATS], &device);
    let wrong_f: Tensor<3> = Tensor::zeros([2, 4, FEATS + 1], &device);
    let wrong_b: Tensor<3> = Tensor::zeros([3, 4, FEATS], &device);
    for x in [too_long, wrong_f, wrong_b] {
        let err = check_denoise_inputs(&model, &x, &t, &text, &drop, None).unwrap_err();
        assert!(matches!(err, ModelError::InvalidInput { .. }), "{err}");
    }
}

/// `mask_words = true` (SAD's cross-attention honours `TextCondition::word_mask`, `true` = a real
/// word): words past the mask change nothing, real words do; with the reference's `false` every
/// word is attended to. Inverting the mask (attending to the padding only) fails this.
#[test]
fn mask_words_hides_the_padded_words_from_cross_attention() {
    let device = semboost_model::test_device();
    let config = |mask_words: bool| {
        let mut spec = DenoiserSpec::preset(Arch::Camd);
        spec.input_feats = Some(FEATS);
        spec.latent_dim = Some(16);
        spec.num_layers = Some(2);
        spec.num_heads = Some(2);
        spec.ff_size = Some(32);
        spec.text_dim = Some(TEXT_DIM);
        spec.num_frames = Some(FRAMES);
        spec.mask_words = Some(mask_words);
        spec.resolve().expect("tiny config is valid")
    };
    let real = 2;
    let mask: Vec<bool> = (0..WORDS).map(|k| k < real).collect();
    let base = TextCondition {
        word_mask: Tensor::from_data(TensorData::new(mask, [1, WORDS]), &device),
        ..text(1, &device)
    };
    let with_words = |from: usize, to: usize| {
        let words = base.words.clone().slice_assign(
            [0..1, from..to, 0..TEXT_DIM],
            Tensor::random(
                [1, to - from, TEXT_DIM],
                Distribution::Normal(0.0, 1.0),
                &device,
            ),
        );
        TextCondition {
            words,
            ..base.clone()
        }
    };
    let padding_changed = with_words(real, WORDS);
    let real_word_changed = with_words(0, 1);
    let x: Tensor<3> = Tensor::random([1, 9, FEATS], Distribution::Normal(0.0, 1.0), &device);
    let tolerance = semboost_model::backend::test_tolerance(1e-5);
    let differs = |a: &[f32], b: &[f32]| a.iter().zip(b).any(|(p, q)| (p - q).abs() > tolerance);

    let masked = config(true).init(&device).unwrap();
    let out = values(run(&masked, x.clone(), &base, false));
    let padded = values(run(&masked, x.clone(), &padding_changed, false));
    let moved = values(run(&masked, x.clone(), &real_word_changed, false));
    assert!(!differs(&out, &padded), "a padded word changed the output");
    assert!(differs(&out, &moved), "a real word changed nothing");

    let reference = config(false).init(&device).unwrap();
    let out = values(run(&reference, x.clone(), &base, false));
    let padded = values(run(&reference, x, &padding_changed, false));
    assert!(
        differs(&out, &padded),
        "without mask_words every word is attended to"
    );
}
