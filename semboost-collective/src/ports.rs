//! Picking ports for a group's coordinator and data services on one machine.
//!
//! A port handed out by `bind(…:0)` lies in the kernel's ephemeral range (Linux: 32768–60999),
//! where every outgoing connection also takes its local port: the coordinator at an ephemeral
//! port P and the data services at P + 1, P + 2 … were found taken by the ranks' own client
//! sockets on a loaded machine ("Failed to connect to data server", issue #39). The block is
//! drawn below that range instead, and every port of it is bound at once while it is checked.

use std::collections::hash_map::RandomState;
use std::hash::{BuildHasher, Hasher};
use std::net::TcpListener;

use crate::error::CollectiveError;

/// Lowest and highest first port of a block: registered ports below Linux's (and the IANA's
/// 49152–65535) ephemeral range.
const BLOCK_RANGE: std::ops::Range<u16> = 20_000..32_000;
/// Blocks tried before giving up.
const ATTEMPTS: usize = 200;

/// `count` consecutive ports, all free on every interface when this returns: the first for the
/// coordinator, the next ones for the ranks' data services.
pub fn free_port_block(count: u16) -> Result<u16, CollectiveError> {
    let span = BLOCK_RANGE.end - BLOCK_RANGE.start - count;
    for attempt in 0..ATTEMPTS {
        let mut hasher = RandomState::new().build_hasher();
        hasher.write_usize(attempt);
        hasher.write_u32(std::process::id());
        let first = BLOCK_RANGE.start + (hasher.finish() % u64::from(span)) as u16;
        let held: Result<Vec<TcpListener>, _> = (first..first + count)
            .map(|port| TcpListener::bind(("0.0.0.0", port)))
            .collect();
        if held.is_ok() {
            return Ok(first);
        }
    }
    Err(CollectiveError::Config {
        setting: "port",
        problem: format!(
            "no {count} consecutive free ports in {}..{} after {ATTEMPTS} tries",
            BLOCK_RANGE.start, BLOCK_RANGE.end
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_is_free_and_below_the_ephemeral_range() {
        let first = free_port_block(3).unwrap();
        assert!(BLOCK_RANGE.contains(&first));
        let held: Vec<_> = (first..first + 3)
            .map(|p| TcpListener::bind(("0.0.0.0", p)).unwrap())
            .collect();
        assert_eq!(held.len(), 3);
    }
}
