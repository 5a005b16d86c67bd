//! Fréchet Inception Distance on evaluator embeddings (`utils/metrics.py::
//! calculate_activation_statistics` and `calculate_frechet_distance`).
//!
//! `FID = ‖μ₁−μ₂‖² + tr Σ₁ + tr Σ₂ − 2·tr sqrt(Σ₁Σ₂)`, all in f64. The reference takes scipy's
//! general `sqrtm` of the non-symmetric product; we use the symmetric route
//! `tr sqrt(Σ₁Σ₂) = Σᵢ sqrt(λᵢ(Σ₁^½ Σ₂ Σ₁^½))`, which has the same eigenvalues and is exact for
//! positive semi-definite inputs.
//!
//! Singular covariance (fewer samples than dimensions, or collinear embeddings): the reference
//! retries with `ε·I` added to both covariances when `sqrtm` breaks down. We detect the
//! singularity directly (an eigenvalue below [`SINGULAR_REL_TOL`] of the largest) and apply the
//! same retry with [`FID_EPS`]; [`FidResult::eps_retry`] says when it happened.

use super::{Embeddings, MetricsError};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The reference's `eps` for the singular-product retry.
pub const FID_EPS: f64 = 1e-6;
/// A covariance whose smallest eigenvalue is below this fraction of its largest is treated as
/// singular: f64 eigen solvers resolve about 1e-15 relative, so anything under 1e-12 is
/// rounding noise on a zero eigenvalue, not signal.
pub const SINGULAR_REL_TOL: f64 = 1e-12;
/// Eigenvalues of `Σ₁^½ Σ₂ Σ₁^½` this far below zero (relative to the largest) mean the inputs
/// were not positive semi-definite beyond rounding — the analogue of scipy's complex `sqrtm`
/// with a large imaginary part, which the reference rejects.
const NEGATIVE_EIG_REL_TOL: f64 = 1e-6;

/// Mean and covariance (ddof = 1, as `np.cov`) of a set of embeddings, in f64.
#[derive(Clone, Debug)]
pub struct ActivationStatistics {
    /// `(dim)` mean.
    pub mean: DVector<f64>,
    /// `(dim, dim)` sample covariance.
    pub cov: DMatrix<f64>,
}

/// The Fréchet distance and how it was obtained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FidResult {
    /// The distance.
    pub fid: f64,
    /// Whether the singular-covariance retry (`+ε·I`) was used.
    pub eps_retry: bool,
}

impl ActivationStatistics {
    /// Statistics of `emb` (needs at least 2 rows for a sample covariance).
    pub fn from_embeddings(emb: &Embeddings) -> Result<Self, MetricsError> {
        let (n, dim) = (emb.rows(), emb.dim());
        if n < 2 {
            return Err(MetricsError::TooFewSamples {
                what: emb.name().to_string(),
                have: n,
                need: 2,
                why: "a sample covariance needs two rows",
            });
        }
        let mut mean = DVector::<f64>::zeros(dim);
        for i in 0..n {
            for (m, &v) in mean.iter_mut().zip(emb.row(i)) {
                *m += f64::from(v);
            }
        }
        mean /= n as f64;
        let centred = DMatrix::<f64>::from_fn(n, dim, |i, j| f64::from(emb.row(i)[j]) - mean[j]);
        let cov = (centred.transpose() * &centred) / (n as f64 - 1.0);
        Ok(Self { mean, cov })
    }
}

/// Symmetric eigenvalues and eigenvectors of `m` (symmetrised first against rounding).
fn symmetric_eigen(m: &DMatrix<f64>) -> nalgebra::SymmetricEigen<f64, nalgebra::Dyn> {
    let sym = (m + m.transpose()) * 0.5;
    sym.symmetric_eigen()
}

fn is_singular(eigenvalues: &DVector<f64>) -> bool {
    let max = eigenvalues.max().max(0.0);
    eigenvalues.min() <= SINGULAR_REL_TOL * max
}

/// `tr sqrt(Σ₁ Σ₂)` via the symmetric route, or an error when the product is not PSD.
fn trace_sqrt_product(
    eig1: &nalgebra::SymmetricEigen<f64, nalgebra::Dyn>,
    cov2: &DMatrix<f64>,
) -> Result<f64, MetricsError> {
    let sqrt_vals = eig1.eigenvalues.map(|l| l.max(0.0).sqrt());
    let v = &eig1.eigenvectors;
    let sqrt1 = v * DMatrix::from_diagonal(&sqrt_vals) * v.transpose();
    let inner = &sqrt1 * cov2 * &sqrt1;
    let mu = symmetric_eigen(&inner).eigenvalues;
    if mu.iter().any(|x| !x.is_finite()) {
        return Err(MetricsError::Fid(
            "eigenvalues of the covariance product are not finite".into(),
        ));
    }
    let max = mu.max().max(0.0);
    if mu.min() < -NEGATIVE_EIG_REL_TOL * max.max(f64::MIN_POSITIVE) {
        return Err(MetricsError::Fid(format!(
            "covariance product has a negative eigenvalue {:.3e} (largest {max:.3e}); inputs are \
             not positive semi-definite",
            mu.min()
        )));
    }
    Ok(mu.iter().map(|x| x.max(0.0).sqrt()).sum())
}

/// Fréchet distance between two Gaussians, with the reference's singular-covariance ε retry.
pub fn frechet_distance(
    a: &ActivationStatistics,
    b: &ActivationStatistics,
) -> Result<FidResult, MetricsError> {
    let dim = a.mean.len();
    if b.mean.len() != dim {
        return Err(MetricsError::DimMismatch {
            left: "first statistics".into(),
            left_dim: dim,
            right: "second statistics".into(),
            right_dim: b.mean.len(),
        });
    }
    let diff = &a.mean - &b.mean;
    let traces = a.cov.trace() + b.cov.trace();
    let eig_a = symmetric_eigen(&a.cov);
    let eig_b_singular = is_singular(&symmetric_eigen(&b.cov).eigenvalues);
    let eps_retry = is_singular(&eig_a.eigenvalues) || eig_b_singular;
    let tr_covmean = if eps_retry {
        let offset = DMatrix::<f64>::identity(dim, dim) * FID_EPS;
        let eig_a_eps = symmetric_eigen(&(&a.cov + &offset));
        trace_sqrt_product(&eig_a_eps, &(&b.cov + &offset))?
    } else {
        trace_sqrt_product(&eig_a, &b.cov)?
    };
    // The reference adds the traces of the original (un-offset) covariances.
    Ok(FidResult {
        fid: diff.dot(&diff) + traces - 2.0 * tr_covmean,
        eps_retry,
    })
}

/// FID between two embedding sets (`gt` and `generated`).
pub fn fid(gt: &Embeddings, generated: &Embeddings) -> Result<FidResult, MetricsError> {
    gt.check_same_dim(generated)?;
    let a = ActivationStatistics::from_embeddings(gt)?;
    let b = ActivationStatistics::from_embeddings(generated)?;
    frechet_distance(&a, &b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn emb(rows: usize, dim: usize, f: impl Fn(usize, usize) -> f32) -> Embeddings {
        let data = (0..rows * dim).map(|k| f(k / dim, k % dim)).collect();
        Embeddings::new("e", rows, dim, data).unwrap()
    }

    #[test]
    fn identical_sets_give_zero() {
        let e = emb(50, 3, |i, j| ((i * 31 + j * 17) % 23) as f32 / 7.0);
        let r = fid(&e, &e).unwrap();
        assert!(r.fid.abs() < 1e-9, "{r:?}");
        assert!(!r.eps_retry);
    }

    #[test]
    fn shifted_mean_adds_squared_shift() {
        let e = emb(40, 2, |i, j| ((i * 13 + j * 5) % 11) as f32);
        let shifted = emb(40, 2, |i, j| ((i * 13 + j * 5) % 11) as f32 + 2.0);
        let r = fid(&e, &shifted).unwrap();
        assert!((r.fid - 8.0).abs() < 1e-6, "{r:?}");
    }

    #[test]
    fn fewer_samples_than_dims_uses_eps_retry() {
        // 3 samples in 5 dims: both covariances are singular. b is a shifted by c, so both
        // have the same Σ and FID = |c|² + 2 tr Σ − 2 tr √((Σ + εI)²) = |c|² − 2εd exactly.
        let c = [0.5f32, -1.0, 0.25, 2.0, 0.0];
        let a = emb(3, 5, |i, j| {
            ((i * 7 + j * 3) % 5) as f32 * 0.1 + (i * j) as f32 * 0.05
        });
        let b = emb(3, 5, |i, j| {
            ((i * 7 + j * 3) % 5) as f32 * 0.1 + (i * j) as f32 * 0.05 + c[j]
        });
        let r = fid(&a, &b).unwrap();
        assert!(r.eps_retry);
        let shift: f64 = c.iter().map(|&v| f64::from(v).powi(2)).sum();
        let want = shift - 2.0 * FID_EPS * 5.0;
        // f32 inputs, f64 arithmetic: the error is the eigen solver's on O(1) values, and the
        // square root of the ~ε eigenvalues (≤ √ε each) the singular directions leave.
        assert!((r.fid - want).abs() < 1e-5, "{r:?} vs {want}");
        let unshifted = fid(&a, &a).unwrap();
        assert!(
            (unshifted.fid + 2.0 * FID_EPS * 5.0).abs() < 1e-5,
            "{unshifted:?}"
        );
    }
}
