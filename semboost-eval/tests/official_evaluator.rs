//! The official T2M evaluator's loaders against files in the reference's own formats
//! (`testdata/t2m_evaluator/`, written by `benches/reference/make_t2m_evaluator_fixtures.py`
//! with text-to-motion's `networks/modules.py` classes): `torch.save` finest.tar (zip and
//! pre-1.6 legacy), `np.save` meta statistics, the real GloVe vocabulary pickles. The
//! networks loaded from them must reproduce what the reference's `EvaluatorModelWrapper`
//! computed (1e-5), and broken files must give errors naming them.

use std::path::{Path, PathBuf};

use burn::tensor::{Tensor, TensorData};
use semboost_eval::data::{DatasetEvaluator, EvaluatorSource};
use semboost_eval::evaluator::{
    OfficialEvaluator, OfficialEvaluatorFiles, T2mEvaluator, MAX_TEXT_LEN, POS_TAGS,
};
use semboost_motion::features::Features;
use semboost_motion::io::npy::read_array;
use serde_json::Value;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../testdata/t2m_evaluator");
const TOL: f32 = 1e-5;

fn root() -> PathBuf {
    PathBuf::from(ROOT)
}

fn t2m_dir() -> PathBuf {
    root().join("checkpoints/t2m")
}

fn cases() -> Value {
    let path = root().join("cases/cases.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn floats(v: &Value) -> Vec<f32> {
    match v {
        Value::Array(items) => items.iter().flat_map(floats).collect(),
        other => vec![other.as_f64().unwrap() as f32],
    }
}

fn usizes(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}

fn max_abs_diff(got: &[f32], want: &[f32]) -> f32 {
    assert_eq!(got.len(), want.len());
    got.iter()
        .zip(want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max)
}

fn assert_close(got: &[f32], want: &[f32], what: &str) {
    let diff = max_abs_diff(got, want);
    eprintln!("{what}: max abs diff {diff:.3e}");
    assert!(diff <= TOL, "{what}: max abs diff {diff} > {TOL}");
}

/// Caption `(text, tokens)` pairs of the cases.
fn captions(cases: &Value) -> Vec<(String, Vec<String>)> {
    cases["captions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let tokens = c["tokens"]
                .as_array()
                .unwrap()
                .iter()
                .map(|t| t.as_str().unwrap().to_string())
                .collect();
            (c["text"].as_str().unwrap().to_string(), tokens)
        })
        .collect()
}

/// The raw feature clips, each cut to its length.
fn clips(cases: &Value) -> Vec<Features> {
    let motions = read_array(&root().join("cases/motions.npy")).unwrap();
    let [n, frames, dim] = motions.shape[..] else {
        panic!("motions.npy shape {:?}", motions.shape)
    };
    let lens = usizes(&cases["m_lens"]);
    assert_eq!(lens.len(), n);
    lens.iter()
        .enumerate()
        .map(|(i, &len)| Features {
            dim,
            data: motions.data[i * frames * dim..][..len * dim].to_vec(),
        })
        .collect()
}

fn official() -> OfficialEvaluator {
    let files = OfficialEvaluatorFiles::locate(&t2m_dir()).unwrap();
    OfficialEvaluator::load(&files, &semboost_model::test_device()).unwrap()
}

#[test]
fn locates_the_reference_layout() {
    let files = OfficialEvaluatorFiles::locate(&t2m_dir()).unwrap();
    assert!(files
        .checkpoint
        .ends_with("text_mot_match/model/finest.tar"));
    assert!(files.mean.ends_with("Comp_v6_KLD01/meta/mean.npy"));
    assert!(files.glove_dir.join("our_vab_data.npy").is_file());
    assert!(OfficialEvaluatorFiles::looks_official(&t2m_dir()));
}

#[test]
fn sizes_come_from_the_weights() {
    let cases = cases();
    let sizes = &cases["sizes"];
    let o = official();
    let size = |k: &str| sizes[k].as_u64().unwrap() as usize;
    assert_eq!(o.evaluator.pose_dim(), size("dim_pose"));
    assert_eq!(o.evaluator.text_encoder.d_word(), size("dim_word"));
    assert_eq!(o.evaluator.text_encoder.d_pos(), POS_TAGS.len());
    assert_eq!(o.evaluator.coemb_dim(), size("dim_coemb_hidden"));
    assert_eq!(
        o.evaluator.movement_encoder.d_output(),
        size("dim_movement_latent")
    );
    assert_eq!(o.normalization.dim(), 263);
    assert_eq!(o.words.dim(), size("dim_word"));
}

#[test]
fn glove_and_pos_tags_match_the_reference_preparation() {
    let cases = cases();
    let o = official();
    for (i, c) in cases["captions"].as_array().unwrap().iter().enumerate() {
        let tokens: Vec<&str> = c["tokens"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_str().unwrap())
            .collect();
        let enc = o.words.encode_caption(&tokens, MAX_TEXT_LEN);
        assert_eq!(
            enc.sent_len,
            c["sent_len"].as_u64().unwrap() as usize,
            "caption {i}"
        );
        let pos: Vec<&str> = enc
            .pos_onehot
            .chunks_exact(POS_TAGS.len())
            .map(|row| POS_TAGS[row.iter().position(|&x| x == 1.0).unwrap()])
            .collect();
        let want: Vec<&str> = c["pos"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p.as_str().unwrap())
            .collect();
        assert_eq!(pos, want, "caption {i} POS one-hots");
        assert_eq!(
            enc.word_embs,
            floats(&c["word_embs"]),
            "caption {i} vectors"
        );
    }
}

#[test]
fn embeddings_match_the_reference_wrapper() {
    let cases = cases();
    let evaluator = DatasetEvaluator::from_official(official()).unwrap();
    let caps = captions(&cases);
    let refs: Vec<(&str, &[String])> = caps
        .iter()
        .map(|(t, tok)| (t.as_str(), tok.as_slice()))
        .collect();
    let text = evaluator.embed_texts(&refs, "text").unwrap();
    assert_close(
        text.rows_slice(0, text.rows()),
        &floats(&cases["text_embeddings"]),
        "text embeddings",
    );
    let clips = clips(&cases);
    let clip_refs: Vec<&Features> = clips.iter().collect();
    let motion = evaluator.embed_motions(&clip_refs, "motion").unwrap();
    assert_close(
        motion.rows_slice(0, motion.rows()),
        &floats(&cases["motion_embeddings"]),
        "motion embeddings",
    );
}

/// `get_co_embeddings` on the wrapper's own batch: the same sorted order as the reference.
fn co_embeddings_match(evaluator: &T2mEvaluator, cases: &Value, what: &str) {
    let device = semboost_model::test_device();
    let o = official();
    let caps = captions(cases);
    let clips = clips(cases);
    let batch = usizes(&cases["wrapper_batch_order"]);
    let (k, dw, dp) = (MAX_TEXT_LEN + 2, o.words.dim(), POS_TAGS.len());
    let (mut words, mut pos, mut cap_lens) = (Vec::new(), Vec::new(), Vec::new());
    let frames = clips.iter().map(Features::frames).max().unwrap();
    let dim = evaluator.pose_dim();
    let mut motions = vec![0.0f32; batch.len() * frames * dim];
    let mut m_lens = Vec::new();
    for (b, &i) in batch.iter().enumerate() {
        let tokens: Vec<&str> = caps[i].1.iter().map(String::as_str).collect();
        let enc = o.words.encode_caption(&tokens, MAX_TEXT_LEN);
        words.extend(enc.word_embs);
        pos.extend(enc.pos_onehot);
        cap_lens.push(enc.sent_len);
        let mut clip = clips[i].data.clone();
        o.normalization.normalize(&mut clip);
        motions[b * frames * dim..][..clip.len()].copy_from_slice(&clip);
        m_lens.push(clips[i].frames());
    }
    let n = batch.len();
    let words = Tensor::<3>::from_data(TensorData::new(words, [n, k, dw]), &device);
    let pos = Tensor::<3>::from_data(TensorData::new(pos, [n, k, dp]), &device);
    let motions = Tensor::<3>::from_data(TensorData::new(motions, [n, frames, dim]), &device);
    let (text, motion) = evaluator
        .co_embeddings(words, pos, &cap_lens, motions, &m_lens)
        .unwrap();
    assert_eq!(motion.order, usizes(&cases["wrapper_align_idx"]));
    let rows = |t: Tensor<2>| -> Vec<f32> { t.into_data().try_into_vec().unwrap() };
    assert_close(
        &rows(text),
        &floats(&cases["wrapper_text_embeddings"]),
        &format!("{what} text (sorted)"),
    );
    assert_close(
        &rows(motion.embeddings),
        &floats(&cases["wrapper_motion_embeddings"]),
        &format!("{what} motion (sorted)"),
    );
}

#[test]
fn co_embeddings_keep_the_reference_order() {
    co_embeddings_match(&official().evaluator, &cases(), "zip finest.tar");
}

#[test]
fn legacy_torch_save_format_reads_the_same() {
    let device = semboost_model::test_device();
    let legacy =
        T2mEvaluator::load_official_checkpoint(&root().join("finest_legacy.tar"), &device).unwrap();
    co_embeddings_match(&legacy, &cases(), "legacy finest.tar");
}

/// A copy of the reference layout in a temporary folder, without `skip`.
fn layout_without(skip: &str) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    copy_tree(&root(), tmp.path(), skip);
    let t2m = tmp.path().join("checkpoints/t2m");
    (tmp, t2m)
}

fn copy_tree(from: &Path, to: &Path, skip: &str) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name();
        if name == skip {
            continue;
        }
        let target = to.join(&name);
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target, skip);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

fn open_error(t2m: &Path) -> String {
    let device = semboost_model::test_device();
    DatasetEvaluator::open(t2m, None, &device)
        .map(|_| ())
        .unwrap_err()
        .to_string()
}

#[test]
fn missing_files_are_named_with_their_path() {
    for (skip, needle) in [
        ("finest.tar", "text_mot_match/model/finest.tar"),
        ("mean.npy", "Comp_v6_KLD01/meta/mean.npy"),
        ("our_vab_data.npy", "our_vab_data.npy"),
        ("our_vab_idx.pkl", "glove/our_vab_idx.pkl"),
        ("our_vab_words.pkl", "glove/our_vab_words.pkl"),
    ] {
        let (_tmp, t2m) = layout_without(skip);
        let err = open_error(&t2m);
        eprintln!("without {skip}: {err}");
        assert!(
            err.contains(needle) && err.contains("not found"),
            "without {skip}: {err}"
        );
    }
}

#[test]
fn an_explicit_glove_folder_is_used() {
    let (tmp, t2m) = layout_without("glove");
    let device = semboost_model::test_device();
    let err = DatasetEvaluator::open(&t2m, None, &device).unwrap_err();
    assert!(err.to_string().contains("--glove"), "{err}");
    let glove = tmp.path().join("elsewhere");
    copy_tree(&root().join("glove"), &glove, "");
    let source = EvaluatorSource::detect(&t2m, Some(&glove)).unwrap();
    assert!(
        source.describe().contains("elsewhere"),
        "{}",
        source.describe()
    );
    source.load(&device).unwrap();
}

#[test]
fn broken_checkpoints_are_errors_naming_the_file() {
    let (_tmp, t2m) = layout_without("");
    let finest = t2m.join("text_mot_match/model/finest.tar");
    let original = std::fs::read(&finest).unwrap();
    let glove_idx = t2m.join("../../glove/our_vab_idx.pkl");
    let cases: [(&str, Vec<u8>, &str); 4] = [
        // A pickle of a dict with no tensors (the vocabulary index).
        (
            "no tensors",
            std::fs::read(&glove_idx).unwrap(),
            "holds no tensors",
        ),
        (
            "not a checkpoint",
            b"definitely not a torch file".to_vec(),
            "finest.tar",
        ),
        (
            "truncated",
            original[..original.len() / 2].to_vec(),
            "finest.tar",
        ),
        ("empty", Vec::new(), "finest.tar"),
    ];
    for (what, bytes, needle) in cases {
        std::fs::write(&finest, &bytes).unwrap();
        let err = open_error(&t2m);
        eprintln!("{what}: {err}");
        assert!(
            err.contains(needle) && err.contains("finest.tar"),
            "{what}: {err}"
        );
    }
}

#[test]
fn a_checkpoint_without_the_evaluator_keys_names_the_missing_key() {
    let (_tmp, t2m) = layout_without("");
    let finest = t2m.join("text_mot_match/model/finest.tar");
    std::fs::copy(root().join("finest_text_encoder_only.tar"), &finest).unwrap();
    let err = open_error(&t2m);
    eprintln!("text encoder only: {err}");
    assert!(
        err.contains("finest.tar")
            && err.contains("`movement_encoder`")
            && err.contains("text_encoder"),
        "{err}"
    );
    // A pickle whose root is a list (the vocabulary), not a dict of state dicts.
    std::fs::copy(t2m.join("../../glove/our_vab_words.pkl"), &finest).unwrap();
    let err = open_error(&t2m);
    assert!(err.contains("finest.tar"), "{err}");
}

#[test]
fn saving_an_official_evaluator_is_refused() {
    let evaluator = DatasetEvaluator::from_official(official()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let err = evaluator.save(&tmp.path().join("e")).unwrap_err();
    assert!(err.to_string().contains("GloVe"), "{err}");
    assert!(!tmp.path().join("e").exists());
}
