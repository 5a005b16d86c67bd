//! Linear weights packed once into the GEMM micro-kernel's panel layout, and `x·W` run straight
//! on those panels with the `gemm` crate's own micro-kernels (AVX-512 or AVX2+FMA).
//!
//! Why: for `out = x·W` with row-major `out`, the `gemm` crate makes the weight its packed
//! operand and repacks all of it on every call — 13 % of a paper-size CAMD forward went to
//! packing, most of it the same 130 MB of weights every forward. Weights do not change between
//! inference calls, so each is packed the first time it is used and the panels are kept in a
//! process-wide cache next to a handle on the weight's storage. Holding that handle makes the
//! storage shared, and burn-flex only writes a tensor's buffer in place when nothing else
//! holds it, so a cached weight's values cannot change under its panels; an entry whose weight
//! nothing else holds any more is dropped at the next insertion. Weights that had to be made
//! contiguous for the call (fresh buffers every time) are not cached.
//!
//! Layout: panel `p` holds output features `p·MR .. p·MR + MR` (zero-padded past the last), as
//! `d_in` steps of `MR` contiguous values: element `(i, o)` of `W` `(d_in, d_out)` at
//! `p·MR·d_in + i·MR + (o − p·MR)`, the micro-kernel's packed-lhs layout when it computes
//! `outᵀ = Wᵀ·xᵀ`.

use std::ops::Range;
use std::sync::{Arc, Mutex, OnceLock};

use burn_flex::FlexTensor;
use gemm_common::microkernel::MicroKernelFn;

/// Products below this many multiply-adds are not split across threads (as `matmul`).
const PARALLEL_MULTIPLY_ADDS: usize = 192 * 192 * 192;

/// The micro-kernels of one instruction set: tiles of `lanes · vectors` output features ×
/// `columns` rows.
#[derive(Clone, Copy)]
struct Kernels {
    lanes: usize,
    vectors: usize,
    columns: usize,
    /// Kernel for `v` vectors (1..=vectors) and `c` rows (1..=columns), indexed `[v−1][c−1]`.
    pick: fn(usize, usize) -> MicroKernelFn<f32>,
}

impl Kernels {
    /// Output features per panel.
    fn panel_width(&self) -> usize {
        self.lanes * self.vectors
    }
}

/// The best kernels this CPU runs, found once; `None` off x86-64 or without AVX2+FMA.
fn kernels() -> Option<Kernels> {
    static KERNELS: OnceLock<Option<Kernels>> = OnceLock::new();
    *KERNELS.get_or_init(detect)
}

fn detect() -> Option<Kernels> {
    avx512_kernels().or_else(fma_kernels)
}

/// The AVX-512 kernels (16 lanes × 4 vectors × 6 rows), when this CPU has AVX-512F.
#[cfg(target_arch = "x86_64")]
fn avx512_kernels() -> Option<Kernels> {
    use gemm_f32::microkernel::avx512f::f32 as k;
    std::is_x86_feature_detected!("avx512f").then_some(Kernels {
        lanes: 16,
        vectors: k::MR_DIV_N,
        columns: k::NR,
        pick: |v, c| k::UKR[v][c],
    })
}

/// The AVX2 kernels (8 lanes × 2 vectors × 6 rows), when this CPU has AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
fn fma_kernels() -> Option<Kernels> {
    use gemm_f32::microkernel::fma::f32 as k;
    let supported = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
    supported.then_some(Kernels {
        lanes: 8,
        vectors: k::MR_DIV_N,
        columns: k::NR,
        pick: |v, c| k::UKR[v][c],
    })
}

#[cfg(not(target_arch = "x86_64"))]
fn avx512_kernels() -> Option<Kernels> {
    None
}

#[cfg(not(target_arch = "x86_64"))]
fn fma_kernels() -> Option<Kernels> {
    None
}

/// A `(d_in, d_out)` weight in panels (module docs), with the kernels they were packed for.
pub struct PackedWeight {
    panels: Vec<f32>,
    d_in: usize,
    d_out: usize,
    kernels: Kernels,
}

impl PackedWeight {
    fn pack(weight: &[f32], d_in: usize, d_out: usize, kernels: Kernels) -> Self {
        assert_eq!(
            weight.len(),
            d_in * d_out,
            "packing a weight of the wrong size"
        );
        let width = kernels.panel_width();
        let count = d_out.div_ceil(width);
        let mut panels = vec![0.0; count * width * d_in];
        for (p, panel) in panels.chunks_exact_mut(width * d_in).enumerate() {
            let first = p * width;
            let used = width.min(d_out - first);
            for (i, step) in panel.chunks_exact_mut(width).enumerate() {
                let row = &weight[i * d_out + first..i * d_out + first + used];
                step[..used].copy_from_slice(row);
            }
        }
        Self {
            panels,
            d_in,
            d_out,
            kernels,
        }
    }

    /// `out (+)= x[:, ..depth.len()] · W[depth, :]`: the weight rows `depth` against the first
    /// `depth.len()` columns of `x`, whose rows are `x_stride` apart (a column block of a wider
    /// matrix).
    ///
    /// # Shapes
    /// - `x`: `(rows, x_stride)` row-major, `out`: `(rows, d_out)` row-major
    pub fn multiply_rows(
        &self,
        x: &[f32],
        x_stride: usize,
        depth: Range<usize>,
        out: &mut [f32],
        accumulate: bool,
    ) {
        let rows = out.len() / self.d_out;
        let fits = depth.end <= self.d_in
            && depth.len() <= x_stride
            && out.len() == rows * self.d_out
            && (rows == 0 || (rows - 1) * x_stride + depth.len() <= x.len());
        assert!(
            fits,
            "packed matmul shapes: x {} values (row stride {x_stride}), out {} values, weight \
             rows {depth:?} of ({}×{})",
            x.len(),
            out.len(),
            self.d_in,
            self.d_out
        );
        let count = self.d_out.div_ceil(self.kernels.panel_width());
        let product = Product {
            x,
            x_stride,
            depth,
            rows,
            out: OutPtr(out.as_mut_ptr()),
            accumulate,
        };
        let run = |panels: Range<usize>| {
            for p in panels {
                // SAFETY: `x` and `out` hold `rows` rows (asserted above); each panel writes
                // only its own columns of `out`, so concurrent panels never overlap.
                unsafe { self.multiply_panel(p, &product) };
            }
        };
        let multiply_adds = rows * product.depth.len() * self.d_out;
        if multiply_adds >= PARALLEL_MULTIPLY_ADDS && count >= 2 {
            // Work-stealing halves: the second runs on another core only if one is idle.
            let half = count / 2;
            rayon::join(|| run(0..half), || run(half..count));
        } else {
            run(0..count);
        }
    }

    /// Columns `p·MR ..` of `out` for every row: one micro-kernel call over the depth range per
    /// block of rows, so the panel stays in L2 while all of `x` streams past it.
    ///
    /// # Safety
    /// `product` must describe `rows` readable rows of `x` and `rows × d_out` writable values
    /// at `out` that no other thread touches in this panel's columns.
    unsafe fn multiply_panel(&self, p: usize, product: &Product<'_>) {
        let k = self.kernels;
        let width = k.panel_width();
        let first = p * width;
        let used = width.min(self.d_out - first);
        let vectors = used.div_ceil(k.lanes);
        let step = product.depth.start * width;
        let panel = self.panels.as_ptr().add(p * width * self.d_in + step);
        // gemm's alpha status: 0 writes the product, 1 adds it to what `out` holds.
        let alpha_status = u8::from(product.accumulate);
        for r0 in (0..product.rows).step_by(k.columns) {
            let cols = k.columns.min(product.rows - r0);
            let kernel = (k.pick)(vectors - 1, cols - 1);
            kernel(
                used,
                cols,
                product.depth.len(),
                product.out.0.add(r0 * self.d_out + first),
                panel,
                product.x.as_ptr().add(r0 * product.x_stride),
                self.d_out as isize,
                1,
                width as isize,
                1,
                product.x_stride as isize,
                1.0,
                1.0,
                alpha_status,
                false,
                false,
                false,
                panel,
            );
        }
    }
}

/// One `multiply_rows` call, shared by the panels.
struct Product<'a> {
    x: &'a [f32],
    x_stride: usize,
    depth: Range<usize>,
    rows: usize,
    out: OutPtr,
    accumulate: bool,
}

/// The output pointer shared by the two halves of a split product (disjoint columns).
#[derive(Clone, Copy)]
struct OutPtr(*mut f32);
// SAFETY: the halves write disjoint columns (see `PackedWeight::multiply_rows`).
unsafe impl Send for OutPtr {}
unsafe impl Sync for OutPtr {}

/// One cached weight: the storage it was packed from, kept shared, and its panels.
struct Entry {
    storage: FlexTensor,
    start: usize,
    len: usize,
    d_out: usize,
    packed: Arc<PackedWeight>,
}

impl Entry {
    fn is_for(&self, storage: &FlexTensor, start: usize, len: usize, d_out: usize) -> bool {
        let same_buffer = std::ptr::eq(
            self.storage.storage::<f32>().as_ptr(),
            storage.storage::<f32>().as_ptr(),
        );
        same_buffer && self.start == start && self.len == len && self.d_out == d_out
    }
}

static CACHE: Mutex<Vec<Entry>> = Mutex::new(Vec::new());

/// The panels of the weight `values` `(d_in, d_out)` (elements `start .. start + d_in·d_out` of
/// `storage`), packed on first use; `None` when this CPU has no supported kernels.
pub fn packed_weight(
    storage: &FlexTensor,
    start: usize,
    values: &[f32],
    d_out: usize,
) -> Option<Arc<PackedWeight>> {
    let kernels = kernels()?;
    let len = values.len();
    let mut cache = CACHE
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(entry) = cache.iter().find(|e| e.is_for(storage, start, len, d_out)) {
        return Some(entry.packed.clone());
    }
    // Weights nobody else holds any more (a dropped model) go before a new one comes in.
    cache.retain(|e| !e.storage.is_unique());
    let packed = Arc::new(PackedWeight::pack(values, len / d_out, d_out, kernels));
    cache.push(Entry {
        storage: storage.clone(),
        start,
        len,
        d_out,
        packed: packed.clone(),
    });
    Some(packed)
}

/// Whether panels of the `len` values at `values` are cached (tests of the cache's lifetime).
#[cfg(test)]
pub fn is_cached(values: *const f32, len: usize) -> bool {
    let cache = CACHE
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    cache.iter().any(|e| {
        let cached = &e.storage.storage::<f32>()[e.start..e.start + e.len];
        std::ptr::eq(cached.as_ptr(), values) && e.len == len
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(x: &[f32], w: &[f32], d_in: usize, d_out: usize) -> Vec<f32> {
        let rows = x.len() / d_in;
        let mut out = vec![0.0; rows * d_out];
        for r in 0..rows {
            for o in 0..d_out {
                out[r * d_out + o] = (0..d_in).map(|i| x[r * d_in + i] * w[i * d_out + o]).sum();
            }
        }
        out
    }

    fn values(n: usize, seed: f32) -> Vec<f32> {
        (0..n).map(|v| (v as f32 * seed).sin()).collect()
    }

    /// Every kernel set this CPU has, asserted present where the CPU has its feature (so a
    /// broken detection cannot turn these tests into loops over nothing); the sets the CPU
    /// lacks are printed. Off x86-64 there are none and callers use the gemm crate.
    fn kernel_sets() -> Vec<Kernels> {
        #[cfg(target_arch = "x86_64")]
        let cpu = [
            (
                "avx512f",
                std::is_x86_feature_detected!("avx512f"),
                avx512_kernels(),
            ),
            (
                "avx2+fma",
                std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma"),
                fma_kernels(),
            ),
        ];
        #[cfg(not(target_arch = "x86_64"))]
        let cpu: [(&str, bool, Option<Kernels>); 0] = [];
        let mut sets = Vec::new();
        for (name, has_feature, kernels) in cpu {
            assert_eq!(
                kernels.is_some(),
                has_feature,
                "{name} kernels vs the CPU's feature flag"
            );
            match kernels {
                Some(k) => sets.push(k),
                None => {
                    eprintln!("NOTICE: CPU lacks {name}: its packed kernels are not tested here")
                }
            }
        }
        if sets.is_empty() {
            eprintln!("NOTICE: no packed kernel set on this CPU: nothing to test");
        }
        sets
    }

    #[test]
    fn packed_products_match_the_definition_for_ragged_shapes() {
        for kernels in kernel_sets() {
            // Ragged everything: rows not a multiple of the tile, d_out not of the panel.
            for (rows, d_in, d_out) in [(13, 300, 75), (1, 7, 3), (6, 128, 64), (197, 260, 130)] {
                check_product(kernels, rows, d_in, d_out);
            }
        }
    }

    fn check_product(kernels: Kernels, rows: usize, d_in: usize, d_out: usize) {
        let x = values(rows * d_in, 0.37);
        let w = values(d_in * d_out, 0.11);
        let packed = PackedWeight::pack(&w, d_in, d_out, kernels);
        let expected = naive(&x, &w, d_in, d_out);
        let mut out = vec![f32::NAN; rows * d_out];
        packed.multiply_rows(&x, d_in, 0..d_in, &mut out, false);
        let mut acc = vec![1.0; rows * d_out];
        packed.multiply_rows(&x, d_in, 0..d_in, &mut acc, true);
        let lanes = kernels.lanes;
        for ((o, a), e) in out.iter().zip(&acc).zip(&expected) {
            let tol = 1e-4 * (1.0 + e.abs());
            assert!(
                (o - e).abs() < tol,
                "{lanes} lanes {rows}×{d_in}×{d_out}: {o} vs {e}"
            );
            assert!(
                (a - 1.0 - e).abs() < tol,
                "{lanes} lanes {rows}×{d_in}×{d_out} accumulate"
            );
        }
    }

    #[test]
    fn a_block_of_weight_rows_against_a_column_block_of_x() {
        for kernels in kernel_sets() {
            check_column_block(kernels);
        }
    }

    fn check_column_block(kernels: Kernels) {
        let (rows, stride, d_in, d_out) = (9, 40, 30, 70);
        let x = values(rows * stride, 0.29);
        let w = values(d_in * d_out, 0.13);
        let packed = PackedWeight::pack(&w, d_in, d_out, kernels);
        let mut out = vec![0.0; rows * d_out];
        packed.multiply_rows(&x, stride, 10..25, &mut out, false);
        for r in 0..rows {
            for o in 0..d_out {
                let e: f32 = (0..15)
                    .map(|i| x[r * stride + i] * w[(10 + i) * d_out + o])
                    .sum();
                let got = out[r * d_out + o];
                assert!(
                    (got - e).abs() < 1e-4 * (1.0 + e.abs()),
                    "({r}, {o}): {got} vs {e}"
                );
            }
        }
    }

    #[test]
    #[should_panic(expected = "packed matmul shapes")]
    fn a_wrongly_sized_output_is_refused() {
        let Some(kernels) = kernels() else {
            panic!("packed matmul shapes (no kernels on this CPU)");
        };
        let packed = PackedWeight::pack(&values(12, 0.1), 4, 3, kernels);
        packed.multiply_rows(&values(8, 0.2), 4, 0..4, &mut [0.0; 5], false);
    }
}
