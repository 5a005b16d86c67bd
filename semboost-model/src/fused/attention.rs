//! Multi-head scaled dot-product attention on strided views: each head reads its columns of
//! `q`, `k`, `v` in place and writes its columns of the output, through one `(Sq, Sk)` score
//! tile — no head split or merge copies, no `(H, Sq, Sk)` tensor.

use super::kernels::softmax_rows;
use super::matmul::{matmul, Mat, Strides};

/// `out[:, h] = softmax(q_h k_hᵀ / sqrt(hd)) v_h` for every head `h` (columns `h·hd..`).
///
/// # Shapes
/// - `q`: `(Sq, D)`, `k`, `v`: `(Sk, D)` (any row stride), `out`: `(Sq, D)` row-major
/// - `excluded`: optional `(Sk)`, `true` = key masked out
pub fn attend_heads(
    (q, k, v): (Mat<'_>, Mat<'_>, Mat<'_>),
    heads: usize,
    excluded: Option<&[bool]>,
    out: &mut [f32],
) {
    let (sq, sk) = (q.at.rows, k.at.rows);
    let mut scores = vec![0.0; sq * sk];
    for h in 0..heads {
        attend_head((q, k, v), (h, heads), excluded, &mut scores, out);
    }
}

/// Head `h` of `heads`: leaves `softmax(q_h k_hᵀ / sqrt(hd))` in `probabilities` and writes
/// `probabilities · v_h` into columns `h·hd..` of `out`.
///
/// # Shapes
/// - `q`: `(Sq, D)`, `k`, `v`: `(Sk, D)` (any row stride), `out`: `(Sq, D)` row-major
/// - `excluded`: optional `(Sk)`; `probabilities`: `(Sq, Sk)` row-major
pub fn attend_head(
    (q, k, v): (Mat<'_>, Mat<'_>, Mat<'_>),
    (h, heads): (usize, usize),
    excluded: Option<&[bool]>,
    probabilities: &mut [f32],
    out: &mut [f32],
) {
    let (sq, d) = (q.at.rows, q.at.cols);
    let sk = k.at.rows;
    let hd = d / heads;
    let scale = 1.0 / (hd as f32).sqrt();
    let cols = h * hd;
    let k_t = k.columns(cols, hd).transposed();
    let score_at = Strides::row_major(sq, sk);
    matmul(
        probabilities,
        score_at,
        q.columns(cols, hd),
        k_t,
        scale,
        false,
    );
    softmax_rows(probabilities, sk, excluded);
    let out_at = Strides::row_major(sq, d).columns(cols, hd);
    let p = Mat::row_major(probabilities, sq, sk);
    matmul(out, out_at, p, v.columns(cols, hd), 1.0, false);
}
