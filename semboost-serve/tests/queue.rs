//! Queueing, refusals and disconnects, with a model the test holds back (no sampling cost).

mod common;

use std::net::SocketAddr;
use std::time::Duration;

use common::{call, send, start, submit, wait_finished, Gate, GatedModel};
use semboost_serve::limits::{MAX_QUEUE, MAX_SEGMENTS, MAX_TEXT_CHARS};
use semboost_serve::NamedModel;
use serde_json::Value;

fn gated(name: &str, gate: &Gate) -> NamedModel {
    NamedModel::new(name, GatedModel { gate: gate.clone() })
}

/// Polls until the job's status passes `test`.
fn wait_until(addr: SocketAddr, id: u64, test: impl Fn(&Value) -> bool) -> Value {
    for _ in 0..500 {
        let status = call(addr, "GET", &format!("/api/jobs/{id}"), None).json();
        if test(&status) {
            return status;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("job {id} never got there");
}

#[test]
fn a_second_request_waits_its_turn_and_a_disconnect_loses_nothing() {
    let gate = Gate::default();
    let addr = start(vec![gated("held", &gate)]);
    let first = submit(addr, r#"{"text": "a person walks", "frames": 10}"#);
    // The gated model reports its first step, then waits.
    let running = wait_until(addr, first, |s| s["steps_done"] == 1);
    assert_eq!(running["state"], "running");
    let second = submit(addr, r#"{"text": "a person waves", "frames": 10}"#);
    let queued = call(addr, "GET", &format!("/api/jobs/{second}"), None).json();
    assert_eq!(queued["state"], "queued");
    assert_eq!(queued["position"], 1);
    // A client that asks for a job and a long poll, then leaves before any answer.
    let leaving = send(
        addr,
        "POST",
        "/api/generate",
        Some(r#"{"text": "a person hops", "frames": 10}"#),
    );
    let third = second + 1;
    wait_until(addr, third, |s| s["state"] == "queued");
    drop(leaving);
    drop(send(
        addr,
        "GET",
        &format!("/api/jobs/{second}?wait=30&since=0"),
        None,
    ));
    // The server answers while the model is busy.
    assert_eq!(call(addr, "GET", "/api/models", None).status, 200);

    gate.open();
    for (id, text) in [
        (first, "a person walks"),
        (second, "a person waves"),
        (third, "a person hops"),
    ] {
        let done = wait_finished(addr, id);
        assert_eq!(done["state"], "done", "{done}");
        assert_eq!(done["text"], text);
        let joints = call(addr, "GET", &format!("/api/jobs/{id}/0/joints.json"), None);
        assert_eq!(joints.status, 200);
    }
}

#[test]
fn models_queue_separately() {
    let (held, free) = (Gate::default(), Gate::default());
    free.open();
    let addr = start(vec![gated("held", &held), gated("free", &free)]);
    let blocked = submit(
        addr,
        r#"{"text": "walk", "checkpoint": "held", "frames": 5}"#,
    );
    let other = submit(
        addr,
        r#"{"text": "walk", "checkpoint": "free", "frames": 5}"#,
    );
    assert_eq!(wait_finished(addr, other)["state"], "done");
    // Still held back: the other model did not wait for it.
    wait_until(addr, blocked, |s| s["state"] == "running");
    held.open();
    assert_eq!(wait_finished(addr, blocked)["state"], "done");
}

#[test]
fn a_full_queue_is_refused_with_503() {
    let gate = Gate::default();
    let addr = start(vec![gated("held", &gate)]);
    for _ in 0..MAX_QUEUE {
        submit(addr, r#"{"text": "walk", "frames": 5}"#);
    }
    let refused = call(
        addr,
        "POST",
        "/api/generate",
        Some(r#"{"text": "walk", "frames": 5}"#),
    );
    assert_eq!(refused.status, 503);
    assert!(refused.json()["error"].as_str().unwrap().contains("full"));
    gate.open();
    assert_eq!(wait_finished(addr, MAX_QUEUE as u64)["state"], "done");
    submit(addr, r#"{"text": "walk", "frames": 5}"#);
}

#[test]
fn bad_requests_get_a_4xx_naming_the_field_and_the_server_keeps_serving() {
    let gate = Gate::default();
    gate.open();
    let addr = start(vec![gated("demo", &gate)]);
    let long = format!(r#"{{"text": "{}"}}"#, "a".repeat(MAX_TEXT_CHARS + 1));
    let story = format!(
        r#"{{"text": "{}"}}"#,
        vec!["walk."; MAX_SEGMENTS + 1].join("|")
    );
    let cases: [(&str, &str, Option<&str>); 10] = [
        (r#"{"text": ""}"#, "text", Some("empty")),
        (&long, "text", Some("characters")),
        (&story, "text", Some("segments")),
        (
            r#"{"text": "walk", "frames": 0}"#,
            "frames",
            Some("1..=120"),
        ),
        (
            r#"{"text": "walk", "frames": 121}"#,
            "frames",
            Some("1..=120"),
        ),
        (
            r#"{"text": "walk", "seconds": 60}"#,
            "seconds",
            Some("1..=120"),
        ),
        (
            r#"{"text": "walk", "checkpoint": "nope"}"#,
            "checkpoint",
            Some("unknown checkpoint"),
        ),
        (r#"{"text": "walk""#, "body", Some("malformed JSON")),
        (r#"{"txet": "walk"}"#, "body", Some("unknown field")),
        (
            r#"{"text": "walk", "samples": 99}"#,
            "samples",
            Some("1..=4"),
        ),
    ];
    for (body, field, words) in cases {
        let answer = call(addr, "POST", "/api/generate", Some(body));
        assert_eq!(answer.status, 400, "{body}");
        let json = answer.json();
        assert_eq!(json["field"], field, "{body}: {json}");
        if let Some(words) = words {
            assert!(
                json["error"].as_str().unwrap().contains(words),
                "{body}: {json}"
            );
        }
        assert_eq!(call(addr, "GET", "/api/models", None).status, 200);
    }
    for (path, status) in [
        ("/api/jobs/999", 404),
        ("/api/jobs/abc", 404),
        ("/api/jobs/1?wait=100", 400),
        ("/api/jobs/1?wait=1&until=later", 400),
        ("/api/nothing", 404),
    ] {
        let answer = call(addr, "GET", path, None);
        assert_eq!(answer.status, status, "{path}");
        assert!(answer.json()["error"].is_string(), "{path}");
    }
    let too_big = "x".repeat(semboost_serve::limits::MAX_BODY_BYTES + 1);
    assert_eq!(
        call(addr, "POST", "/api/generate", Some(&too_big)).status,
        413
    );
    // And a good request still works afterwards.
    let id = submit(addr, r#"{"text": "walk", "frames": 5}"#);
    assert_eq!(wait_finished(addr, id)["state"], "done");
    let missing = call(addr, "GET", &format!("/api/jobs/{id}/7/joints.npy"), None);
    assert_eq!(missing.status, 404);
    let unknown = call(addr, "GET", &format!("/api/jobs/{id}/0/motion.obj"), None);
    assert_eq!(unknown.status, 404);
}

#[test]
fn an_unfinished_job_has_no_files_yet() {
    let gate = Gate::default();
    let addr = start(vec![gated("held", &gate)]);
    let id = submit(addr, r#"{"text": "walk", "frames": 5}"#);
    let early = call(addr, "GET", &format!("/api/jobs/{id}/0/joints.npy"), None);
    assert_eq!(early.status, 409);
    gate.open();
    wait_finished(addr, id);
}
