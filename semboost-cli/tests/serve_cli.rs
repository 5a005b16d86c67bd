//! `semboost serve` (issue #20) as a user starts it: the URL it prints, the shipped model and
//! named checkpoints it serves, and flag errors. The API itself is tested in semboost-serve.

#[path = "common/server.rs"]
mod server;

use std::process::Command;

use server::Server;

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");

fn serve(args: &[&str]) -> Server {
    Server::start(args, None)
}

#[test]
fn serves_the_shipped_model_and_prints_its_url() {
    let server = serve(&[]);
    let models = server.get("/api/models");
    assert!(models.starts_with("HTTP/1.1 200"), "{models}");
    assert!(models.contains(r#""name":"shipped""#), "{models}");
    assert!(models.contains(r#""formats":["joints.json","joints.npy","motion.bvh","motion.gif"]"#));
    let page = server.get("/");
    assert!(page.contains("semboost serve"));
}

#[test]
fn named_checkpoints_are_served_side_by_side() {
    let server = serve(&[
        "--checkpoint",
        &format!("demo={DEMO}"),
        "--checkpoint",
        "shipped",
    ]);
    let models = server.get("/api/models");
    let (demo, shipped) = (
        models.find(r#""name":"demo""#),
        models.find(r#""name":"shipped""#),
    );
    assert!(
        demo.is_some() && shipped.is_some() && demo < shipped,
        "{models}"
    );
}

#[test]
fn bad_checkpoint_flags_are_errors() {
    for (flag, words) in [("nameless", "NAME=DIR"), ("x=/no/such/dir", "checkpoint x")] {
        let out = Command::new(BIN)
            .args(["serve", "--port", "0", "--checkpoint", flag])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(words), "{flag}: {err}");
    }
}
