//! Multi-head attention's core, `softmax(rot(q_h) rot(k_h)ᵀ / √hd) v_h` for every head, as one
//! autodiff op on burn-flex, for training (issue #21).
//!
//! Why: burn's attention on `Autodiff<Flex>` splits the heads (`(B, S, D)` → `(B, H, S, hd)`, a
//! copy per operand once a matmul needs it contiguous), rotates `q` and `k` with eight tensor
//! ops (SemanticBoost's `llama_decoder_rope`, `layers/rope.rs`), multiplies, takes the softmax,
//! multiplies again and merges the heads back; its backward walks each of those steps again,
//! with the same copies. This op reads each head's columns of `q`, `k` and `v` in place through
//! strided views ([`super::matmul`], as inference's [`super::attention::attend_heads`] does),
//! rotates `q` and `k` once, and saves the rotated operands and the probabilities `P`. The
//! backward per head, with `dO_h` the output gradient's columns:
//! - `dV_h = P_hᵀ dO_h`;
//! - `dS = scale · P_h ⊙ (dP − Σ_k dP ⊙ P_h)` with `dP = dO_h V_hᵀ` (the softmax product);
//! - `dQ_h = dS K_h`, `dK_h = dSᵀ Q_h`, then both rotated back (the rotation is orthogonal:
//!   its transpose is the rotation by `−θ`).
//!
//! A query row whose keys are all masked gives zeros and zero gradients, as burn's fallback
//! does. `tests/fused_layer.rs` checks values and all three gradients against burn's ops.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::NoCheckpointing;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::tensor::{Bool, Tensor};
use burn_flex::{Flex, FlexTensor};

use super::attention::attend_head;
use super::flex_autodiff::{
    contiguous_values, dims_of, flex_tensor, is_flex_autodiff, row_major, FlexAutodiff,
};
use super::host::{clip, clip_mut, mask_values};
use super::kernels::{rotate_pairs, softmax_backward_rows};
use super::matmul::{matmul, Mat, Strides};

/// Rotary angles of the query rows and of the key rows: `(len, hd/2, 2)` `[cos, sin]` values
/// each, row-major (the checkpoint's `freqs_cis` layout).
#[derive(Clone, Debug)]
pub struct RotaryAngles {
    /// Angles of query rows `0..Sq`.
    pub query: Vec<f32>,
    /// Angles of key rows `0..Sk`.
    pub key: Vec<f32>,
}

/// The attention core on `f32` burn-flex autodiff tensors; `None` (nothing consumed but clones)
/// for any other backend or for shapes it does not take, so the caller keeps burn's ops.
///
/// # Shapes
/// - `q`: `(B, Sq, D)`, `k`, `v`: `(B, Sk, D)`, projected and not split into heads
/// - `rotary`: `query` `(Sq, hd/2, 2)`, `key` `(Sk, hd/2, 2)`
/// - `key_mask`: optional `(B, Sk)`, `true` = key excluded
/// - output: `(B, Sq, D)`, heads merged
pub fn multi_head_attention(
    (q, k, v): (&Tensor<3>, &Tensor<3>, &Tensor<3>),
    heads: usize,
    rotary: Option<RotaryAngles>,
    key_mask: Option<&Tensor<2, Bool>>,
) -> Option<Tensor<3>> {
    let [batch, queries, width] = q.dims();
    let keys = k.dims()[1];
    let shapes_fit = heads > 0
        && batch * queries * keys > 0
        && width % heads == 0
        && (width / heads) % 2 == 0
        && k.dims() == [batch, keys, width]
        && v.dims() == k.dims()
        && key_mask.is_none_or(|m| m.dims() == [batch, keys])
        && rotary.as_ref().is_none_or(|r| {
            r.query.len() == queries * width / heads && r.key.len() == keys * width / heads
        });
    if !shapes_fit || !is_flex_autodiff(q) || !is_flex_autodiff(k) || !is_flex_autodiff(v) {
        return None;
    }
    let excluded = key_mask.map(mask_values);
    let primitive = |t: &Tensor<3>| {
        t.clone()
            .try_into_primitive::<FlexAutodiff>()
            .expect("checked by is_flex_autodiff")
    };
    let (q, k, v) = (primitive(q), primitive(k), primitive(v));
    let prep = AttentionBackward {
        heads,
        rotary: rotary.clone(),
    }
    .prepare::<NoCheckpointing>([q.node(), k.node(), v.node()])
    .compute_bound()
    .stateful();
    let (output, saved) = forward(
        (q.primitive(), k.primitive(), v.primitive()),
        heads,
        rotary.as_ref(),
        excluded.as_deref(),
    );
    let output = flex_tensor(output, vec![batch, queries, width]);
    let output = match prep {
        OpsKind::Tracked(prep) => prep.finish(saved, output),
        OpsKind::UnTracked(prep) => prep.finish(output),
    };
    Some(Tensor::from_primitive::<FlexAutodiff>(output))
}

/// What the forward computed and the backward reads (all row-major).
#[derive(Clone, Debug)]
struct Saved {
    /// `(B, Sq, D)` and `(B, Sk, D)`: the rotated queries and keys, and the values.
    q: Vec<f32>,
    k: Vec<f32>,
    v: Vec<f32>,
    /// `(B, H, Sq, Sk)`: the attention probabilities.
    probabilities: Vec<f32>,
    /// `[B, Sq, Sk, D]`.
    dims: [usize; 4],
}

/// Rotates, attends head by head, and returns the merged output `(B, Sq, D)` with what the
/// backward needs.
fn forward(
    (q, k, v): (&FlexTensor, &FlexTensor, &FlexTensor),
    heads: usize,
    rotary: Option<&RotaryAngles>,
    excluded: Option<&[bool]>,
) -> (Vec<f32>, Saved) {
    let [batch, queries, width]: [usize; 3] = dims_of(q).try_into().expect("3-d queries");
    let keys = dims_of(k)[1];
    let head_dim = width / heads;
    let (mut q, mut k, v) = (
        contiguous_values(q),
        contiguous_values(k),
        contiguous_values(v),
    );
    if let Some(angles) = rotary {
        for b in 0..batch {
            rotate_pairs(clip_mut(&mut q, batch, b), width, head_dim, &angles.query);
            rotate_pairs(clip_mut(&mut k, batch, b), width, head_dim, &angles.key);
        }
    }
    let mut probabilities = vec![0.0; batch * heads * queries * keys];
    let mut output = vec![0.0; batch * queries * width];
    for b in 0..batch {
        let view = |values, rows| Mat::row_major(clip(values, batch, b), rows, width);
        let qkv = (view(&q, queries), view(&k, keys), view(&v, keys));
        let mask = excluded.map(|m| clip(m, batch, b));
        let out_b = clip_mut(&mut output, batch, b);
        let p_b = clip_mut(&mut probabilities, batch, b);
        for (h, p) in p_b.chunks_exact_mut(queries * keys).enumerate() {
            attend_head(qkv, (h, heads), mask, p, out_b);
        }
    }
    let saved = Saved {
        q,
        k,
        v,
        probabilities,
        dims: [batch, queries, keys, width],
    };
    (output, saved)
}

/// The backward of [`multi_head_attention`].
#[derive(Debug)]
struct AttentionBackward {
    heads: usize,
    rotary: Option<RotaryAngles>,
}

impl Backward<Flex, 3> for AttentionBackward {
    type State = Saved;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [q_node, k_node, v_node] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let grad = grad.to_contiguous();
        let saved = ops.state;
        let (mut dq, mut dk, dv) = gradients(&saved, row_major(&grad), self.heads);
        let [batch, queries, keys, width] = saved.dims;
        if let Some(angles) = &self.rotary {
            let head_dim = width / self.heads;
            let (query_back, key_back) = (inverse(&angles.query), inverse(&angles.key));
            for b in 0..batch {
                rotate_pairs(clip_mut(&mut dq, batch, b), width, head_dim, &query_back);
                rotate_pairs(clip_mut(&mut dk, batch, b), width, head_dim, &key_back);
            }
        }
        for (node, values, rows) in [
            (q_node, dq, queries),
            (k_node, dk, keys),
            (v_node, dv, keys),
        ] {
            if let Some(node) = node {
                grads.register::<Flex>(node.id, flex_tensor(values, vec![batch, rows, width]));
            }
        }
    }
}

/// The gradients of the rotated `q`, the rotated `k`, and `v`, from the output gradient `grad`
/// `(B, Sq, D)`.
fn gradients(saved: &Saved, grad: &[f32], heads: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let [batch, queries, keys, width] = saved.dims;
    let head_dim = width / heads;
    let scale = 1.0 / (head_dim as f32).sqrt();
    let mut dq = vec![0.0; saved.q.len()];
    let mut dk = vec![0.0; saved.k.len()];
    let mut dv = vec![0.0; saved.v.len()];
    let mut ds = vec![0.0; queries * keys];
    let q_view = |data| Mat::row_major(data, queries, width);
    let k_view = |data| Mat::row_major(data, keys, width);
    for b in 0..batch {
        let (q_b, k_b, v_b) = (
            clip(&saved.q, batch, b),
            clip(&saved.k, batch, b),
            clip(&saved.v, batch, b),
        );
        let g_b = clip(grad, batch, b);
        let p_b = clip(&saved.probabilities, batch, b);
        for h in 0..heads {
            let cols = h * head_dim;
            let p = &p_b[h * queries * keys..(h + 1) * queries * keys];
            let p_mat = Mat::row_major(p, queries, keys);
            let g_h = q_view(g_b).columns(cols, head_dim);
            let kv_at = Strides::row_major(keys, width).columns(cols, head_dim);
            let q_at = Strides::row_major(queries, width).columns(cols, head_dim);
            matmul(
                clip_mut(&mut dv, batch, b),
                kv_at,
                p_mat.transposed(),
                g_h,
                1.0,
                false,
            );
            let v_h = k_view(v_b).columns(cols, head_dim);
            matmul(
                &mut ds,
                Strides::row_major(queries, keys),
                g_h,
                v_h.transposed(),
                1.0,
                false,
            );
            softmax_backward_rows(&mut ds, p, keys, scale);
            let ds_mat = Mat::row_major(&ds, queries, keys);
            let k_h = k_view(k_b).columns(cols, head_dim);
            matmul(clip_mut(&mut dq, batch, b), q_at, ds_mat, k_h, 1.0, false);
            let q_h = q_view(q_b).columns(cols, head_dim);
            matmul(
                clip_mut(&mut dk, batch, b),
                kv_at,
                ds_mat.transposed(),
                q_h,
                1.0,
                false,
            );
        }
    }
    (dq, dk, dv)
}

/// The angles of the inverse rotation: `[cos, −sin]`.
fn inverse(angles: &[f32]) -> Vec<f32> {
    angles
        .chunks_exact(2)
        .flat_map(|cs| [cs[0], -cs[1]])
        .collect()
}
