//! [`crate::layers::RefinedLayer`] in one pass per clip on host slices: pre-norm self-attention (with rotary
//! positions when the layer has a `freqs_cis` table), optional pre-norm cross-attention to the
//! word tokens, pre-norm SwiGLU / MLP, each residual added by the GEMM that produces it.
//!
//! Two inputs have structure worth using, both exactly (up to float rounding):
//! - a cross-attention memory of one repeated row (the unconditional half of a guidance pair,
//!   whose dropped text leaves `e_t` on every word row) gives every query that row's value, so
//!   q, k and the scores are skipped ([`HostAttention::add_uniform_to`]);
//! - rows that end in one shared block (DEFE's fusion input `[frames; global token]`) project
//!   that block once per clip instead of once per row ([`HostLinear::apply_shared_tail`]).

use burn::tensor::{Bool, Tensor};

use super::attention::attend_heads;
use super::host::{clip, map_clips, mask_values, HostLinear, HostTensor};
use super::kernels::{relu, rms, rms_norm_rows, rotate_pairs, silu, silu_times};
use super::matmul::Mat;
use crate::layers::{Activation, Attention, FeedForward, Norm, RopeTable};

/// An RMSNorm's scale `(D)` and epsilon, borrowed.
struct HostNorm {
    gamma: HostTensor,
    eps: f32,
}

impl HostNorm {
    /// `None` for LayerNorm: burn keeps its epsilon private, so those layers run the tensor ops.
    fn borrow(norm: &Norm) -> Option<Self> {
        match norm {
            Norm::Rms(n) => Some(Self {
                gamma: HostTensor::borrow(n.gamma.val())?,
                eps: n.epsilon as f32,
            }),
            Norm::Layer(_) => None,
        }
    }

    fn apply(&self, x: &[f32], out: &mut [f32]) {
        rms_norm_rows(x, self.gamma.values(), self.eps, out);
    }

    /// The normed form of rows `z` `(S, D)` that all end in the same values (at least a quarter
    /// of the row): DEFE's fusion input `[frames; global token]` shares its whole second half.
    fn shared_tail(&self, z: &[f32]) -> Option<SharedTail> {
        let gamma = self.gamma.values();
        let d = gamma.len();
        let start = shared_tail_start(z, d, d / 4)?;
        let tail = z[start..d].iter().zip(&gamma[start..]).map(|(v, g)| v * g);
        let scales = z.chunks_exact(d).map(|row| 1.0 / rms(row, self.eps));
        Some(SharedTail {
            start,
            tail: tail.collect(),
            scales: scales.collect(),
        })
    }
}

/// Normed rows `[x_r[..start], scales[r] · tail]`: after RMSNorm, rows that share their last
/// columns still share them up to each row's `1 / rms`.
struct SharedTail {
    start: usize,
    tail: Vec<f32>,
    scales: Vec<f32>,
}

/// The first column from which every row of `z` `(S, D)` (S ≥ 2) equals row 0, when at least
/// `min_len` columns (and not all of them) are shared; NaN never counts as equal.
fn shared_tail_start(z: &[f32], d: usize, min_len: usize) -> Option<usize> {
    let first = z.get(..d)?;
    let mut start = 0;
    for row in z.chunks_exact(d).skip(1) {
        let last_different = (0..d).rev().find(|&j| row[j] != first[j]);
        start = start.max(last_different.map_or(0, |j| j + 1));
        if d - start < min_len.max(1) {
            return None;
        }
    }
    (z.len() >= 2 * d && start > 0).then_some(start)
}

/// One attention block's projections, borrowed.
struct HostAttention {
    wq: HostLinear,
    wk: HostLinear,
    wv: HostLinear,
    wo: HostLinear,
    heads: usize,
}

impl HostAttention {
    fn borrow(attention: &Attention) -> Option<Self> {
        Some(Self {
            wq: HostLinear::borrow(&attention.wq)?,
            wk: HostLinear::borrow(&attention.wk)?,
            wv: HostLinear::borrow(&attention.wv)?,
            wo: HostLinear::borrow(&attention.wo)?,
            heads: attention.n_heads,
        })
    }

    /// `residual += Wo · softmax(q kᵀ / sqrt(hd)) v` with `q = queries·Wq`, `k, v` from
    /// `memory`; with a rotary table `(≥ max(Sq, Sk), hd/2, 2)` row `p` of `q` and of `k` is
    /// rotated by the angles of position `p` (both counted from 0, as in the reference).
    ///
    /// # Shapes
    /// - `queries`: `(Sq, D)`, `memory`: `(Sk, D)`, `residual`: `(Sq, D)`
    /// - `excluded`: optional `(Sk)`, `true` = key masked out
    fn add_to(
        &self,
        queries: &[f32],
        memory: &[f32],
        excluded: Option<&[bool]>,
        rotary: Option<&[f32]>,
        residual: &mut [f32],
    ) {
        let d = self.wq.out_features();
        if let Some(row) = uniform_memory_row(memory, self.wk.in_features(), excluded) {
            return self.add_uniform_to(row, residual);
        }
        let (sq, sk) = (queries.len() / d, memory.len() / d);
        let project = |w: &HostLinear, x: &[f32], rows: usize| {
            let mut out = vec![0.0; rows * d];
            w.apply(x, &mut out, false);
            out
        };
        let q = project(&self.wq, queries, sq);
        let k = project(&self.wk, memory, sk);
        let v = project(&self.wv, memory, sk);
        self.attend_to((q, k, v), excluded, rotary, residual);
    }

    /// Self-attention [`Self::add_to`] over `normed` rows that share a scaled tail
    /// ([`SharedTail`]): q, k and v come from [`HostLinear::apply_shared_tail`].
    fn add_shared_tail_to(
        &self,
        normed: &[f32],
        shared: &SharedTail,
        rotary: Option<&[f32]>,
        residual: &mut [f32],
    ) {
        let d = self.wq.out_features();
        let rows = normed.len() / self.wq.in_features();
        let parts = (shared.start, &shared.tail[..], &shared.scales[..]);
        let project = |w: &HostLinear| {
            let mut out = vec![0.0; rows * d];
            w.apply_shared_tail(normed, parts, &mut out);
            out
        };
        let qkv = (project(&self.wq), project(&self.wk), project(&self.wv));
        self.attend_to(qkv, None, rotary, residual);
    }

    /// `residual += Wo · softmax(q kᵀ / sqrt(hd)) v` from projected `q` `(Sq, D)`, `k`, `v`
    /// `(Sk, D)`, with rotary positions on `q` and `k` when there is a table.
    fn attend_to(
        &self,
        (mut q, mut k, v): (Vec<f32>, Vec<f32>, Vec<f32>),
        excluded: Option<&[bool]>,
        rotary: Option<&[f32]>,
        residual: &mut [f32],
    ) {
        let d = self.wq.out_features();
        let (sq, sk) = (q.len() / d, k.len() / d);
        let hd = d / self.heads;
        if let Some(table) = rotary {
            rotate_pairs(&mut q, d, hd, table);
            rotate_pairs(&mut k, d, hd, table);
        }
        let mut heads_out = vec![0.0; sq * d];
        let views = (
            Mat::row_major(&q, sq, d),
            Mat::row_major(&k, sk, d),
            Mat::row_major(&v, sk, d),
        );
        attend_heads(views, self.heads, excluded, &mut heads_out);
        self.wo.apply(&heads_out, residual, true);
    }

    /// [`Self::add_to`] when every key row of the memory is the same `row`: then every value row
    /// is `row·Wv`, and each query's softmax-weighted sum of them is that value row whatever the
    /// scores (the weights sum to one; rotary positions never touch values). So q, k, the scores
    /// and all but one row of `Wo` are skipped. This is the unconditional half of every
    /// classifier-free-guidance pair in CAMD: its dropped text leaves `e_t` on every word row.
    ///
    /// # Shapes
    /// - `row`: `(D)`, `residual`: `(Sq, D)`
    fn add_uniform_to(&self, row: &[f32], residual: &mut [f32]) {
        let d = self.wo.out_features();
        let mut value = vec![0.0; self.wv.out_features()];
        self.wv.apply(row, &mut value, false);
        let mut out = vec![0.0; d];
        self.wo.apply(&value, &mut out, false);
        for residual_row in residual.chunks_exact_mut(d) {
            residual_row.iter_mut().zip(&out).for_each(|(r, o)| *r += o);
        }
    }
}

/// The one row every key row of `memory` `(Sk, D)` equals, when there is at least one key and
/// at least one of them is attended to (`excluded` `(Sk)`, `true` = masked out); `None`
/// otherwise, and for rows holding NaN (which never compare equal), so those take the full path.
fn uniform_memory_row<'a>(
    memory: &'a [f32],
    d: usize,
    excluded: Option<&[bool]>,
) -> Option<&'a [f32]> {
    let first = memory.get(..d)?;
    let some_key_kept = excluded.is_none_or(|mask| mask.iter().any(|&out| !out));
    let all_equal = memory.chunks_exact(d).all(|row| row == first);
    (some_key_kept && all_equal).then_some(first)
}

/// The feed-forward's linears, borrowed: `w2(hidden(w1 x))`.
struct HostFeedForward {
    w1: HostLinear,
    w2: HostLinear,
    hidden: Hidden,
}

/// What turns `w1 x` into the hidden layer.
enum Hidden {
    /// SwiGLU: `silu(w1 x) · w3 x` (boxed: a borrowed linear is ~270 bytes).
    Gated(Box<HostLinear>),
    /// MLP: an element-wise activation.
    Activation(fn(&mut [f32])),
}

impl HostFeedForward {
    fn borrow(ffn: &FeedForward) -> Option<Self> {
        let (w1, w2, hidden) = match ffn {
            FeedForward::Swiglu(f) => {
                let w3 = Box::new(HostLinear::borrow(&f.w3)?);
                (&f.w1, &f.w2, Hidden::Gated(w3))
            }
            FeedForward::Mlp(f) => {
                // Exact GELU needs erf: left to burn's kernel.
                let act: fn(&mut [f32]) = match f.activation {
                    Activation::Silu => silu,
                    Activation::Relu => relu,
                    Activation::Gelu => return None,
                };
                (&f.w1, &f.w2, Hidden::Activation(act))
            }
        };
        Some(Self {
            w1: HostLinear::borrow(w1)?,
            w2: HostLinear::borrow(w2)?,
            hidden,
        })
    }

    /// `residual += FFN(x)`.
    fn add_to(&self, x: &[f32], residual: &mut [f32]) {
        let rows = residual.len() / self.w2.out_features();
        let mut hidden = vec![0.0; rows * self.w1.out_features()];
        self.w1.apply(x, &mut hidden, false);
        match &self.hidden {
            Hidden::Gated(w3) => {
                let mut up = vec![0.0; rows * w3.out_features()];
                w3.apply(x, &mut up, false);
                silu_times(&mut hidden, &up);
            }
            Hidden::Activation(act) => act(&mut hidden),
        }
        self.w2.apply(&hidden, residual, true);
    }
}

/// Everything one layer reads, borrowed from its parameters.
struct HostLayer {
    self_attn: HostAttention,
    cross: Option<(HostAttention, HostNorm)>,
    norm1: HostNorm,
    norm2: HostNorm,
    ffn: HostFeedForward,
    rope: Option<HostTensor>,
}

/// The parameters of one refined layer, lent by the layer itself (it dispatches here, so this
/// file names its parts rather than its type, and the two files do not import each other).
pub struct RefinedParts<'a> {
    pub self_attn: &'a Attention,
    /// Cross-attention and the norm before it, when the layer has them.
    pub cross: Option<(&'a Attention, &'a Norm)>,
    pub norm1: &'a Norm,
    pub norm2: &'a Norm,
    pub ffn: &'a FeedForward,
    pub freqs_cis: Option<&'a RopeTable>,
}

impl HostLayer {
    fn borrow(layer: &RefinedParts<'_>) -> Option<Self> {
        let cross = match layer.cross {
            Some((a, n)) => Some((HostAttention::borrow(a)?, HostNorm::borrow(n)?)),
            None => None,
        };
        let rope = HostTensor::borrow_optional(layer.freqs_cis)?;
        Some(Self {
            self_attn: HostAttention::borrow(layer.self_attn)?,
            cross,
            norm1: HostNorm::borrow(layer.norm1)?,
            norm2: HostNorm::borrow(layer.norm2)?,
            ffn: HostFeedForward::borrow(layer.ffn)?,
            rope,
        })
    }

    /// One clip: `z` `(S, D)` → the layer's output `(S, D)`.
    fn forward_clip(
        &self,
        z: &[f32],
        memory: Option<&[f32]>,
        excluded: Option<&[bool]>,
    ) -> Vec<f32> {
        let rotary = self.rope.as_ref().map(|t| t.values());
        let mut out = z.to_vec();
        let mut normed = vec![0.0; z.len()];
        self.norm1.apply(&out, &mut normed);
        match self.norm1.shared_tail(z) {
            Some(shared) => self
                .self_attn
                .add_shared_tail_to(&normed, &shared, rotary, &mut out),
            None => self
                .self_attn
                .add_to(&normed, &normed, None, rotary, &mut out),
        }
        if let (Some((attention, norm3)), Some(mem)) = (&self.cross, memory) {
            norm3.apply(&out, &mut normed);
            attention.add_to(&normed, mem, excluded, rotary, &mut out);
        }
        self.norm2.apply(&out, &mut normed);
        self.ffn.add_to(&normed, &mut out);
        out
    }
}

/// Whether the inputs have the widths, batch and positions the layer's weights expect.
fn shapes_fit(
    host: &HostLayer,
    [batch, seq, width]: [usize; 3],
    memory: Option<&Tensor<3>>,
    memory_mask: Option<&Tensor<2, Bool>>,
) -> bool {
    let d_model = host.self_attn.wq.in_features();
    let memory_dims = memory.map(|m| m.dims());
    let memory_fits = memory_dims.is_none_or(|[b, _, d]| b == batch && d == d_model);
    let mask_fits = match (memory_mask, memory_dims) {
        (Some(mask), Some([_, keys, _])) => mask.dims() == [batch, keys],
        (Some(_), None) => false,
        (None, _) => true,
    };
    let longest = seq.max(memory_dims.map_or(0, |[_, keys, _]| keys));
    let rope_fits = host.rope.as_ref().is_none_or(|t| t.dims()[0] >= longest);
    width == d_model && memory_fits && mask_fits && rope_fits
}

/// [`crate::layers::RefinedLayer::forward`] on burn-flex inference tensors, or `None` when this layer or
/// these tensors are not covered (another backend, autodiff, non-`f32`, LayerNorm, exact-GELU
/// MLP): the
/// caller then runs the tensor-op version.
///
/// # Shapes
/// - `z`: `(B, S, D)`, `memory`: `(B, K, D)`, `memory_mask`: `(B, K)` (`true` = excluded)
/// - output: `(B, S, D)`
pub fn refined_layer(
    layer: RefinedParts<'_>,
    z: &Tensor<3>,
    memory: Option<&Tensor<3>>,
    memory_mask: Option<&Tensor<2, Bool>>,
) -> Option<Tensor<3>> {
    if !super::applies_to(&z.device()) {
        return None;
    }
    let host = HostLayer::borrow(&layer)?;
    let dims = z.dims();
    if !shapes_fit(&host, dims, memory, memory_mask) {
        return None; // the tensor-op version reports the mismatch
    }
    let memory_values = match memory {
        Some(m) => Some(HostTensor::borrow(m.clone())?),
        None => None,
    };
    let mask = memory_mask.map(mask_values);
    let batch = dims[0];
    map_clips(z, |b, z_b| {
        let mem_b = memory_values.as_ref().map(|m| clip(m.values(), batch, b));
        let mask_b = mask.as_deref().map(|m| clip(m, batch, b));
        host.forward_clip(z_b, mem_b, mask_b)
    })
}

#[cfg(test)]
mod tests {
    use super::{shared_tail_start, uniform_memory_row};

    #[test]
    fn the_shared_tail_starts_after_the_last_differing_column() {
        let z = [1.0, 2.0, 7.0, 8.0, 3.0, 4.0, 7.0, 8.0, 5.0, 2.0, 7.0, 8.0];
        assert_eq!(shared_tail_start(&z, 4, 2), Some(2));
        assert_eq!(shared_tail_start(&z, 4, 3), None, "shorter than asked for");
        let nan_tail = [1.0, f32::NAN, 2.0, f32::NAN];
        assert_eq!(shared_tail_start(&nan_tail, 2, 1), None);
        assert_eq!(
            shared_tail_start(&z[..4], 4, 1),
            None,
            "one row shares nothing"
        );
        assert_eq!(
            shared_tail_start(&[1.0, 2.0, 1.0, 2.0], 2, 1),
            None,
            "identical rows"
        );
    }

    #[test]
    fn a_memory_of_one_repeated_row_is_recognised() {
        let memory = [1.0, -0.0, 1.0, 0.0, 1.0, 0.0];
        assert_eq!(uniform_memory_row(&memory, 2, None), Some(&[1.0, -0.0][..]));
        let kept = [true, false, true];
        assert!(uniform_memory_row(&memory, 2, Some(&kept)).is_some());
    }

    #[test]
    fn differing_nan_empty_or_fully_masked_memories_take_the_full_path() {
        assert_eq!(uniform_memory_row(&[1.0, 2.0, 1.0, 2.5], 2, None), None);
        assert_eq!(
            uniform_memory_row(&[f32::NAN, 2.0, f32::NAN, 2.0], 2, None),
            None
        );
        assert_eq!(uniform_memory_row(&[], 2, None), None);
        assert_eq!(
            uniform_memory_row(&[1.0, 2.0, 1.0, 2.0], 2, Some(&[true, true])),
            None
        );
    }
}
