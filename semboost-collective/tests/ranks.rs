//! Ranks as real processes on 127.0.0.1 (each test re-runs this test binary as its ranks, with
//! `RANK_ENV` set): two ranks sum their vectors exactly; a rank whose peer never comes or dies
//! stops with a timeout error instead of hanging.

use std::process::{Child, Command};
use std::time::{Duration, Instant};

use semboost_collective::{spawn_coordinator, CollectiveError, Group, GroupConfig};

const RANK_ENV: &str = "SEMBOOST_COLLECTIVE_TEST_RANK";
const COORDINATOR_ENV: &str = "SEMBOOST_COLLECTIVE_TEST_COORDINATOR";
/// How long the parent waits for its ranks before killing them and failing.
const CHILD_DEADLINE: Duration = Duration::from_secs(120);
const LEN: usize = 1000;

/// A free port below the ephemeral range (where client sockets could take it first).
fn free_port() -> u16 {
    semboost_collective::free_port_block(1).unwrap()
}

fn rank_config(timeout: Duration) -> (u32, GroupConfig) {
    let rank = std::env::var(RANK_ENV).unwrap().parse().unwrap();
    let config = GroupConfig {
        nodes: 2,
        rank,
        coordinator: std::env::var(COORDINATOR_ENV).unwrap(),
        node_host: "127.0.0.1".into(),
        // Picked by the rank itself right before it binds it: a port picked by the parent and
        // passed down could be handed out again (to a concurrent test's rank or coordinator)
        // before the child binds it.
        data_port: free_port(),
        timeout,
    };
    (rank, config)
}

/// Rank `r`'s vector: values whose sums are not all exactly representable, so the test sees
/// that both ranks get the same rounding.
fn input(rank: u32) -> Vec<f32> {
    (0..LEN)
        .map(|i| (i as f32 * 0.37 + rank as f32).sin() * (1.0 + rank as f32 * 1e-3))
        .collect()
}

/// Starts a coordinator on a free port and returns the port. A port found free can be taken
/// before the coordinator binds it (by a concurrent test's rank picking its data port on a
/// loaded machine): the coordinator then reports it taken, and another port is tried.
fn coordinator_port() -> u16 {
    const TRIES: usize = 5;
    for _ in 0..TRIES {
        let port = free_port();
        match spawn_coordinator(std::net::Ipv4Addr::LOCALHOST.into(), port) {
            Ok(_) => return port,
            Err(CollectiveError::CoordinatorPort { .. }) => continue,
            Err(e) => panic!("{e}"),
        }
    }
    panic!("no coordinator port in {TRIES} tries");
}

/// Starts a coordinator and one child process per entry of `ranks` running `test` as that rank.
fn launch(test: &str, ranks: &[u32]) -> Vec<Child> {
    let coordinator = coordinator_port();
    ranks
        .iter()
        .map(|rank| {
            Command::new(std::env::current_exe().unwrap())
                .args([test, "--exact", "--nocapture", "--test-threads=1"])
                .env(RANK_ENV, rank.to_string())
                .env(COORDINATOR_ENV, format!("127.0.0.1:{coordinator}"))
                .spawn()
                .unwrap()
        })
        .collect()
}

/// Waits for every child (killing all after the deadline) and returns whether each succeeded.
fn wait_all(children: Vec<Child>) -> Vec<bool> {
    let deadline = Instant::now() + CHILD_DEADLINE;
    children
        .into_iter()
        .map(|mut child| loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status.success();
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                panic!("a rank did not finish within {CHILD_DEADLINE:?}");
            }
            std::thread::sleep(Duration::from_millis(50));
        })
        .collect()
}

#[test]
fn two_ranks_sum_their_vectors_exactly() {
    if std::env::var(RANK_ENV).is_ok() {
        let (rank, config) = rank_config(Duration::from_secs(60));
        let group = Group::join(&config).unwrap();
        for round in 0..3 {
            let summed = group
                .all_reduce_sum(input(rank), &format!("round {round}"))
                .unwrap();
            let expected: Vec<f32> = input(0).iter().zip(input(1)).map(|(a, b)| a + b).collect();
            assert_eq!(summed, expected, "rank {rank}, round {round}");
        }
        // A vector shorter than the number of ranks (the ring pads it).
        let one = group
            .all_reduce_sum(vec![rank as f32 + 0.5], "short")
            .unwrap();
        assert_eq!(one, vec![2.0]);
        group.leave().unwrap();
        return;
    }
    let ok = wait_all(launch("two_ranks_sum_their_vectors_exactly", &[0, 1]));
    assert_eq!(ok, vec![true, true]);
}

#[test]
fn a_rank_whose_peer_never_comes_times_out() {
    if std::env::var(RANK_ENV).is_ok() {
        let (_, config) = rank_config(Duration::from_secs(3));
        let started = Instant::now();
        let err = Group::join(&config).unwrap_err();
        assert!(matches!(err, CollectiveError::Timeout { .. }), "{err}");
        assert!(started.elapsed() < Duration::from_secs(20));
        assert!(err.to_string().contains("join of 2 ranks"), "{err}");
        return;
    }
    let ok = wait_all(launch("a_rank_whose_peer_never_comes_times_out", &[0]));
    assert_eq!(ok, vec![true]);
}

#[test]
fn a_rank_whose_peer_died_stops_with_an_error() {
    if std::env::var(RANK_ENV).is_ok() {
        let (rank, config) = rank_config(Duration::from_secs(5));
        let group = Group::join(&config).unwrap();
        group.all_reduce_sum(input(rank), "round 0").unwrap();
        if rank == 1 {
            // Dies without leaving, as a killed process does.
            std::process::exit(0);
        }
        let started = Instant::now();
        let err = group.all_reduce_sum(input(rank), "round 1").unwrap_err();
        assert!(started.elapsed() < Duration::from_secs(30), "{err}");
        assert!(err.to_string().contains("round 1"), "{err}");
        eprintln!("rank 0 stopped with: {err}");
        return;
    }
    let ok = wait_all(launch(
        "a_rank_whose_peer_died_stops_with_an_error",
        &[0, 1],
    ));
    assert_eq!(ok, vec![true, true]);
}
