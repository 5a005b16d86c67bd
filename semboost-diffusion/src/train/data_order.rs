//! Epoch-wise shuffled data order with a resumable cursor (PyTorch's `DataLoader(shuffle=True,
//! drop_last=True)`, which MDM trains with): each epoch is a fresh permutation of the clip
//! indices, drawn from its own seeded stream so a checkpoint only needs (epoch, cursor).

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{DiffusionError, Result};

/// Where the run is in the data.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DataOrder {
    /// Seed of every epoch's permutation.
    pub seed: u64,
    /// Number of clips.
    pub len: usize,
    /// Current epoch (0-based).
    pub epoch: u64,
    /// Position in the current epoch's permutation.
    pub cursor: usize,
}

impl DataOrder {
    /// The start of epoch 0 over `len` clips.
    pub fn new(len: usize, seed: u64) -> Self {
        Self {
            seed,
            len,
            epoch: 0,
            cursor: 0,
        }
    }

    /// The permutation of epoch `epoch`.
    pub fn permutation(&self, epoch: u64) -> Vec<usize> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(epoch);
        let mut order: Vec<usize> = (0..self.len).collect();
        order.shuffle(&mut rng);
        order
    }

    /// The next `batch_size` clip indices; an incomplete tail starts the next epoch (drop_last).
    pub fn next_batch(&mut self, batch_size: usize) -> Result<Vec<usize>> {
        if batch_size == 0 || batch_size > self.len {
            return Err(DiffusionError::config(format!(
                "batch size {batch_size} must lie in 1..={} (the number of training clips)",
                self.len
            )));
        }
        if self.cursor + batch_size > self.len {
            self.epoch += 1;
            self.cursor = 0;
        }
        let batch = self.permutation(self.epoch)[self.cursor..self.cursor + batch_size].to_vec();
        self.cursor += batch_size;
        Ok(batch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epochs_are_permutations_and_drop_the_tail() {
        let mut order = DataOrder::new(10, 1);
        let seen: Vec<usize> = (0..3).flat_map(|_| order.next_batch(3).unwrap()).collect();
        assert_eq!(seen, order.permutation(0)[..9].to_vec());
        let mut sorted = order.permutation(0);
        sorted.sort();
        assert_eq!(sorted, (0..10).collect::<Vec<_>>());
        let next = order.next_batch(3).unwrap();
        assert_eq!(order.epoch, 1);
        assert_eq!(next, order.permutation(1)[..3].to_vec());
    }

    #[test]
    fn resuming_from_a_copy_continues_identically() {
        let mut a = DataOrder::new(7, 5);
        a.next_batch(2).unwrap();
        let mut b: DataOrder = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
        for _ in 0..10 {
            assert_eq!(a.next_batch(2).unwrap(), b.next_batch(2).unwrap());
        }
    }

    #[test]
    fn rejects_impossible_batches() {
        semboost_motion::assert_err!(DataOrder::new(3, 0).next_batch(4), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("batch size 4 must lie in 1..=3 (the number of tr"));
        semboost_motion::assert_err!(DataOrder::new(3, 0).next_batch(0), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("batch size 0 must lie in 1..=3 (the number of tr"));
    }
}
