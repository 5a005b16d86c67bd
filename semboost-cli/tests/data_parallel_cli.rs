//! `semboost train --nodes 2` (issue #21): two processes over 127.0.0.1, through burn's
//! collective in its global mode, each with half of every batch, train the weights one process
//! trains on the whole batch; rank 0 alone writes the log and checkpoints; `--resume` continues
//! both ranks from rank 0's checkpoint; a rank that dies stops the other with an error instead
//! of a hang.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use burn::module::{Module, ModuleVisitor, Param};
use burn::tensor::{Device, Tensor};
use semboost_diffusion::LoadedModel;

#[path = "common/dataset.rs"]
mod dataset;

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml");
/// The acceptance's bound on the weights of 2 × half batch against 1 × whole batch:
/// ‖a − b‖ / ‖a‖ over all weights. Measured ≈ 1e-7 after 20 steps: the ranks sum their chunks'
/// gradients in another order than one process does, and AdamW, which divides a gradient by
/// its own running magnitude, turns that round-off into visible steps on weights whose
/// gradients are near zero (element by element the worst weight moved 4–6e-5, one small
/// tensor 1.1e-5).
const WEIGHTS_RTOL: f64 = 1e-5;
/// The bound per parameter tensor: well above that round-off, well below what a tensor trained
/// on half the batch shows.
const TENSOR_RTOL: f64 = 1e-4;
/// Longest a test waits for its ranks (20 tiny steps take a few seconds).
const RANK_DEADLINE: Duration = Duration::from_secs(300);
/// `--collective-timeout` of the dying-rank test (also the bound on its ranks' start-up, which
/// on a loaded 2-core box can take a few seconds).
const DEAD_PEER_TIMEOUT_S: u64 = 30;

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "semboost failed:\nstderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A coordinator port P whose data ports P + 1 and P + 2 (the ranks' defaults) are free too,
/// below the ephemeral range the ranks' own client sockets draw from.
fn free_port() -> u16 {
    semboost_collective::free_port_block(3).unwrap()
}

/// A small enhanced dataset that every run reads (`[data] dir`), made once per test.
fn dataset(root: &Path) -> PathBuf {
    dataset::enhanced_dataset(BIN, root, 24, 5)
}

/// The smoke config on `data` with `max_steps` steps and a checkpoint every 10.
fn config(root: &Path, data: &Path, max_steps: u64) -> PathBuf {
    let text: Vec<String> = std::fs::read_to_string(SMOKE)
        .unwrap()
        .lines()
        .map(|l| match l.split(' ').next() {
            Some("synth") => format!("dir = {:?}", data.to_str().unwrap()),
            Some("max_steps") => format!("max_steps = {max_steps}"),
            Some("checkpoint_every") => "checkpoint_every = 10".into(),
            Some("keep_last") => "keep_last = 5".into(),
            _ => l.to_string(),
        })
        .collect();
    let path = root.join(format!("run-{max_steps}.toml"));
    std::fs::write(&path, text.join("\n")).unwrap();
    path
}

/// `semboost train` as rank `rank` of 2 (stderr captured).
fn rank(config: &Path, out: &Path, rank: u32, port: u16, extra: &[&str]) -> Child {
    Command::new(BIN)
        .args(["train", "--config", config.to_str().unwrap(), "--quiet"])
        .args(["--out", out.to_str().unwrap()])
        .args(["--nodes", "2", "--node-rank", &rank.to_string()])
        .args(["--coordinator", &format!("127.0.0.1:{port}")])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits for `child` until the deadline (then kills it and fails).
fn finish(mut child: Child, deadline: Instant) -> Output {
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "a rank did not finish in time; stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Runs ranks 0 and 1 to the end and checks both succeeded.
fn train_pair(config: &Path, outs: [&Path; 2], extra: &[&str]) {
    let port = free_port();
    let children = [0, 1].map(|r| rank(config, outs[r as usize], r, port, extra));
    let deadline = Instant::now() + RANK_DEADLINE;
    for child in children {
        ok(&finish(child, deadline));
    }
}

fn step_dir(run: &Path, step: u64) -> PathBuf {
    run.join("checkpoints").join(format!("step-{step:08}"))
}

/// Every parameter tensor's values, in the model's order.
fn weights(checkpoint: &Path) -> Vec<Vec<f32>> {
    struct Collect(Vec<Vec<f32>>);
    impl ModuleVisitor for Collect {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            self.0
                .push(param.val().into_data().try_into_vec::<f32>().unwrap());
        }
    }
    let loaded = LoadedModel::load(checkpoint, &Device::default()).unwrap();
    let mut visitor = Collect(Vec::new());
    loaded.model.visit(&mut visitor);
    visitor.0
}

/// ‖a − b‖ / ‖a‖ (0 for two zero tensors).
fn relative_difference(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
    let difference = norm(&mut a.iter().zip(b).map(|(x, y)| (*x - *y) as f64));
    let size = norm(&mut a.iter().map(|x| *x as f64));
    if size == 0.0 {
        difference
    } else {
        difference / size
    }
}

fn losses(run: &Path) -> Vec<f32> {
    std::fs::read_to_string(run.join("log.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["loss"]
                .as_f64()
                .unwrap() as f32
        })
        .collect()
}

#[test]
fn two_ranks_train_one_process_weights_and_resume_together() {
    let tmp = tempfile::tempdir().unwrap();
    let data = dataset(tmp.path());
    let config = config(tmp.path(), &data, 20);
    let single = tmp.path().join("single");
    ok(&Command::new(BIN)
        .args(["train", "--config", config.to_str().unwrap(), "--quiet"])
        .args(["--out", single.to_str().unwrap()])
        .output()
        .unwrap());
    let (rank0, rank1) = (tmp.path().join("rank0"), tmp.path().join("rank1"));
    train_pair(&config, [&rank0, &rank1], &[]);

    // Rank 0 alone writes: the log and the checkpoints.
    assert!(step_dir(&rank0, 20).is_dir() && step_dir(&rank0, 10).is_dir());
    assert!(!rank1.join("checkpoints").exists() && !rank1.join("log.jsonl").exists());
    let (one, two) = (
        weights(&step_dir(&single, 20)),
        weights(&step_dir(&rank0, 20)),
    );
    assert_eq!(one.len(), two.len());
    let difference = relative_difference(&one.concat(), &two.concat());
    assert!(
        difference < WEIGHTS_RTOL,
        "the two runs' weights differ by {difference} (‖a − b‖ / ‖a‖ over all weights)"
    );
    // A tensor whose gradients were not summed over the ranks would differ by ≫ 1e-3.
    for (index, (a, b)) in one.iter().zip(&two).enumerate() {
        let difference = relative_difference(a, b);
        assert!(
            difference < TENSOR_RTOL,
            "parameter tensor {index}: the two runs' weights differ by {difference}"
        );
    }
    for (step, (a, b)) in losses(&single).iter().zip(losses(&rank0)).enumerate() {
        assert!(
            (a - b).abs() <= 1e-6 * a.abs(),
            "step {}: {a} vs {b}",
            step + 1
        );
    }

    // Back to step 10 and --resume on both ranks: rank 1 gets rank 0's checkpoint over the
    // collective and the pair repeats steps 11–20 bit for bit.
    let uninterrupted = std::fs::read(step_dir(&rank0, 20).join("model.bpk")).unwrap();
    std::fs::remove_dir_all(step_dir(&rank0, 20)).unwrap();
    train_pair(&config, [&rank0, &rank1], &["--resume"]);
    let resumed = std::fs::read(step_dir(&rank0, 20).join("model.bpk")).unwrap();
    assert!(
        resumed == uninterrupted,
        "the resumed pair's step-20 weights differ"
    );
    assert_eq!(losses(&rank0).len(), 20);
    assert!(rank1.join(".checkpoint-from-rank-0/model.bpk").is_file());

    // `[train] devices = ["cpu", "cpu"]`: one command starts the second rank itself and
    // trains the pair's weights.
    let text = std::fs::read_to_string(&config).unwrap().replace(
        "max_steps = 20",
        "max_steps = 20\ndevices = [\"cpu\", \"cpu\"]",
    );
    let on_devices = tmp.path().join("devices.toml");
    std::fs::write(&on_devices, text).unwrap();
    let local = tmp.path().join("local");
    ok(&Command::new(BIN)
        .args(["train", "--config", on_devices.to_str().unwrap(), "--quiet"])
        .args(["--out", local.to_str().unwrap()])
        .output()
        .unwrap());
    // (Values, not bytes: a checkpoint file also holds the parameters' ids, drawn per process.)
    assert!(
        weights(&step_dir(&local, 20)) == weights(&step_dir(&rank0, 20)),
        "the devices run's weights differ from the pair's"
    );
    assert!(local.join(".rank-1").is_dir() && !local.join(".rank-1/checkpoints").exists());
}

#[test]
fn a_rank_that_dies_stops_the_other_with_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let data = dataset(tmp.path());
    let config = config(tmp.path(), &data, 100_000);
    let (rank0, rank1) = (tmp.path().join("rank0"), tmp.path().join("rank1"));
    let port = free_port();
    let timeout = DEAD_PEER_TIMEOUT_S.to_string();
    let extra = ["--collective-timeout", timeout.as_str()];
    let mut first = rank(&config, &rank0, 0, port, &extra);
    let mut second = rank(&config, &rank1, 1, port, &extra);
    // Let the pair train a few steps, then kill rank 1 as a crash would.
    let deadline = Instant::now() + RANK_DEADLINE;
    while std::fs::read_to_string(rank0.join("log.jsonl")).map_or(0, |t| t.lines().count()) < 3 {
        if first.try_wait().unwrap().is_some() {
            let out = first.wait_with_output().unwrap();
            panic!(
                "rank 0 stopped before training 3 steps: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        assert!(Instant::now() < deadline, "the pair never trained 3 steps");
        std::thread::sleep(Duration::from_millis(50));
    }
    second.kill().unwrap();
    let _ = second.wait();
    let killed = Instant::now();
    let out = finish(
        first,
        killed + Duration::from_secs(DEAD_PEER_TIMEOUT_S + 60),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "rank 0 went on alone: {stderr}");
    assert!(
        stderr.contains("data-parallel training, rank 0"),
        "rank 0's error should say what failed: {stderr}"
    );
    assert!(
        killed.elapsed() < Duration::from_secs(DEAD_PEER_TIMEOUT_S + 60),
        "rank 0 took {:?} to stop",
        killed.elapsed()
    );
}

#[test]
fn bad_data_parallel_flags_are_named() {
    let run = |args: &[&str]| {
        let out = Command::new(BIN)
            .args(["train", "--config", SMOKE, "--quiet"])
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let out = out.to_str().unwrap();
    let err = run(&[
        "--out",
        out,
        "--nodes",
        "2",
        "--node-rank",
        "2",
        "--coordinator",
        "127.0.0.1:29999",
    ]);
    assert!(err.contains("node rank"), "{err}");
    let err = run(&["--out", out, "--nodes", "2", "--coordinator", "127.0.0.1"]);
    assert!(err.contains("--coordinator"), "{err}");
    let err = run(&[
        "--out",
        out,
        "--nodes",
        "1",
        "--coordinator",
        "127.0.0.1:29999",
    ]);
    assert!(err.contains("`nodes`"), "{err}");
    let err = run(&[
        "--out",
        out,
        "--nodes",
        "2",
        "--coordinator",
        "127.0.0.1:29999",
        "--collective-timeout",
        "0",
    ]);
    assert!(err.contains("--collective-timeout"), "{err}");
}

/// `semboost coordinator` listens on loopback unless `--host` says otherwise (issue #39: it
/// listened on every interface).
#[test]
fn the_coordinator_listens_on_loopback_unless_told() {
    use std::net::{SocketAddr, TcpStream, UdpSocket};
    let port = free_port();
    let mut child = Command::new(BIN)
        .args(["coordinator", "--port", &port.to_string()])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + RANK_DEADLINE;
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < deadline, "the coordinator never listened");
        std::thread::sleep(Duration::from_millis(50));
    }
    // This machine's address on its default route, if it has one (no packet is sent).
    let other = UdpSocket::bind("0.0.0.0:0")
        .and_then(|s| s.connect("10.255.255.1:9").and_then(|()| s.local_addr()))
        .map(|a| a.ip())
        .ok()
        .filter(|ip| !ip.is_loopback() && !ip.is_unspecified());
    let reachable = other.map(|ip| {
        TcpStream::connect_timeout(&SocketAddr::new(ip, port), Duration::from_secs(2)).is_ok()
    });
    child.kill().unwrap();
    child.wait().unwrap();
    assert_ne!(reachable, Some(true), "reachable on {other:?}");
}
