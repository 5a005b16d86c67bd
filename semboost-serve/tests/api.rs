//! The API with the shipped demo model (`models/demo`): generate, poll, fetch every format.

mod common;

use std::path::Path;

use common::{call, start, submit, wait_finished};
use semboost_diffusion::LoadedModel;
use semboost_motion::io::npy::read_array_from_bytes;
use semboost_serve::NamedModel;

fn demo() -> NamedModel {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/demo");
    let model = LoadedModel::load(&dir, &semboost_model::test_device()).unwrap();
    NamedModel::new("demo", model)
}

#[test]
fn generate_poll_and_fetch_every_format() {
    let addr = start(vec![demo()]);
    let models = call(addr, "GET", "/api/models", None).json();
    assert_eq!(models["models"][0]["name"], "demo");
    assert_eq!(models["models"][0]["max_frames"], 120);

    let id = submit(
        addr,
        r#"{"text": "a person walks forward", "seconds": 2, "steps": 8, "samples": 2, "seed": 3}"#,
    );
    let status = wait_finished(addr, id);
    assert_eq!(status["state"], "done", "{status}");
    assert_eq!(status["steps_done"], 8);
    assert_eq!(status["steps_total"], 8);
    assert_eq!(status["text"], "a person walks forward");
    let results = status["results"].as_array().unwrap();
    assert_eq!(results.len(), 2);

    let joints = call(addr, "GET", results[1]["joints"].as_str().unwrap(), None);
    assert_eq!(joints.status, 200);
    let joints = joints.json();
    assert_eq!(joints["frames"], 40);
    assert_eq!(joints["joints"].as_array().unwrap().len(), 40);
    assert_eq!(joints["joints"][0].as_array().unwrap().len(), 22);

    let files = &results[0]["files"];
    let npy = call(addr, "GET", files["npy"].as_str().unwrap(), None);
    assert_eq!(npy.status, 200);
    assert!(npy.body.starts_with(b"\x93NUMPY"));
    let array = read_array_from_bytes(&npy.body, "joints.npy").unwrap();
    assert_eq!(array.shape, [40, 22, 3]);
    assert!(array.data.iter().all(|v| v.is_finite()));

    let bvh = call(addr, "GET", files["bvh"].as_str().unwrap(), None);
    assert_eq!(bvh.status, 200);
    let bvh = String::from_utf8(bvh.body).unwrap();
    assert!(bvh.starts_with("HIERARCHY"), "{}", &bvh[..40]);
    assert!(bvh.contains("Frames: 40"));

    let gif = call(addr, "GET", files["gif"].as_str().unwrap(), None);
    assert_eq!((gif.status, gif.content_type.as_str()), (200, "image/gif"));
    assert!(gif.body.starts_with(b"GIF89a"));

    let page = call(addr, "GET", "/", None);
    assert_eq!(page.status, 200);
    assert!(String::from_utf8_lossy(&page.body).contains("getContext(\"2d\")"));
}

#[test]
fn the_same_seed_gives_the_same_motion() {
    let addr = start(vec![demo()]);
    let body = r#"{"text": "a person jumps", "frames": 20, "steps": 4, "seed": 7}"#;
    let fetch = |id: u64| {
        let path = format!("/api/jobs/{id}?wait=30&until=done");
        assert_eq!(call(addr, "GET", &path, None).json()["state"], "done");
        call(addr, "GET", &format!("/api/jobs/{id}/0/joints.npy"), None).body
    };
    let (a, b) = (submit(addr, body), submit(addr, body));
    assert_eq!(fetch(a), fetch(b));
}

#[test]
fn a_story_is_served_as_one_long_motion() {
    let addr = start(vec![demo()]);
    let id = submit(
        addr,
        r#"{"text": "a person walks forward.|a person turns left.", "frames": 80, "steps": 4}"#,
    );
    let status = wait_finished(addr, id);
    assert_eq!(status["state"], "done", "{status}");
    // Two takes of 4 steps; 2 × 80 frames less one 20-frame handshake.
    assert_eq!(
        (
            status["steps_done"].as_u64(),
            status["steps_total"].as_u64()
        ),
        (Some(8), Some(8))
    );
    assert_eq!(status["frames"], 140);
    assert_eq!(
        status["text"],
        "a person walks forward. | a person turns left."
    );
    let results = status["results"].as_array().unwrap();
    assert_eq!(results.len(), 1);
    let joints = call(addr, "GET", results[0]["joints"].as_str().unwrap(), None).json();
    assert_eq!(joints["frames"], 140);
    let refused = call(
        addr,
        "POST",
        "/api/generate",
        Some(r#"{"text": "a walk.|a turn.", "frames": 60}"#),
    );
    assert_eq!(refused.status, 400);
    assert!(refused.json()["field"] == "frames", "{:?}", refused.json());
}

/// `trajectory` (issue #40): the motion follows the drawn path in the world, the waypoints
/// of a sparse one at their frames.
#[test]
fn a_trajectory_is_followed() {
    let addr = start(vec![demo()]);
    let frames = 60;
    let path: Vec<String> = (0..frames)
        .map(|t| {
            if t % 20 == 0 || t == frames - 1 {
                format!("[{}, {}]", 1.0 + 0.02 * t as f32, -0.5 + 0.01 * t as f32)
            } else {
                "null".into()
            }
        })
        .collect();
    let body = format!(
        r#"{{"text": "a person walks", "steps": 6, "samples": 2, "trajectory": [{}]}}"#,
        path.join(",")
    );
    let status = wait_finished(addr, submit(addr, &body));
    assert_eq!(status["state"], "done", "{status}");
    assert_eq!(status["steps_total"], 12);
    let joints = call(
        addr,
        "GET",
        status["results"][1]["joints"].as_str().unwrap(),
        None,
    )
    .json();
    assert_eq!(joints["frames"], frames);
    for t in [0usize, 20, 40, 59] {
        let pelvis = &joints["joints"][t][0];
        let (x, z) = (pelvis[0].as_f64().unwrap(), pelvis[2].as_f64().unwrap());
        let want = (1.0 + 0.02 * t as f64, -0.5 + 0.01 * t as f64);
        assert!(
            (x - want.0).abs() < 1e-3 && (z - want.1).abs() < 1e-3,
            "frame {t}: ({x}, {z})"
        );
    }
    let refused = call(
        addr,
        "POST",
        "/api/generate",
        Some(r#"{"text": "a person runs", "trajectory": [[0, 0], [0, 9]]}"#),
    );
    assert_eq!(refused.status, 400);
    assert_eq!(refused.json()["field"], "trajectory");
}
