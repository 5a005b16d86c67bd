//! Timestep respacing: sample with a subset of the T training steps.
//!
//! `space_timesteps` and `SpacedDiffusion` of improved-diffusion's `respace.py` (used by MDM's
//! `--diffusion_steps`/`timestep_respacing`): keep a subset S of {0..T−1}, recompute
//! β'_i = 1 − ᾱ_{s_i}/ᾱ_{s_{i−1}} so that the respaced process has exactly the original ᾱ at every
//! kept step, and call the model with the original index s_i.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use crate::error::{DiffusionError, Result};
use crate::schedule::NoiseSchedule;

/// Which subset of the training steps a sampler visits.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Respacing {
    /// All T steps.
    #[default]
    Full,
    /// `n` steps spread evenly over [0, T−1] (improved-diffusion's `"n"`: one section), both ends
    /// included. Works for every 1 ≤ n ≤ T.
    Steps(usize),
    /// Sections as improved-diffusion's `"a,b,c"`: T is cut into equal parts and part i keeps
    /// `counts[i]` evenly spaced steps.
    Sections(Vec<usize>),
    /// improved-diffusion's `"ddimN"`: the integer stride k with `len(range(0, T, k)) == N`.
    DdimStride(usize),
}

impl Respacing {
    /// `steps` evenly spread steps of a `diffusion_steps`-step schedule, or the full schedule
    /// when they are as many (how `generate`, `edit` and `serve` turn `--steps` into a respacing).
    pub fn for_steps(steps: usize, diffusion_steps: usize) -> Self {
        if steps == diffusion_steps {
            Self::Full
        } else {
            Self::Steps(steps)
        }
    }
}

/// `space_timesteps(num_timesteps, section_counts)` of the reference: the kept step indices,
/// ascending.
pub fn space_timesteps(num_timesteps: usize, respacing: &Respacing) -> Result<Vec<usize>> {
    if num_timesteps == 0 {
        return Err(DiffusionError::config(
            "cannot respace a schedule with 0 steps",
        ));
    }
    match respacing {
        Respacing::Full => Ok((0..num_timesteps).collect()),
        Respacing::Steps(n) => sections(num_timesteps, &[*n]),
        Respacing::Sections(counts) => sections(num_timesteps, counts),
        Respacing::DdimStride(n) => ddim_stride(num_timesteps, *n),
    }
}

fn ddim_stride(num_timesteps: usize, desired: usize) -> Result<Vec<usize>> {
    (1..num_timesteps.max(2))
        .map(|stride| (0..num_timesteps).step_by(stride).collect::<Vec<_>>())
        .find(|kept| kept.len() == desired)
        .ok_or_else(|| {
            DiffusionError::config(format!(
                "cannot create exactly {desired} DDIM steps from {num_timesteps} with an integer stride"
            ))
        })
}

fn sections(num_timesteps: usize, counts: &[usize]) -> Result<Vec<usize>> {
    if counts.is_empty() || counts.contains(&0) {
        return Err(DiffusionError::config(format!(
            "respacing sections must be non-empty and positive, got {counts:?}"
        )));
    }
    let size_per = num_timesteps / counts.len();
    let extra = num_timesteps % counts.len();
    let mut kept = BTreeSet::new();
    let mut start = 0usize;
    for (i, &count) in counts.iter().enumerate() {
        let size = size_per + usize::from(i < extra);
        if size < count {
            return Err(DiffusionError::config(format!(
                "cannot divide a section of {size} steps into {count}"
            )));
        }
        let frac_stride = if count <= 1 {
            1.0
        } else {
            (size - 1) as f64 / (count - 1) as f64
        };
        // Accumulate and round half-to-even exactly as the reference's Python loop does, so the
        // subsets match it step for step.
        let mut cur = 0.0f64;
        for _ in 0..count {
            kept.insert(start + cur.round_ties_even() as usize);
            cur += frac_stride;
        }
        start += size;
    }
    Ok(kept.into_iter().collect())
}

/// A schedule restricted to a subset of the original steps.
#[derive(Clone, Debug, PartialEq)]
pub struct SpacedSchedule {
    /// The respaced schedule, indexed 0..len (its own step indices).
    pub schedule: NoiseSchedule,
    /// `timestep_map[i]`: the original step the model sees at respaced step i.
    pub timestep_map: Vec<usize>,
}

impl SpacedSchedule {
    /// No respacing: the base schedule with the identity map.
    pub fn identity(base: &NoiseSchedule) -> Self {
        Self {
            schedule: base.clone(),
            timestep_map: (0..base.len()).collect(),
        }
    }

    /// `SpacedDiffusion.__init__`: keeps `respacing`'s steps of `base` and recomputes β.
    pub fn new(base: &NoiseSchedule, respacing: &Respacing) -> Result<Self> {
        let kept = space_timesteps(base.len(), respacing)?;
        let mut last_alpha_cumprod = 1.0;
        let betas = kept
            .iter()
            .map(|&t| {
                let alpha_cumprod = base.alphas_cumprod[t];
                let beta = 1.0 - alpha_cumprod / last_alpha_cumprod;
                last_alpha_cumprod = alpha_cumprod;
                beta
            })
            .collect();
        Ok(Self {
            schedule: NoiseSchedule::from_betas(betas)?,
            timestep_map: kept,
        })
    }

    /// Number of sampling steps.
    pub fn len(&self) -> usize {
        self.timestep_map.len()
    }

    /// Always false: a schedule has at least one step.
    pub fn is_empty(&self) -> bool {
        self.timestep_map.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schedule::BetaSchedule;

    /// f64 round-off of ᾱ ∈ (0, 1] after re-multiplying the respaced β.
    const EXACT: f64 = 1e-12;

    #[test]
    fn respaced_betas_reproduce_alpha_bar_at_kept_steps() {
        let base = NoiseSchedule::new(BetaSchedule::Cosine, 1000).unwrap();
        for respacing in [
            Respacing::Steps(1000),
            Respacing::Steps(100),
            Respacing::Steps(50),
            Respacing::Steps(20),
            Respacing::Steps(10),
            Respacing::Steps(7),
            Respacing::Sections(vec![10, 15, 20]),
            Respacing::DdimStride(50),
        ] {
            let spaced = SpacedSchedule::new(&base, &respacing).unwrap();
            for (i, &t) in spaced.timestep_map.iter().enumerate() {
                let (got, want) = (spaced.schedule.alphas_cumprod[i], base.alphas_cumprod[t]);
                assert!(
                    (got - want).abs() < EXACT,
                    "{respacing:?} step {i} (orig {t}): {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn steps_include_both_ends_and_are_strictly_increasing() {
        for n in [1, 2, 10, 20, 50, 100, 999, 1000] {
            let kept = space_timesteps(1000, &Respacing::Steps(n)).unwrap();
            assert_eq!(kept.len(), n);
            assert_eq!(kept[0], 0);
            if n > 1 {
                assert_eq!(*kept.last().unwrap(), 999);
            }
            assert!(kept.windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn matches_reference_subsets() {
        // improved-diffusion's docstring example: space_timesteps(300, [10, 15, 20]) keeps 10 of
        // the first 100, 15 of the next 100 and 20 of the last 100 steps.
        let kept = space_timesteps(300, &Respacing::Sections(vec![10, 15, 20])).unwrap();
        assert_eq!(kept.len(), 45);
        assert_eq!(kept.iter().filter(|t| **t < 100).count(), 10);
        assert_eq!(kept.iter().filter(|t| (100..200).contains(*t)).count(), 15);
        // ddim50 of 1000 = range(0, 1000, 20).
        let ddim = space_timesteps(1000, &Respacing::DdimStride(50)).unwrap();
        assert_eq!(ddim, (0..1000).step_by(20).collect::<Vec<_>>());
        // Half-way values round to even as in Python: 0, 2.5→2, 5, 7.5→8, 10 for 11 steps in 5.
        let kept = space_timesteps(11, &Respacing::Steps(5)).unwrap();
        assert_eq!(kept, vec![0, 2, 5, 8, 10]);
    }

    #[test]
    fn rejects_impossible_respacings() {
        semboost_motion::assert_err!(space_timesteps(10, &Respacing::Steps(11)), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("cannot divide a section of 10 steps into 11"));
        semboost_motion::assert_err!(space_timesteps(10, &Respacing::Steps(0)), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("respacing sections must be non-empty and positiv"));
        semboost_motion::assert_err!(space_timesteps(1000, &Respacing::DdimStride(3000)), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("cannot create exactly 3000 DDIM steps from 1000 "));
        semboost_motion::assert_err!(space_timesteps(10, &Respacing::Sections(vec![])), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("respacing sections must be non-empty and positiv"));
    }
}
