//! Strided matrix views over `f32` slices and one bounds-checked call into the `gemm` crate (the
//! same kernels burn-flex uses). Views let attention read one head's columns of `q`, `k` and `v`
//! and write its output columns in place: no head split or merge copies.

use gemm::Parallelism;

/// Products below this many multiply-adds run on the calling thread (burn-flex's threshold).
const PARALLEL_MULTIPLY_ADDS: usize = 192 * 192 * 192;

/// Element `(i, j)` of a `rows × cols` matrix lives at `offset + i·row_stride + j·col_stride`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Strides {
    /// Index of element `(0, 0)`.
    pub offset: usize,
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Distance between rows.
    pub row_stride: usize,
    /// Distance between columns.
    pub col_stride: usize,
}

impl Strides {
    /// A contiguous row-major `rows × cols` matrix.
    pub fn row_major(rows: usize, cols: usize) -> Self {
        Self {
            offset: 0,
            rows,
            cols,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// Columns `start..start + len`.
    pub fn columns(self, start: usize, len: usize) -> Self {
        assert!(
            start + len <= self.cols,
            "columns {start}+{len} of {}",
            self.cols
        );
        Self {
            offset: self.offset + start * self.col_stride,
            cols: len,
            ..self
        }
    }

    /// The transpose (same elements, rows and columns swapped).
    pub fn transposed(self) -> Self {
        Self {
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
            ..self
        }
    }

    /// One past the largest index the view touches (0 for an empty view).
    fn extent(&self) -> usize {
        if self.rows == 0 || self.cols == 0 {
            return 0;
        }
        self.offset + (self.rows - 1) * self.row_stride + (self.cols - 1) * self.col_stride + 1
    }
}

/// A read-only strided matrix.
#[derive(Clone, Copy, Debug)]
pub struct Mat<'a> {
    /// Backing elements.
    pub data: &'a [f32],
    /// Layout inside `data`.
    pub at: Strides,
}

impl<'a> Mat<'a> {
    /// `data` as a contiguous row-major `rows × cols` matrix.
    pub fn row_major(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self {
            data,
            at: Strides::row_major(rows, cols),
        }
    }

    /// Columns `start..start + len`.
    pub fn columns(self, start: usize, len: usize) -> Self {
        Self {
            at: self.at.columns(start, len),
            ..self
        }
    }

    /// The transpose.
    pub fn transposed(self) -> Self {
        Self {
            at: self.at.transposed(),
            ..self
        }
    }
}

/// `out = scale · a·b`, or `out += scale · a·b` with `accumulate`.
///
/// # Shapes
/// - `a`: `(M, K)`, `b`: `(K, N)`, `out`: `(M, N)` inside `out_data`
///
/// # Panics
/// When the shapes disagree or a view reaches past its slice (a bug in the caller, never
/// reachable from user input: every shape here comes from the module's own weights).
pub fn matmul(
    out_data: &mut [f32],
    out: Strides,
    a: Mat<'_>,
    b: Mat<'_>,
    scale: f32,
    accumulate: bool,
) {
    let (m, k, n) = (a.at.rows, a.at.cols, b.at.cols);
    assert!(
        b.at.rows == k && out.rows == m && out.cols == n,
        "matmul shapes ({m}×{k})·({}×{n}) → ({}×{})",
        b.at.rows,
        out.rows,
        out.cols
    );
    assert!(
        out.extent() <= out_data.len(),
        "matmul: output view out of bounds"
    );
    assert!(
        a.at.extent() <= a.data.len(),
        "matmul: lhs view out of bounds"
    );
    assert!(
        b.at.extent() <= b.data.len(),
        "matmul: rhs view out of bounds"
    );
    if m == 0 || n == 0 {
        return;
    }
    let parallelism = if m * n * k >= PARALLEL_MULTIPLY_ADDS {
        Parallelism::Rayon(0)
    } else {
        Parallelism::None
    };
    // SAFETY: the three views were checked to lie inside their slices above; `out_data` is
    // borrowed mutably, so it cannot alias `a.data` or `b.data`.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out_data.as_mut_ptr().add(out.offset),
            out.col_stride as isize,
            out.row_stride as isize,
            accumulate,
            a.data.as_ptr().add(a.at.offset),
            a.at.col_stride as isize,
            a.at.row_stride as isize,
            b.data.as_ptr().add(b.at.offset),
            b.at.col_stride as isize,
            b.at.row_stride as isize,
            1.0,
            scale,
            false,
            false,
            false,
            parallelism,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> Vec<f32> {
        let mut out = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                out[i * n + j] = (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum();
            }
        }
        out
    }

    #[test]
    fn row_major_product_matches_the_definition() {
        let (m, k, n) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|v| (v as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|v| (v as f32 * 0.11).cos()).collect();
        let mut out = vec![0.0; m * n];
        let (am, bm) = (Mat::row_major(&a, m, k), Mat::row_major(&b, k, n));
        matmul(&mut out, Strides::row_major(m, n), am, bm, 1.0, false);
        for (x, y) in out.iter().zip(naive(&a, &b, m, k, n)) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
    }

    #[test]
    fn column_views_transposes_scale_and_accumulate() {
        // a = columns 2..4 of a 3×6 matrix; b = transpose of columns 1..3 of a 4×5 matrix.
        let wide: Vec<f32> = (0..18).map(|v| v as f32).collect();
        let other: Vec<f32> = (0..20).map(|v| (v as f32) * 0.5).collect();
        let a = Mat::row_major(&wide, 3, 6).columns(2, 2);
        let b = Mat::row_major(&other, 4, 5).columns(1, 2).transposed();
        let mut out = vec![1.0; 3 * 4];
        matmul(&mut out, Strides::row_major(3, 4), a, b, 2.0, true);
        for i in 0..3 {
            for j in 0..4 {
                let dot: f32 = (0..2)
                    .map(|p| wide[i * 6 + 2 + p] * other[j * 5 + 1 + p])
                    .sum();
                assert_eq!(out[i * 4 + j], 1.0 + 2.0 * dot);
            }
        }
    }

    #[test]
    #[should_panic(expected = "out of bounds")]
    fn a_view_past_its_slice_is_refused() {
        let a = vec![0.0; 5];
        let mut out = vec![0.0; 4];
        let view = Mat::row_major(&a, 2, 3); // needs 6 elements
        matmul(
            &mut out,
            Strides::row_major(2, 2),
            view,
            Mat::row_major(&a, 3, 2),
            1.0,
            false,
        );
    }
}
