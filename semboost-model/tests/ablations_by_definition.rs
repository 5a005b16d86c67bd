//! The DEFE-only and SAD-only ablations (paper §4.4, Table 4) checked by their definitions on
//! the camd fixture's weights, not only by their shapes:
//! - **DEFE-only** is CAMD without SAD's cross-attention to the words. So DEFE-only, given
//!   CAMD's weights less the cross-attention ones, must equal the full CAMD whose
//!   cross-attention output projections are zero (a pre-norm residual branch that adds 0).
//! - **SAD-only** is CAMD with the plain frame embedding instead of DEFE. So SAD-only, given
//!   CAMD's weights less DEFE's, must equal the full CAMD whose DEFE passes the frame
//!   embedding through unchanged: fusion layer branches zeroed (`wo`, FFN `w2`), compression
//!   `[I | 0]` with zero bias.
//!
//! Both sides run the same layers on different module trees (the ablation skips a block, the
//! reference computes it and adds zeros), and each is also checked to differ from the
//! unmodified CAMD, so neither comparison can pass trivially.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;
use semboost_model::camd::FrameEncoder;
use semboost_model::reference::Fixture;
use semboost_model::DenoiserConfig;

/// The reference adds exact zeros where the ablation skips a block, so the two agree to
/// f32 round-off of a different evaluation order at most (in practice they are equal).
const SAME_TOLERANCE: f32 = 1e-5;
/// Removing cross-attention or DEFE from the fixture changes its outputs by far more.
const ABLATION_CHANGES_AT_LEAST: f32 = 1e-3;

fn camd_fixture() -> Fixture {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../testdata/reference/denoisers/camd");
    Fixture::open(&dir).expect("camd fixture")
}

/// The fixture's weights by name: (shape, f32 values).
type Weights = BTreeMap<String, (Vec<usize>, Vec<f32>)>;

fn read_weights(path: &Path) -> Weights {
    let bytes = std::fs::read(path).unwrap();
    let file = SafeTensors::deserialize(&bytes).unwrap();
    file.tensors()
        .into_iter()
        .map(|(name, view)| {
            assert_eq!(view.dtype(), Dtype::F32, "{name}");
            let values = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            (name, (view.shape().to_vec(), values))
        })
        .collect()
}

fn write_weights(weights: &Weights, path: &Path) -> PathBuf {
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = weights
        .iter()
        .map(|(name, (shape, values))| {
            let raw = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            (name.clone(), shape.clone(), raw)
        })
        .collect();
    let views = bytes.iter().map(|(name, shape, raw)| {
        (
            name.clone(),
            TensorView::new(Dtype::F32, shape.clone(), raw).unwrap(),
        )
    });
    safetensors::serialize_to_file(views, None, path).unwrap();
    path.to_path_buf()
}

fn zero(weights: &mut Weights, name: &str) {
    let (_, values) = weights.get_mut(name).unwrap_or_else(|| panic!("no {name}"));
    values.fill(0.0);
}

/// Every output of the fixture's cases (cond, uncond, guided) with `config` and `weights`.
fn outputs(fixture: &Fixture, config: DenoiserConfig, weights: &Path) -> Vec<(String, Vec<f32>)> {
    let device = semboost_model::test_device();
    let mut fixture = fixture.clone();
    fixture.config = config;
    let model = fixture.load_model_from(weights, &device).unwrap();
    fixture
        .run(&model, &device)
        .unwrap()
        .into_iter()
        .map(|(name, t)| (name, t.into_data().try_to_vec::<f32>().unwrap()))
        .collect()
}

fn largest_gap(a: &[(String, Vec<f32>)], b: &[(String, Vec<f32>)]) -> f32 {
    a.iter()
        .zip(b)
        .flat_map(|((na, va), (nb, vb))| {
            assert_eq!(na, nb);
            va.iter().zip(vb).map(|(x, y)| (x - y).abs())
        })
        .fold(0.0, f32::max)
}

fn camd_config(fixture: &Fixture) -> semboost_model::camd::CamdConfig {
    let DenoiserConfig::Camd(c) = fixture.config.clone() else {
        panic!("camd fixture is CAMD-family")
    };
    c
}

/// The ablation (`ablation_config` on `ablation_weights`) against the full CAMD on
/// `reference_weights`: equal within [`SAME_TOLERANCE`], and both unlike CAMD on its own weights.
fn assert_ablation_is_camd_with(
    fixture: &Fixture,
    what: &str,
    reference_weights: &Weights,
    ablation_config: DenoiserConfig,
    ablation_weights: &Weights,
) {
    let tmp = tempfile::tempdir().unwrap();
    let camd = fixture.config.clone();
    let reference = outputs(
        fixture,
        camd.clone(),
        &write_weights(reference_weights, &tmp.path().join("r.safetensors")),
    );
    let ablation = outputs(
        fixture,
        ablation_config,
        &write_weights(ablation_weights, &tmp.path().join("a.safetensors")),
    );
    let gap = largest_gap(&ablation, &reference);
    assert!(gap <= SAME_TOLERANCE, "{what}: {gap:e}");
    let full = outputs(fixture, camd, &fixture.dir.join("weights.safetensors"));
    let change = largest_gap(&ablation, &full);
    assert!(
        change > ABLATION_CHANGES_AT_LEAST,
        "{what}: the removed block changed nothing ({change:e})"
    );
}

#[test]
fn defe_only_is_camd_without_cross_attention() {
    let fixture = camd_fixture();
    let c = camd_config(&fixture);
    let full = read_weights(&fixture.dir.join("weights.safetensors"));
    let mut silenced = full.clone();
    let mut ablation = full;
    for layer in 0..c.num_layers {
        let prefix = format!("seqTransEncoder.layers.{layer}.");
        zero(&mut silenced, &format!("{prefix}cross_attn.wo.weight"));
        ablation.retain(|name, _| {
            !(name.starts_with(&format!("{prefix}cross_attn."))
                || *name == format!("{prefix}norm3.weight"))
        });
    }
    assert_ablation_is_camd_with(
        &fixture,
        "DEFE-only vs CAMD with silent cross-attention",
        &silenced,
        DenoiserConfig::Camd(c.with_cross_attention(false)),
        &ablation,
    );
}

#[test]
fn sad_only_is_camd_with_a_pass_through_defe() {
    let fixture = camd_fixture();
    let c = camd_config(&fixture);
    let full = read_weights(&fixture.dir.join("weights.safetensors"));
    let mut pass_through = full.clone();
    for branch in ["self_attn.wo", "ffn.w2"] {
        zero(
            &mut pass_through,
            &format!("encode_compress.0.layers.0.{branch}.weight"),
        );
    }
    zero(&mut pass_through, "encode_compress.1.bias");
    // torch's Linear layout (out, in): output i reads input i, the frame half of [frames, global].
    let (shape, compress) = pass_through.get_mut("encode_compress.1.weight").unwrap();
    let (d, two_d) = (shape[0], shape[1]);
    assert_eq!(two_d, 2 * d);
    compress.fill(0.0);
    (0..d).for_each(|i| compress[i * two_d + i] = 1.0);
    let mut ablation = full;
    ablation.retain(|name, _| {
        !(name.starts_with("code_full.") || name.starts_with("encode_compress."))
    });
    assert_ablation_is_camd_with(
        &fixture,
        "SAD-only vs CAMD with a pass-through DEFE",
        &pass_through,
        DenoiserConfig::Camd(c.with_frame_encoder(FrameEncoder::Linear)),
        &ablation,
    );
}
