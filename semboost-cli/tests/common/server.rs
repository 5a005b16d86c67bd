//! A `semboost serve` child on a free loopback port, for the tests that talk to it as a user's
//! script would: plain HTTP/1.1 over `TcpStream`, one request per connection.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_semboost");

/// The server; killed when dropped.
pub struct Server {
    child: Child,
    pub addr: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Server {
    /// `semboost serve --port 0 ARGS`, the shipped model unpacked under `cache` (the user's
    /// cache when `None`); returns once it printed its URL.
    pub fn start(args: &[&str], cache: Option<&Path>) -> Self {
        let mut command = Command::new(BIN);
        command
            .args(["serve", "--port", "0"])
            .args(args)
            .env_remove("SEMBOOST_MODEL_DIR")
            .stdout(Stdio::piped())
            .stderr(Stdio::null());
        if let Some(cache) = cache {
            command.env("XDG_CACHE_HOME", cache);
        }
        let mut child = command.spawn().expect("run semboost serve");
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
        Self { child, addr }
    }

    /// One request with a JSON body (empty for none); the whole raw answer.
    pub fn request(&self, method: &str, path: &str, body: &str) -> Vec<u8> {
        let mut stream = TcpStream::connect(&self.addr).unwrap();
        write!(
            stream,
            "{method} {path} HTTP/1.1\r\nHost: {}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            self.addr,
            body.len()
        )
        .unwrap();
        let mut raw = Vec::new();
        stream.read_to_end(&mut raw).unwrap();
        raw
    }

    /// `GET path`, the raw answer as text.
    pub fn get(&self, path: &str) -> String {
        String::from_utf8_lossy(&self.request("GET", path, "")).into_owned()
    }

    /// The body of a 2xx answer (a panic naming the request otherwise).
    pub fn body(&self, method: &str, path: &str, body: &str) -> Vec<u8> {
        let raw = self.request(method, path, body);
        let split = raw
            .windows(4)
            .position(|w| w == b"\r\n\r\n")
            .expect("an HTTP answer");
        let head = String::from_utf8_lossy(&raw[..split]).to_string();
        assert!(head.starts_with("HTTP/1.1 20"), "{method} {path}: {head}");
        raw[split + 4..].to_vec()
    }
}
