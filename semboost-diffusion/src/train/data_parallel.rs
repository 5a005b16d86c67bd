//! Data-parallel training (issue #21): several processes (ranks), on one machine or many, train
//! one model on one global batch. Every rank draws the whole batch and its noise from the same
//! seeded stream, computes the loss and gradients of its own rows only ([`shard_rows`]), and the
//! ranks sum their partial gradients ([`AllReduce`], burn's collective in `semboost-collective`),
//! so every rank applies the same update and the weights stay equal on all of them.
//!
//! Why it matches one process exactly up to round-off: the batch loss is a mean over clips, each
//! clip's loss is independent of the others', so the global gradient is the sum of the ranks'
//! partial sums (each divided by the *global* batch size) — the same arithmetic as the
//! batch-parallel step of [`crate::train::parallel`], with ranks in place of threads. This is
//! PyTorch DDP's contract (equal gradients on all ranks, then the same optimiser step).
//!
//! The gradients travel as one flat `f32` vector in the model's parameter order, with one
//! presence flag per parameter (a parameter that got no gradient is left out of the update, as
//! in one process, instead of being updated with a zero) and the loss at the end.

use std::ops::Range;
use std::path::Path;

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};

use crate::error::{DiffusionError, Result};

/// An error of an [`AllReduce`] implementation.
pub type AllReduceError = Box<dyn std::error::Error + Send + Sync>;

/// A group of ranks that can sum a vector over all of them.
pub trait AllReduce: Send + Sync {
    /// Ranks in the group.
    fn ranks(&self) -> usize;

    /// This process's rank, `0..ranks()`.
    fn rank(&self) -> usize;

    /// The element-wise sum of every rank's `values` (same length on all), returned on every
    /// rank. `operation` names the call in errors, e.g. "gradient all-reduce of step 7".
    fn all_reduce_sum(
        &self,
        values: Vec<f32>,
        operation: &str,
    ) -> std::result::Result<Vec<f32>, AllReduceError>;
}

/// Rank `rank`'s rows of a batch of `clips`: contiguous, near-equal, in rank order.
pub fn shard_rows(clips: usize, rank: usize, ranks: usize) -> Range<usize> {
    let ranks = ranks.max(1);
    rank * clips / ranks..(rank + 1) * clips / ranks
}

/// Sums `loss` and `grads` (this rank's partial sums) over all ranks.
pub(crate) fn sum_over_ranks<M: Module>(
    model: &M,
    loss: f32,
    grads: GradientsParams,
    group: &dyn AllReduce,
    step: u64,
) -> Result<(f32, GradientsParams)> {
    let mut flat = Flatten {
        grads: &grads,
        values: Vec::new(),
        presence: Vec::new(),
    };
    model.visit(&mut flat);
    let (mut values, presence) = (flat.values, flat.presence);
    let params = presence.len();
    values.extend(presence);
    values.push(loss);
    let operation = format!("gradient all-reduce of step {}", step + 1);
    let summed = reduce_checked(group, values, &operation)?;
    let loss = summed[summed.len() - 1];
    let presence_start = summed.len() - 1 - params;
    let mut rebuild = Rebuild {
        values: &summed[..presence_start],
        presence: &summed[presence_start..summed.len() - 1],
        offset: 0,
        index: 0,
        grads: GradientsParams::new(),
    };
    model.visit(&mut rebuild);
    Ok((loss, rebuild.grads))
}

/// [`AllReduce::all_reduce_sum`] whose answer must have the length that was sent.
fn reduce_checked(group: &dyn AllReduce, values: Vec<f32>, operation: &str) -> Result<Vec<f32>> {
    let rank = group.rank();
    let sent = values.len();
    let summed = group
        .all_reduce_sum(values, operation)
        .map_err(|cause| DiffusionError::DataParallel { rank, cause })?;
    if summed.len() != sent {
        return Err(DiffusionError::DataParallel {
            rank,
            cause: format!(
                "{operation}: sent {sent} values, got {} back (do all ranks train the same model?)",
                summed.len()
            )
            .into(),
        });
    }
    Ok(summed)
}

/// Checks before the first step that the group is what this rank expects: every rank number
/// taken once, every rank at the same step with the same weights (a rank that resumed from
/// another checkpoint, or was started with another config or seed, would silently diverge).
pub fn check_group<M: Module>(model: &M, group: &dyn AllReduce, step: u64) -> Result<()> {
    let ranks = group.ranks();
    let rank = group.rank();
    let fail = |message: String| DiffusionError::DataParallel {
        rank,
        cause: message.into(),
    };
    if rank >= ranks {
        return Err(fail(format!("rank {rank} of a group of {ranks}")));
    }
    let mut values = vec![0.0f32; ranks];
    values[rank] = 1.0;
    let fingerprint = weight_fingerprint(model);
    values.extend([step as f32, fingerprint]);
    let summed = reduce_checked(group, values, "start-up check")?;
    if let Some((r, count)) = summed[..ranks].iter().enumerate().find(|(_, c)| **c != 1.0) {
        return Err(fail(format!(
            "rank {r} was claimed by {count} processes; give each process its own --node-rank 0..{}",
            ranks - 1
        )));
    }
    let steps = summed[ranks] / ranks as f32;
    if steps != step as f32 {
        return Err(fail(format!(
            "this rank starts at step {step} but the ranks' mean is {steps}: every rank must resume from the same checkpoint"
        )));
    }
    let mean_fingerprint = summed[ranks + 1] / ranks as f32;
    if (mean_fingerprint - fingerprint).abs() > 1e-5 * fingerprint.abs().max(1.0) {
        return Err(fail(format!(
            "this rank's weights (fingerprint {fingerprint}) differ from the group's (mean {mean_fingerprint}): start every rank with the same config, seed and checkpoint"
        )));
    }
    Ok(())
}

/// Σ over parameters of Σ |w| · (1 + parameter index mod 7): a cheap number that differs when
/// weights or their order differ.
fn weight_fingerprint<M: Module>(model: &M) -> f32 {
    struct Fingerprint {
        total: f64,
        index: usize,
    }
    impl ModuleVisitor for Fingerprint {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            let sum = param.val().abs().sum().into_scalar::<f32>() as f64;
            self.total += sum * (1 + self.index % 7) as f64;
            self.index += 1;
        }
    }
    let mut visitor = Fingerprint {
        total: 0.0,
        index: 0,
    };
    model.visit(&mut visitor);
    visitor.total as f32
}

/// Appends every trainable parameter's gradient (zeros when it has none) and its presence flag.
struct Flatten<'a> {
    grads: &'a GradientsParams,
    values: Vec<f32>,
    presence: Vec<f32>,
}

impl ModuleVisitor for Flatten<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if !param.is_require_grad() {
            return;
        }
        match self.grads.get::<D>(param.id) {
            Some(grad) => {
                let data = grad.into_data().convert::<f32>();
                self.values
                    .extend_from_slice(data.as_slice::<f32>().expect("f32 data"));
                self.presence.push(1.0);
            }
            None => {
                let len: usize = param.val().dims().iter().product();
                self.values.resize(self.values.len() + len, 0.0);
                self.presence.push(0.0);
            }
        }
    }
}

/// Registers the summed gradient of every parameter some rank had a gradient for.
struct Rebuild<'a> {
    values: &'a [f32],
    presence: &'a [f32],
    offset: usize,
    index: usize,
    grads: GradientsParams,
}

impl ModuleVisitor for Rebuild<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if !param.is_require_grad() {
            return;
        }
        let dims = param.val().dims();
        let len: usize = dims.iter().product();
        let slice = &self.values[self.offset..self.offset + len];
        if self.presence[self.index] > 0.0 {
            let device: Device = param.val().device().inner();
            let data = TensorData::new(slice.to_vec(), dims);
            self.grads
                .register(param.id, Tensor::<D>::from_data(data, &device));
        }
        self.offset += len;
        self.index += 1;
    }
}

/// Largest checkpoint directory [`share_checkpoint`] sends (a limit stated before sending).
pub const MAX_SHARED_CHECKPOINT_BYTES: u64 = 4 << 30;

/// Bytes per `f32` in [`share_checkpoint`]: three bytes are an integer < 2²⁴, which an `f32`
/// holds exactly, so a sum with the other ranks' zeros gives them back bit for bit.
const BYTES_PER_VALUE: usize = 3;

/// Values per all-reduce call when sharing a checkpoint (bounds the buffers: 24 MiB of bytes).
const SHARE_CHUNK_VALUES: usize = 8 << 20;

/// Sends the files of rank 0's checkpoint directory `dir` to every rank, so that `--resume`
/// works on machines that do not share rank 0's disk. Rank 0 passes `Some(dir)` (or `None` when
/// it has no checkpoint); every other rank writes the files into `into` (created, replaced).
/// Returns, on every rank, whether a checkpoint was shared. Only regular files at the top of
/// `dir` are sent, as [`crate::checkpoint::save_checkpoint`] writes them.
pub fn share_checkpoint(group: &dyn AllReduce, dir: Option<&Path>, into: &Path) -> Result<bool> {
    let rank = group.rank();
    let packed = match (rank, dir) {
        (0, Some(dir)) => pack_dir(dir)?,
        _ => Vec::new(),
    };
    let len = all_reduce_u64(group, packed.len() as u64, "checkpoint size")?;
    if len == 0 {
        return Ok(false);
    }
    if len > MAX_SHARED_CHECKPOINT_BYTES {
        return Err(DiffusionError::DataParallel {
            rank,
            cause: format!(
                "rank 0's checkpoint is {len} bytes; at most {MAX_SHARED_CHECKPOINT_BYTES} are shared"
            )
            .into(),
        });
    }
    let mut bytes = Vec::with_capacity(len as usize);
    let values = (len as usize).div_ceil(BYTES_PER_VALUE);
    for start in (0..values).step_by(SHARE_CHUNK_VALUES) {
        let end = (start + SHARE_CHUNK_VALUES).min(values);
        let chunk = if rank == 0 {
            bytes_to_values(&packed, start, end)
        } else {
            vec![0.0; end - start]
        };
        let summed = reduce_checked(group, chunk, "checkpoint transfer")?;
        values_to_bytes(&summed, &mut bytes);
    }
    bytes.truncate(len as usize);
    if rank != 0 {
        unpack_dir(&bytes, into)?;
    }
    Ok(true)
}

/// Sums a `u64` over the ranks, in four exact 16-bit pieces.
fn all_reduce_u64(group: &dyn AllReduce, value: u64, operation: &str) -> Result<u64> {
    let pieces: Vec<f32> = (0..4)
        .map(|i| ((value >> (16 * i)) & 0xffff) as f32)
        .collect();
    let summed = reduce_checked(group, pieces, operation)?;
    Ok(summed
        .iter()
        .enumerate()
        .map(|(i, piece)| (*piece as u64) << (16 * i))
        .sum())
}

/// Values `start..end` of `bytes` read three at a time (little end first, zero padded).
fn bytes_to_values(bytes: &[u8], start: usize, end: usize) -> Vec<f32> {
    (start..end)
        .map(|v| {
            (0..BYTES_PER_VALUE).fold(0u32, |acc, k| {
                let byte = bytes.get(v * BYTES_PER_VALUE + k).copied().unwrap_or(0);
                acc | (byte as u32) << (8 * k)
            }) as f32
        })
        .collect()
}

fn values_to_bytes(values: &[f32], out: &mut Vec<u8>) {
    for value in values {
        let bits = *value as u32;
        out.extend((0..BYTES_PER_VALUE).map(|k| (bits >> (8 * k)) as u8));
    }
}

/// The regular files at the top of `dir`: per file, name length (u32 LE), name, data length
/// (u64 LE), data; sorted by name.
fn pack_dir(dir: &Path) -> Result<Vec<u8>> {
    let io = |e: std::io::Error| DiffusionError::checkpoint(dir, e);
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|entry| entry.ok())
        .filter(|entry| entry.file_type().is_ok_and(|t| t.is_file()))
        .map(|entry| entry.file_name())
        .collect();
    names.sort();
    let mut packed = Vec::new();
    for name in names {
        let path = dir.join(&name);
        let data = std::fs::read(&path).map_err(|e| DiffusionError::checkpoint(&path, e))?;
        let name = name.to_string_lossy().into_owned();
        packed.extend((name.len() as u32).to_le_bytes());
        packed.extend(name.as_bytes());
        packed.extend((data.len() as u64).to_le_bytes());
        packed.extend(data);
    }
    Ok(packed)
}

/// Writes the files of [`pack_dir`]'s output into `dir` (replacing it), refusing names that
/// are not plain file names.
fn unpack_dir(mut packed: &[u8], dir: &Path) -> Result<()> {
    let corrupt =
        |what: &str| DiffusionError::checkpoint(dir, format!("shared checkpoint: {what}"));
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| DiffusionError::checkpoint(dir, e))?;
    }
    std::fs::create_dir_all(dir).map_err(|e| DiffusionError::checkpoint(dir, e))?;
    while !packed.is_empty() {
        let (name_len, rest) = take_le::<4>(packed).ok_or_else(|| corrupt("truncated name"))?;
        let name_len = u32::from_le_bytes(name_len) as usize;
        let name = rest
            .get(..name_len)
            .ok_or_else(|| corrupt("truncated name"))?;
        let name = std::str::from_utf8(name).map_err(|_| corrupt("a name is not UTF-8"))?;
        if name.is_empty() || name.contains(['/', '\\']) || name == "." || name == ".." {
            return Err(corrupt("a name is not a plain file name"));
        }
        let (data_len, rest) =
            take_le::<8>(&rest[name_len..]).ok_or_else(|| corrupt("truncated length"))?;
        let data_len = u64::from_le_bytes(data_len) as usize;
        let data = rest
            .get(..data_len)
            .ok_or_else(|| corrupt("truncated data"))?;
        let path = dir.join(name);
        std::fs::write(&path, data).map_err(|e| DiffusionError::checkpoint(&path, e))?;
        packed = &rest[data_len..];
    }
    Ok(())
}

fn take_le<const N: usize>(bytes: &[u8]) -> Option<([u8; N], &[u8])> {
    let head = bytes.get(..N)?;
    Some((head.try_into().ok()?, &bytes[N..]))
}

/// A rank of burn's collective group ([`semboost_collective`]) sums the ranks' gradients.
#[cfg(feature = "collective")]
impl AllReduce for semboost_collective::Group {
    fn ranks(&self) -> usize {
        self.nodes() as usize
    }

    fn rank(&self) -> usize {
        semboost_collective::Group::rank(self) as usize
    }

    fn all_reduce_sum(
        &self,
        values: Vec<f32>,
        operation: &str,
    ) -> std::result::Result<Vec<f32>, AllReduceError> {
        Ok(semboost_collective::Group::all_reduce_sum(
            self, values, operation,
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_survive_the_value_packing() {
        let bytes: Vec<u8> = (0..=255u8).chain([0, 255, 7]).collect();
        let values = bytes_to_values(&bytes, 0, bytes.len().div_ceil(3));
        assert!(values.iter().all(|v| *v < (1 << 24) as f32));
        let mut back = Vec::new();
        values_to_bytes(&values, &mut back);
        back.truncate(bytes.len());
        assert_eq!(back, bytes);
    }

    #[test]
    fn a_packed_directory_unpacks_to_the_same_files() {
        let from = tempfile::tempdir().unwrap();
        std::fs::write(from.path().join("model.bpk"), [1u8, 2, 3, 0, 255]).unwrap();
        std::fs::write(from.path().join("trainer.json"), b"{}").unwrap();
        std::fs::create_dir(from.path().join("sub")).unwrap();
        let packed = pack_dir(from.path()).unwrap();
        let to = tempfile::tempdir().unwrap();
        let into = to.path().join("ck");
        unpack_dir(&packed, &into).unwrap();
        assert_eq!(
            std::fs::read(into.join("model.bpk")).unwrap(),
            [1, 2, 3, 0, 255]
        );
        assert_eq!(std::fs::read(into.join("trainer.json")).unwrap(), b"{}");
        assert!(!into.join("sub").exists());
        let err = unpack_dir(&packed[..packed.len() - 1], &into).unwrap_err();
        assert!(err.to_string().contains("truncated data"), "{err}");
    }

    #[test]
    fn shards_cover_the_batch_once_in_rank_order() {
        let shards: Vec<_> = (0..3).map(|r| shard_rows(8, r, 3)).collect();
        assert_eq!(shards, vec![0..2, 2..5, 5..8]);
        assert_eq!(shard_rows(4, 1, 2), 2..4);
        assert_eq!(shard_rows(5, 0, 1), 0..5);
    }
}
