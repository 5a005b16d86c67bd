//! `semboost serve` (issue #20) as a user starts it: the URL it prints, the shipped model and
//! named checkpoints it serves, and flag errors. The API itself is tested in semboost-serve.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");

/// A server on a free loopback port; killed when dropped.
struct Server {
    child: Child,
    addr: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn serve(args: &[&str]) -> Server {
    let mut child = Command::new(BIN)
        .args(["serve", "--port", "0"])
        .args(args)
        .env_remove("SEMBOOST_MODEL_DIR")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("run semboost serve");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("http://")
        .nth(1)
        .and_then(|rest| rest.split('/').next())
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .to_string();
    assert!(addr.starts_with("127.0.0.1:"), "{line}");
    Server { child, addr }
}

fn get(addr: &str, path: &str) -> String {
    let mut stream = TcpStream::connect(addr).unwrap();
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut answer = String::new();
    stream.read_to_string(&mut answer).unwrap();
    answer
}

#[test]
fn serves_the_shipped_model_and_prints_its_url() {
    let server = serve(&[]);
    let models = get(&server.addr, "/api/models");
    assert!(models.starts_with("HTTP/1.1 200"), "{models}");
    assert!(models.contains(r#""name":"shipped""#), "{models}");
    assert!(models.contains(r#""formats":["joints.json","joints.npy","motion.bvh","motion.gif"]"#));
    let page = get(&server.addr, "/");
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
    let models = get(&server.addr, "/api/models");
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
