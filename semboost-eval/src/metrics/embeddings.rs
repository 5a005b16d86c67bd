//! Row-major embedding matrices, the input of every T2M metric.
//!
//! The T2M protocol (Guo et al. 2022, `final_evaluations.py`) works on float32 evaluator
//! embeddings, one row per sample. [`Embeddings`] checks shape and finiteness once, so every
//! metric can assume clean input.

use super::MetricsError;

/// `(rows, dim)` float32 embeddings, row-major; validated finite.
#[derive(Clone, Debug, PartialEq)]
pub struct Embeddings {
    name: String,
    rows: usize,
    dim: usize,
    data: Vec<f32>,
}

impl Embeddings {
    /// Wraps `data` as a `(rows, dim)` matrix named `name` (used in error messages).
    ///
    /// # Errors
    /// [`MetricsError::ShapeMismatch`] when `data.len() != rows * dim` or `dim == 0`,
    /// [`MetricsError::NonFinite`] at the first NaN/Inf.
    pub fn new(
        name: impl Into<String>,
        rows: usize,
        dim: usize,
        data: Vec<f32>,
    ) -> Result<Self, MetricsError> {
        let name = name.into();
        let max = semboost_motion::limits::MAX_EMBEDDING_DIM;
        if dim > max {
            return Err(MetricsError::TooWide {
                what: name,
                dim,
                max,
            });
        }
        if dim == 0 || data.len() != rows * dim {
            return Err(MetricsError::ShapeMismatch {
                what: name,
                len: data.len(),
                rows,
                dim,
            });
        }
        if let Some(pos) = data.iter().position(|v| !v.is_finite()) {
            return Err(MetricsError::NonFinite {
                what: name,
                row: pos / dim,
                col: pos % dim,
                value: data[pos],
            });
        }
        Ok(Self {
            name,
            rows,
            dim,
            data,
        })
    }

    /// Builds from nested rows (e.g. parsed JSON); every row must have the same width.
    pub fn from_rows(name: impl Into<String>, rows: &[Vec<f32>]) -> Result<Self, MetricsError> {
        let name = name.into();
        let dim = rows.first().map_or(0, Vec::len);
        let mut data = Vec::with_capacity(rows.len() * dim);
        for row in rows {
            if row.len() != dim {
                return Err(MetricsError::ShapeMismatch {
                    what: name,
                    len: row.len(),
                    rows: 1,
                    dim,
                });
            }
            data.extend_from_slice(row);
        }
        Self::new(name, rows.len(), dim, data)
    }

    /// The name given at construction.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of samples.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Embedding width.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// All values, row-major.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// Row `i`.
    ///
    /// # Panics
    /// When `i >= rows` (an internal indexing bug, never user input: indices are validated).
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }

    /// Rows `start..end` as a borrowed slice.
    pub fn rows_slice(&self, start: usize, end: usize) -> &[f32] {
        &self.data[start * self.dim..end * self.dim]
    }

    /// The first `n` rows as a new matrix (`n` is clamped to `rows`).
    pub fn head(&self, n: usize) -> Embeddings {
        let n = n.min(self.rows);
        Embeddings {
            name: self.name.clone(),
            rows: n,
            dim: self.dim,
            data: self.data[..n * self.dim].to_vec(),
        }
    }

    /// Errors unless `other` has the same width.
    pub fn check_same_dim(&self, other: &Embeddings) -> Result<(), MetricsError> {
        if self.dim != other.dim {
            return Err(MetricsError::DimMismatch {
                left: self.name.clone(),
                left_dim: self.dim,
                right: other.name.clone(),
                right_dim: other.dim,
            });
        }
        Ok(())
    }
}

/// `(texts, repeats, dim)` float32 embeddings for MultiModality: `repeats` generations per text.
#[derive(Clone, Debug, PartialEq)]
pub struct RepeatedEmbeddings {
    name: String,
    texts: usize,
    repeats: usize,
    dim: usize,
    data: Vec<f32>,
}

impl RepeatedEmbeddings {
    /// Wraps `data` as `(texts, repeats, dim)`; validated like [`Embeddings::new`].
    pub fn new(
        name: impl Into<String>,
        texts: usize,
        repeats: usize,
        dim: usize,
        data: Vec<f32>,
    ) -> Result<Self, MetricsError> {
        let flat = Embeddings::new(name, texts * repeats, dim, data)?;
        Ok(Self {
            name: flat.name,
            texts,
            repeats,
            dim,
            data: flat.data,
        })
    }

    /// The name given at construction.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of texts.
    pub fn texts(&self) -> usize {
        self.texts
    }

    /// Generations per text.
    pub fn repeats(&self) -> usize {
        self.repeats
    }

    /// Embedding width.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Generation `r` of text `t`.
    pub fn get(&self, t: usize, r: usize) -> &[f32] {
        let start = (t * self.repeats + r) * self.dim;
        &self.data[start..start + self.dim]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_nan_with_position() {
        let err = Embeddings::new("x", 2, 2, vec![0.0, 1.0, f32::NAN, 2.0]).unwrap_err();
        assert!(
            matches!(err, MetricsError::NonFinite { row: 1, col: 0, .. }),
            "{err}"
        );
    }

    #[test]
    fn rejects_bad_length() {
        semboost_motion::assert_err!(
            Embeddings::new("x", 2, 3, vec![0.0; 5]),
            Err(crate::metrics::MetricsError::ShapeMismatch { .. })
        );
        semboost_motion::assert_err!(
            Embeddings::new("x", 0, 0, vec![]),
            Err(crate::metrics::MetricsError::ShapeMismatch { .. })
        );
    }
}
