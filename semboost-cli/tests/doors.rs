//! One prompt and seed through every door — `semboost generate`, `semboost serve`'s downloads
//! and the library (`LoadedModel::shipped` + `generate` + `semboost_render::encode`) — gives
//! byte-identical `.npy` and BVH files (issue #38): one sampling path, one cleanup, one exporter.

#[path = "common/server.rs"]
mod server;

use std::ops::ControlFlow;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use semboost_diffusion::{LoadedModel, SamplingSettings};
use semboost_render::{encode, MotionFile, MotionFormat};
use server::Server;

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const PROMPT: &str = "a person walks forward and waves";
const FRAMES: usize = 40;
const STEPS: usize = 4;
const SEED: u64 = 7;

/// The `.npy` and `.bvh` bytes `semboost generate` writes.
fn from_the_cli(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    let (npy, bvh) = (dir.join("m.npy"), dir.join("m.bvh"));
    let out = Command::new(BIN)
        .args(["generate", "--text", PROMPT])
        .args([
            "--length",
            &FRAMES.to_string(),
            "--steps",
            &STEPS.to_string(),
        ])
        .args(["--seed", &SEED.to_string()])
        .arg("--out")
        .arg(&npy)
        .arg("--out")
        .arg(&bvh)
        .env_remove("SEMBOOST_MODEL_DIR")
        .env("XDG_CACHE_HOME", dir)
        .output()
        .expect("run semboost generate");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (std::fs::read(npy).unwrap(), std::fs::read(bvh).unwrap())
}

/// The same motion through the library's public API, as a program depending on it would.
fn from_the_library(cache: &Path) -> (Vec<u8>, Vec<u8>) {
    // SAFETY: set before any other thread of this test reads the environment.
    unsafe { std::env::set_var("XDG_CACHE_HOME", cache) };
    let device = semboost_model::device(semboost_model::DeviceKind::Cpu).unwrap();
    let model = LoadedModel::shipped(&device).unwrap();
    let settings = SamplingSettings {
        steps: STEPS,
        seed: SEED,
        ..SamplingSettings::default()
    };
    let sampler = settings.sampler_config(model.config.diffusion.steps);
    let motion = model
        .generate(&[PROMPT], FRAMES, &sampler, &mut |_| {
            ControlFlow::Continue(())
        })
        .unwrap()
        .remove(0);
    let file = MotionFile::new(&motion.joints, &motion.features, &motion.text);
    (
        encode(MotionFormat::Npy, &file).unwrap(),
        encode(MotionFormat::Bvh, &file).unwrap(),
    )
}

/// The `.npy` and `.bvh` downloads of `semboost serve` for the same request.
fn from_the_server(cache: &Path) -> (Vec<u8>, Vec<u8>) {
    let server = Server::start(&[], Some(cache));
    let json = |method: &str, path: &str, body: &str| -> serde_json::Value {
        serde_json::from_slice(&server.body(method, path, body)).unwrap()
    };
    let request =
        format!(r#"{{"text": "{PROMPT}", "frames": {FRAMES}, "steps": {STEPS}, "seed": {SEED}}}"#);
    let job = json("POST", "/api/generate", &request);
    let id = job["id"].as_u64().expect("a job id");
    let deadline = Instant::now() + Duration::from_secs(300);
    let files = loop {
        let status = json("GET", &format!("/api/jobs/{id}?wait=25&until=done"), "");
        if status["state"] == "done" {
            break status["results"][0]["files"].clone();
        }
        assert_ne!(status["state"], "failed", "{status}");
        assert!(
            Instant::now() < deadline,
            "the job did not finish: {status}"
        );
    };
    let get = |format: &str| server.body("GET", files[format].as_str().unwrap(), "");
    (get("npy"), get("bvh"))
}

#[test]
fn generate_serve_and_the_library_write_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let cli = from_the_cli(dir.path());
    let library = from_the_library(dir.path());
    let served = from_the_server(dir.path());
    assert!(cli.0.starts_with(b"\x93NUMPY") && cli.1.starts_with(b"HIERARCHY"));
    assert!(
        cli.0 == library.0,
        "the library's .npy differs from generate's"
    );
    assert!(
        cli.1 == library.1,
        "the library's BVH differs from generate's"
    );
    assert!(cli.0 == served.0, "serve's .npy differs from generate's");
    assert!(cli.1 == served.1, "serve's BVH differs from generate's");
}
