//! Golden test of the T2M evaluator networks against
//! `testdata/reference/humanml3d/evaluator_arch_small.json` (README tolerance 1e-5): packed
//! BiGRU semantics, the convolutions' receptive field and the descending-length sort.

use burn::tensor::{Device, Tensor, TensorData};
use semboost_eval::evaluator::{T2mEvaluator, TensorMap, UNIT_LENGTH};
use serde_json::Value;

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../testdata/reference/humanml3d/evaluator_arch_small.json"
);
/// README tolerance for this file.
const TOL: f32 = 1e-5;

fn load() -> Value {
    let text = std::fs::read_to_string(FIXTURE).unwrap_or_else(|e| panic!("{FIXTURE}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn shape_of(v: &Value) -> Vec<usize> {
    let mut shape = Vec::new();
    let mut cur = v;
    while let Some(items) = cur.as_array() {
        shape.push(items.len());
        cur = &items[0];
    }
    shape
}

fn flat(v: &Value, out: &mut Vec<f32>) {
    match v {
        Value::Array(items) => items.iter().for_each(|i| flat(i, out)),
        other => out.push(other.as_f64().unwrap() as f32),
    }
}

fn tensor3(v: &Value, device: &Device) -> Tensor<3> {
    let shape = shape_of(v);
    let mut data = Vec::new();
    flat(v, &mut data);
    Tensor::from_data(
        TensorData::new(data, [shape[0], shape[1], shape[2]]),
        device,
    )
}

fn usizes(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}

fn assert_close(got: Tensor<3>, want: &Value, what: &str) {
    assert_eq!(got.dims().to_vec(), shape_of(want), "{what} shape");
    let got: Vec<f32> = got.into_data().try_into_vec().unwrap();
    let mut expected = Vec::new();
    flat(want, &mut expected);
    for (i, (g, w)) in got.iter().zip(&expected).enumerate() {
        assert!((g - w).abs() <= TOL, "{what}[{i}]: got {g}, want {w}");
    }
}

fn evaluator(doc: &Value, device: &Device) -> T2mEvaluator {
    let w = &doc["weights"];
    let map = |key: &str| TensorMap::from_json(format!("fixture {key}"), &w[key]).unwrap();
    T2mEvaluator::from_tensor_maps(
        map("movement_encoder"),
        map("motion_encoder"),
        map("text_encoder"),
        device,
    )
    .unwrap()
}

#[test]
fn config_matches_the_fixture() {
    let doc = load();
    let ev = evaluator(&doc, &semboost_model::test_device());
    let c = &doc["config"];
    assert_eq!(
        ev.pose_dim() - 4,
        c["pose_dim_minus4"].as_u64().unwrap() as usize
    );
    assert_eq!(ev.coemb_dim(), c["coemb"].as_u64().unwrap() as usize);
    assert_eq!(
        ev.text_encoder.d_word(),
        c["word_size"].as_u64().unwrap() as usize
    );
    assert_eq!(UNIT_LENGTH, c["unit_length"].as_u64().unwrap() as usize);
}

#[test]
fn text_embedding_matches_reference() {
    let doc = load();
    let device = semboost_model::test_device();
    let ev = evaluator(&doc, &device);
    let inputs = &doc["text_inputs"];
    let emb = ev
        .text_embeddings(
            tensor3(&inputs["word_embs"], &device),
            tensor3(&inputs["pos_onehot"], &device),
            &usizes(&inputs["cap_lens"]),
        )
        .unwrap();
    assert_close(
        emb.unsqueeze_dim(0),
        &Value::Array(vec![doc["text_expected"]["text_embedding"].clone()]),
        "text embedding",
    );
}

#[test]
fn motion_embedding_matches_reference_in_sorted_order() {
    let doc = load();
    let device = semboost_model::test_device();
    let ev = evaluator(&doc, &device);
    let inputs = &doc["motion_inputs"];
    let expected = &doc["motion_expected"];
    let motions = tensor3(&inputs["motions_incl_4_foot_dims"], &device);
    let m_lens = usizes(&inputs["m_lens"]);
    let sorted = ev.motion_embeddings(motions.clone(), &m_lens).unwrap();
    assert_eq!(sorted.order, usizes(&expected["align_idx_desc_len"]));
    let idx: Vec<i64> = sorted.order.iter().map(|&i| i as i64).collect();
    let idx = Tensor::from_data(TensorData::new(idx, [sorted.order.len()]), &device);
    let movements = ev.movements(motions.select(0, idx)).unwrap();
    assert_close(movements, &expected["movements_sorted"], "movements");
    assert_close(
        sorted.embeddings.unsqueeze_dim(0),
        &Value::Array(vec![expected["motion_embedding_sorted"].clone()]),
        "motion embedding",
    );
}

#[test]
fn unknown_or_incomplete_layouts_are_rejected() {
    let doc = load();
    let device = semboost_model::test_device();
    let w = &doc["weights"];
    let mut text = w["text_encoder"].clone();
    text.as_object_mut().unwrap().remove("hidden");
    let err = T2mEvaluator::from_tensor_maps(
        TensorMap::from_json("movement", &w["movement_encoder"]).unwrap(),
        TensorMap::from_json("motion", &w["motion_encoder"]).unwrap(),
        TensorMap::from_json("text", &text).unwrap(),
        &device,
    )
    .unwrap_err();
    assert!(err.to_string().contains("`hidden` is missing"), "{err}");
    let mut motion = w["motion_encoder"].clone();
    motion["extra.weight"] = serde_json::json!({"shape": [1], "data": [0.0]});
    let err = T2mEvaluator::from_tensor_maps(
        TensorMap::from_json("movement", &w["movement_encoder"]).unwrap(),
        TensorMap::from_json("motion", &motion).unwrap(),
        TensorMap::from_json("text", &w["text_encoder"]).unwrap(),
        &device,
    )
    .unwrap_err();
    assert!(err.to_string().contains("extra.weight"), "{err}");
}
