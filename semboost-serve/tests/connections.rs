//! The connection layer (issue #39): a client that sends nothing, holds its body back or idles
//! is disconnected after the timeouts, connections beyond the cap get a `503` at once, and the
//! server goes on serving once the idle ones are gone. Short limits keep the test quick.

mod common;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use common::{call, start_with, Gate, GatedModel};
use semboost_serve::limits::ConnectionLimits;
use semboost_serve::NamedModel;

const LIMITS: ConnectionLimits = ConnectionLimits {
    header_read_timeout: Duration::from_secs(1),
    body_read_timeout: Duration::from_secs(1),
    max_connections: 4,
};

fn server() -> SocketAddr {
    let gate = Gate::default();
    gate.open();
    start_with(vec![NamedModel::new("m", GatedModel { gate })], LIMITS)
}

/// Everything the server sends until it closes the connection, and how long that took.
fn read_until_closed(stream: &mut TcpStream) -> (String, Duration) {
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let started = Instant::now();
    let mut got = Vec::new();
    let _ = stream.read_to_end(&mut got);
    (
        String::from_utf8_lossy(&got).into_owned(),
        started.elapsed(),
    )
}

#[test]
fn a_client_that_sends_nothing_is_disconnected() {
    let addr = server();
    let mut idle = TcpStream::connect(addr).unwrap();
    let (got, took) = read_until_closed(&mut idle);
    assert!(took < Duration::from_secs(10), "held for {took:?}");
    assert!(!got.contains("200 OK"), "{got}");
}

#[test]
fn headers_trickled_byte_by_byte_do_not_hold_the_connection() {
    let addr = server();
    let mut slow = TcpStream::connect(addr).unwrap();
    slow.write_all(b"GET /api/models HTTP/1.1\r\nHost: x\r\n")
        .unwrap();
    let started = Instant::now();
    // One more header byte every 300 ms: never a complete head.
    let closed = (0..40).any(|_| {
        std::thread::sleep(Duration::from_millis(300));
        slow.write_all(b"X").is_err()
    });
    assert!(closed, "still open after {:?}", started.elapsed());
}

#[test]
fn a_body_that_never_arrives_is_a_408() {
    let addr = server();
    let mut stream = TcpStream::connect(addr).unwrap();
    stream
        .write_all(
            b"POST /api/generate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
              Content-Length: 40\r\n\r\n{\"text\":",
        )
        .unwrap();
    let (got, took) = read_until_closed(&mut stream);
    assert!(got.starts_with("HTTP/1.1 408"), "{got}");
    assert!(got.contains("did not arrive within"), "{got}");
    assert!(took < Duration::from_secs(10), "{took:?}");
}

#[test]
fn connections_beyond_the_cap_get_a_503_and_the_server_recovers() {
    let addr = server();
    let held: Vec<TcpStream> = (0..LIMITS.max_connections)
        .map(|_| TcpStream::connect(addr).unwrap())
        .collect();
    // Let the server accept the held ones before the next arrives.
    std::thread::sleep(Duration::from_millis(200));
    let mut extra = TcpStream::connect(addr).unwrap();
    let (got, took) = read_until_closed(&mut extra);
    assert!(got.starts_with("HTTP/1.1 503"), "{got}");
    assert!(got.contains("too many open connections"), "{got}");
    assert!(took < Duration::from_secs(1), "the refusal waited {took:?}");
    // The idle ones time out; then the server answers again.
    drop(held);
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let answer = call(addr, "GET", "/api/models", None);
        if answer.status == 200 {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "still refused: {}",
            answer.status
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn an_idle_keep_alive_connection_is_closed_after_its_answer() {
    let addr = server();
    let mut stream = TcpStream::connect(addr).unwrap();
    stream
        .write_all(b"GET /api/models HTTP/1.1\r\nHost: x\r\n\r\n")
        .unwrap();
    // The answer arrives, then the connection idles until the server closes it.
    let (got, took) = read_until_closed(&mut stream);
    assert!(got.starts_with("HTTP/1.1 200"), "{got}");
    assert!(took < Duration::from_secs(10), "idle for {took:?}");
}
