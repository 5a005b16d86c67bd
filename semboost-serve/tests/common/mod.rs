//! Shared by the API tests: a server on 127.0.0.1 with a free port, a plain HTTP/1.1 client
//! over `TcpStream` (what a script would send), and a model the test holds back at will.

#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::ops::ControlFlow;
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use glam::Vec3;
use semboost_diffusion::pipeline::GeneratedMotion;
use semboost_diffusion::{DiffusionError, SampleProgress, SamplerConfig};
use semboost_motion::features::Features;
use semboost_motion::skeleton::JOINTS;
use semboost_serve::{AppState, MotionModel, NamedModel};
use serde_json::Value;

/// Starts a server on its own runtime thread; it serves until the test process ends.
pub fn start(models: Vec<NamedModel>) -> SocketAddr {
    start_with(models, semboost_serve::limits::ConnectionLimits::default())
}

/// [`start`] with other connection limits (short timeouts, a small cap).
pub fn start_with(
    models: Vec<NamedModel>,
    limits: semboost_serve::limits::ConnectionLimits,
) -> SocketAddr {
    let state = AppState::new(models)
        .unwrap()
        .with_connection_limits(limits);
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.set_nonblocking(true).unwrap();
    let addr = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async move {
            let listener = tokio::net::TcpListener::from_std(listener).unwrap();
            semboost_serve::serve(listener, state, std::future::pending())
                .await
                .unwrap();
        });
    });
    addr
}

/// An answer: status, `Content-Type`, body.
pub struct Answer {
    pub status: u16,
    pub content_type: String,
    pub body: Vec<u8>,
}

impl Answer {
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&self.body)))
    }
}

/// Sends one request (`Connection: close`) and reads the whole answer.
pub fn call(addr: SocketAddr, method: &str, path: &str, body: Option<&str>) -> Answer {
    let mut stream = send(addr, method, path, body);
    let mut raw = Vec::new();
    stream.read_to_end(&mut raw).unwrap();
    parse(&raw)
}

/// Sends a request and returns the open stream without reading (a client that may leave).
pub fn send(addr: SocketAddr, method: &str, path: &str, body: Option<&str>) -> TcpStream {
    let mut stream = TcpStream::connect(addr).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(120)))
        .unwrap();
    let body = body.unwrap_or("");
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).unwrap();
    stream.write_all(body.as_bytes()).unwrap();
    stream
}

fn parse(raw: &[u8]) -> Answer {
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("an HTTP head");
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    let header = |name: &str| {
        head.lines()
            .find_map(|l| {
                let (k, v) = l.split_once(':')?;
                k.eq_ignore_ascii_case(name).then(|| v.trim().to_string())
            })
            .unwrap_or_default()
    };
    assert_ne!(
        header("transfer-encoding"),
        "chunked",
        "the test client reads only sized bodies"
    );
    Answer {
        status,
        content_type: header("content-type"),
        body: raw[split + 4..].to_vec(),
    }
}

/// POSTs a generation request and returns the job id (asserting 202).
pub fn submit(addr: SocketAddr, body: &str) -> u64 {
    let answer = call(addr, "POST", "/api/generate", Some(body));
    assert_eq!(
        answer.status,
        202,
        "{}",
        String::from_utf8_lossy(&answer.body)
    );
    answer.json()["id"].as_u64().unwrap()
}

/// Long-polls a job until it is done or failed.
pub fn wait_finished(addr: SocketAddr, id: u64) -> Value {
    let mut since = u64::MAX;
    for _ in 0..10_000 {
        let status = call(
            addr,
            "GET",
            &format!("/api/jobs/{id}?wait=10&since={since}"),
            None,
        )
        .json();
        if status["state"] == "done" || status["state"] == "failed" {
            return status;
        }
        since = status["version"].as_u64().unwrap();
    }
    panic!("job {id} never finished");
}

/// A model that reports steps, then waits until the test opens its gate.
#[derive(Clone, Default)]
pub struct Gate(Arc<(Mutex<bool>, Condvar)>);

impl Gate {
    pub fn open(&self) {
        *self.0 .0.lock().unwrap() = true;
        self.0 .1.notify_all();
    }

    fn pass(&self) {
        let (open, changed) = &*self.0;
        let mut open = open.lock().unwrap();
        while !*open {
            open = changed.wait(open).unwrap();
        }
    }
}

pub struct GatedModel {
    pub gate: Gate,
}

impl MotionModel for GatedModel {
    fn max_frames(&self) -> usize {
        120
    }

    fn diffusion_steps(&self) -> usize {
        1000
    }

    fn describe(&self) -> String {
        "a test model that stands still".into()
    }

    fn generate(
        &self,
        texts: &[&str],
        frames: usize,
        _sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Vec<GeneratedMotion>, DiffusionError> {
        let _ = progress(SampleProgress {
            done: 1,
            total: 2,
            timestep: 999,
        });
        self.gate.pass();
        let _ = progress(SampleProgress {
            done: 2,
            total: 2,
            timestep: 0,
        });
        let pose: [Vec3; JOINTS] = std::array::from_fn(|j| Vec3::new(0.0, j as f32 * 0.05, 0.0));
        Ok(texts
            .iter()
            .map(|t| GeneratedMotion {
                text: t.to_string(),
                features: Features::zeros(frames, 263),
                joints: vec![pose; frames],
            })
            .collect())
    }
}
