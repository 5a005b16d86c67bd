//! Our own evaluator: contrastive training lowers the loss on a tiny fixed batch, and a saved
//! evaluator loads back with identical outputs. Sizes are tiny so the suite stays fast.

use burn::tensor::{Device, Distribution, Tensor};
use semboost_eval::evaluator::{
    contrastive_loss, load_evaluator, save_evaluator, CaptionFeatures, EvaluatorBatch,
    EvaluatorTrainer, EvaluatorTrainingConfig,
};

fn tiny_config() -> EvaluatorTrainingConfig {
    EvaluatorTrainingConfig::new(10, 6)
        .with_movement_hidden(8)
        .with_movement_latent(8)
        .with_text_hidden(8)
        .with_motion_hidden(8)
        .with_coemb(4)
        .with_negative_margin(3.0)
        .with_lr(1e-2)
}

fn tiny_batch(config: &EvaluatorTrainingConfig, device: &Device) -> EvaluatorBatch {
    let batch = 4;
    let k = 5;
    let captions = CaptionFeatures {
        word_embs: (0..batch * k * config.d_word)
            .map(|i| ((i * 37 % 17) as f32 / 8.0) - 1.0)
            .collect(),
        pos_onehot: (0..batch * k * config.d_pos)
            .map(|i| f32::from(i % config.d_pos == 3))
            .collect(),
        cap_lens: vec![5, 3, 4, 2],
        max_tokens: k,
    };
    let m_lens = vec![16, 8, 12, 16];
    let motions: Vec<Vec<f32>> = m_lens
        .iter()
        .enumerate()
        .map(|(b, &len)| {
            (0..len * config.pose_dim)
                .map(|i| ((i * (b + 3)) % 11) as f32 / 5.0 - 1.0)
                .collect()
        })
        .collect();
    EvaluatorBatch::from_host(
        captions,
        config.d_pos,
        &motions,
        m_lens,
        config.pose_dim,
        16,
        device,
    )
    .unwrap()
}

/// `torch.nn.functional.pairwise_distance`'s default eps, added to every difference.
const PAIRWISE_EPS: f64 = 1e-6;

/// T2M's contrastive loss by its definition, in f64: the mean over pairs of d² (matching
/// pairs) or max(0, margin − d)² (mismatched ones), d = ‖a − b + eps‖.
fn contrastive_by_definition(a: &[[f64; 3]], b: &[[f64; 3]], negative: bool, margin: f64) -> f64 {
    let per_pair = a.iter().zip(b).map(|(a, b)| {
        let d = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y + PAIRWISE_EPS).powi(2))
            .sum::<f64>()
            .sqrt();
        if negative {
            (margin - d).max(0.0).powi(2)
        } else {
            d * d
        }
    });
    per_pair.sum::<f64>() / a.len() as f64
}

#[test]
fn contrastive_loss_matches_its_definition() {
    let device = semboost_model::test_device();
    // Pairs inside and outside the margin (the second one is clamped to 0 when negative),
    // and one at distance ~eps.
    let a = [
        [0.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.5, -2.0, 0.25],
        [2.0, 2.0, 2.0],
    ];
    let b = [
        [3.0, 4.0, 1.0],
        [7.0, -7.0, 9.0],
        [1.5, -1.0, 0.75],
        [2.0, 2.0, 2.0],
    ];
    let tensor = |rows: &[[f64; 3]]| {
        let flat: Vec<f32> = rows.iter().flatten().map(|&v| v as f32).collect();
        Tensor::<1>::from_floats(flat.as_slice(), &device).reshape([rows.len(), 3])
    };
    for negative in [false, true] {
        let got: f32 = contrastive_loss(tensor(&a), tensor(&b), negative, 10.0).into_scalar();
        let want = contrastive_by_definition(&a, &b, negative, 10.0);
        // Inputs are exact in f32; the difference is a few f32 roundings of values ≤ 200
        // (squares, a sqrt and a sum of four), i.e. a few ulp relative to the result.
        let tolerance = 8.0 * f64::from(f32::EPSILON) * want.abs().max(1.0);
        assert!(
            (f64::from(got) - want).abs() <= tolerance,
            "negative {negative}: {got} vs {want} (tolerance {tolerance:e})"
        );
    }
}

#[test]
fn training_lowers_the_loss_on_a_fixed_batch() {
    let device = semboost_model::test_device().autodiff();
    device.seed(7);
    let config = tiny_config();
    let batch = tiny_batch(&config, &device);
    let mut trainer = EvaluatorTrainer::new(config, &device);
    let first = trainer.step(&batch).unwrap().total();
    let mut last = first;
    for _ in 0..40 {
        last = trainer.step(&batch).unwrap().total();
    }
    assert_eq!(trainer.steps(), 41);
    assert!(last < first * 0.8, "loss went from {first} to {last}");
}

#[test]
fn saved_evaluator_loads_back() {
    let device = semboost_model::test_device();
    let config = tiny_config();
    let evaluator = config.init_evaluator(&device);
    let dir = tempfile::tempdir().unwrap();
    save_evaluator(dir.path(), &evaluator, &config).unwrap();
    let (loaded, loaded_config) = load_evaluator(dir.path(), &device).unwrap();
    assert_eq!(loaded_config.coemb, config.coemb);
    let motions = Tensor::<3>::random([2, 8, 10], Distribution::Default, &device);
    let a = evaluator
        .motion_embeddings(motions.clone(), &[8, 4])
        .unwrap()
        .embeddings;
    let b = loaded
        .motion_embeddings(motions, &[8, 4])
        .unwrap()
        .embeddings;
    let diff: f32 = (a - b).abs().max().into_scalar();
    assert_eq!(diff, 0.0);
    let missing = load_evaluator(&dir.path().join("nope"), &device).unwrap_err();
    assert!(missing.to_string().contains("evaluator.json"), "{missing}");
}
