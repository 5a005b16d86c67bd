//! The coordinator facing a misbehaving peer (issue #39): a second response socket that sends
//! the same `Init` (the session's answers can go to one socket only) used to panic a handler
//! task (`unwrap` on a receiver already taken); it is now an error for that socket, and the
//! coordinator keeps serving.

use std::str::FromStr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use burn_communication::websocket::WsClient;
use burn_communication::{Address, CommunicationChannel, Message, ProtocolClient};
use semboost_collective::{free_port_block, spawn_coordinator, CollectiveError};
use serde::Serialize;

/// burn-collective 0.21's `SessionId` (src/global/shared.rs), as it travels.
#[derive(Serialize)]
struct SessionId {
    id: u64,
}

/// burn-collective 0.21's `CollectiveMessage`, first variant (the order fixes its encoding).
#[derive(Serialize)]
enum CollectiveMessage {
    Init(SessionId),
}

fn coordinator() -> u16 {
    for _ in 0..5 {
        let port = free_port_block(1).unwrap();
        match spawn_coordinator(std::net::Ipv4Addr::LOCALHOST.into(), port) {
            Ok(_) => return port,
            Err(CollectiveError::CoordinatorPort { .. }) => continue,
            Err(e) => panic!("{e}"),
        }
    }
    panic!("no coordinator port");
}

#[test]
fn a_repeated_init_is_refused_without_a_panic() {
    let panics = Arc::new(AtomicUsize::new(0));
    let seen = Arc::clone(&panics);
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        seen.fetch_add(1, Ordering::SeqCst);
        default(info);
    }));
    let port = coordinator();
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        let address = Address::from_str(&format!("ws://127.0.0.1:{port}")).unwrap();
        let init = rmp_serde::to_vec(&CollectiveMessage::Init(SessionId { id: 7 })).unwrap();
        let mut first = WsClient::connect(address.clone(), "response")
            .await
            .unwrap();
        first.send(Message::new(init.clone().into())).await.unwrap();
        tokio::time::sleep(Duration::from_millis(200)).await;
        let mut second = WsClient::connect(address.clone(), "response")
            .await
            .unwrap();
        second.send(Message::new(init.into())).await.unwrap();
        // The coordinator ends the second socket: it answers nothing on it.
        let answer = tokio::time::timeout(Duration::from_secs(10), second.recv()).await;
        assert!(
            matches!(answer, Ok(Ok(None)) | Ok(Err(_))),
            "the second socket stayed open"
        );
        // And it still serves: a new connection is accepted.
        assert!(WsClient::connect(address, "request").await.is_some());
    });
    assert_eq!(panics.load(Ordering::SeqCst), 0, "a handler panicked");
}
