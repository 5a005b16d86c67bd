//! The feature matrix of a motion: T rows of F values (263 or 269 for HumanML3D, docs/design.md
//! §Motion conventions), the type every reader, writer and model boundary passes around.

use super::error::FeatureError;

/// A feature matrix (T, F): `dim` = F, `data` holds T·F values row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    pub dim: usize,
    pub data: Vec<f32>,
}

impl Features {
    /// The checks every reader of features makes first: a width among `widths`, at least one
    /// row, every value finite (the error names the width or the first bad row).
    pub fn validate(&self, widths: &[usize]) -> Result<(), FeatureError> {
        if !widths.contains(&self.dim) {
            let expected = widths
                .iter()
                .map(|w| w.to_string())
                .collect::<Vec<_>>()
                .join(" or ");
            return Err(FeatureError::WrongWidth {
                found: self.dim,
                expected,
            });
        }
        if self.frames() == 0 {
            return Err(FeatureError::TooFewFrames { frames: 0, min: 1 });
        }
        if let Some(i) = self.data.iter().position(|v| !v.is_finite()) {
            return Err(FeatureError::NonFinite {
                frame: i / self.dim,
            });
        }
        Ok(())
    }

    /// An all-zero (frames, dim) matrix.
    pub fn zeros(frames: usize, dim: usize) -> Self {
        Self {
            dim,
            data: vec![0.0; frames * dim],
        }
    }

    /// Builds from rows; every row must be `dim` long.
    pub fn from_rows(dim: usize, rows: &[Vec<f32>]) -> Option<Self> {
        if rows.iter().any(|r| r.len() != dim) {
            return None;
        }
        Some(Self {
            dim,
            data: rows.concat(),
        })
    }

    /// Number of rows T.
    pub fn frames(&self) -> usize {
        self.data.len().checked_div(self.dim).unwrap_or(0)
    }

    pub fn row(&self, t: usize) -> &[f32] {
        &self.data[t * self.dim..(t + 1) * self.dim]
    }

    pub fn row_mut(&mut self, t: usize) -> &mut [f32] {
        &mut self.data[t * self.dim..(t + 1) * self.dim]
    }

    pub fn rows(&self) -> std::slice::ChunksExact<'_, f32> {
        self.data.chunks_exact(self.dim.max(1))
    }
}
