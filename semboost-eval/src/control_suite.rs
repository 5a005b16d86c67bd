//! The spatial-control evaluation (issue #40): a suite of held-out cases — a prompt and
//! world-space targets (dense paths, sparse waypoints, joint keyframes) — each generated with
//! and without its targets from the same seeds, scored by [`crate::metrics::control_metrics`]
//! (control error, trajectories off by > 50 cm, foot skating) against the uncontrolled
//! motions' skating, as OmniControl's Table 1 reports it.
//!
//! A suite is TOML (`configs/eval/control_suite.toml`, written for this evaluation and kept
//! apart from the tests' own paths):
//!
//! ```toml
//! [[case]]
//! name = "arc-left"
//! prompt = "a person walks forward"
//! frames = 100
//! path = { kind = "arc", start = [0.0, 0.0], heading_deg = 0.0, speed_mps = 1.2, radius_m = 2.0, turn_deg = 90.0 }
//! ```
//!
//! Paths (`path.kind`): `line` (`speed_mps`), `arc` (+ `radius_m`, `turn_deg`, positive = left),
//! `corner` (+ `first_m`, `turn_deg`: a straight leg, a sharp turn, a second leg), `still` (the pelvis kept at `start`); each walked at constant speed from `start`
//! heading `heading_deg` (0 = +Z, 90 = +X), every frame set. `waypoints = [[frame, x, z], …]`
//! sets only those frames; `keyframes = [[joint, frame, x, y, z], …]` adds joint targets.

use std::ops::ControlFlow;
use std::path::Path;

use glam::Vec3;
use semboost_diffusion::{LoadedModel, SampleProgress, SamplerConfig};
use semboost_motion::control::{ControlTargets, Target};
use semboost_motion::limits::MAX_GENERATED_FRAMES;
use semboost_motion::skeleton::{joint, FPS, JOINTS};
use serde::Deserialize;

use crate::error::EvalError;
use crate::metrics::{control_metrics, mean_skating_ratio, ControlMetrics};

/// Most cases one suite may hold.
pub const MAX_CASES: usize = 256;

/// A control suite file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSuite {
    pub case: Vec<ControlCase>,
}

/// One case: a prompt and its targets.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlCase {
    pub name: String,
    pub prompt: String,
    pub frames: usize,
    #[serde(default)]
    pub path: Option<PathSpec>,
    /// `[frame, x, z]` pelvis waypoints.
    #[serde(default)]
    pub waypoints: Vec<[f32; 3]>,
    /// `[joint, frame, x, y, z]` joint targets (joint: HumanML3D index).
    #[serde(default)]
    pub keyframes: Vec<[f32; 5]>,
}

/// A dense pelvis path (module docs).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    pub kind: PathKind,
    pub start: [f32; 2],
    #[serde(default)]
    pub heading_deg: f32,
    #[serde(default)]
    pub speed_mps: f32,
    #[serde(default)]
    pub radius_m: f32,
    #[serde(default)]
    pub turn_deg: f32,
    #[serde(default)]
    pub first_m: f32,
}

/// The shape of a [`PathSpec`].
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PathKind {
    Line,
    Arc,
    Corner,
    Still,
}

impl ControlSuite {
    /// Reads and checks a suite file (every case's targets built and checked for reachability).
    pub fn read(path: &Path) -> Result<Self, EvalError> {
        let text =
            semboost_motion::io::read_text(path).map_err(|e| EvalError::Config(e.to_string()))?;
        let bad = |m: String| EvalError::Config(format!("{}: {m}", path.display()));
        let suite: Self = toml::from_str(&text).map_err(|e| bad(e.to_string()))?;
        if suite.case.is_empty() || suite.case.len() > MAX_CASES {
            return Err(bad(format!("needs 1..={MAX_CASES} [[case]] tables")));
        }
        for case in &suite.case {
            let plain = |c: char| c.is_ascii_alphanumeric() || c == '-' || c == '_';
            if case.name.is_empty() || !case.name.chars().all(plain) {
                return Err(bad(format!(
                    "case name {:?} must be letters, digits, '-' or '_' (it names the case's files)",
                    case.name
                )));
            }
            case.targets()
                .and_then(|t| t.check_reachable().map_err(|e| e.to_string()))
                .map_err(|m| bad(format!("case {:?}: {m}", case.name)))?;
        }
        Ok(suite)
    }
}

impl ControlCase {
    /// The case's targets over its frames.
    pub fn targets(&self) -> Result<ControlTargets, String> {
        if self.frames == 0 || self.frames > MAX_GENERATED_FRAMES {
            return Err(format!(
                "frames {} is outside 1..={MAX_GENERATED_FRAMES}",
                self.frames
            ));
        }
        let numbers = self
            .waypoints
            .iter()
            .flatten()
            .chain(self.keyframes.iter().flatten());
        let path = self.path.iter().flat_map(|p| {
            [
                p.start[0],
                p.start[1],
                p.heading_deg,
                p.speed_mps,
                p.radius_m,
                p.turn_deg,
                p.first_m,
            ]
        });
        if let Some(v) = numbers.copied().chain(path).find(|v| !v.is_finite()) {
            return Err(format!("{v} is not a finite number"));
        }
        let mut pelvis: Vec<Option<[f32; 2]>> = match &self.path {
            Some(p) => (0..self.frames).map(|t| Some(p.at(t))).collect(),
            None => vec![None; self.frames],
        };
        for &[frame, x, z] in &self.waypoints {
            *pelvis
                .get_mut(frame_index(frame, self.frames)?)
                .ok_or("waypoint frame")? = Some([x, z]);
        }
        let mut joints: Vec<[Option<Target>; JOINTS]> = vec![[None; JOINTS]; self.frames];
        for (t, p) in pelvis.iter().enumerate() {
            joints[t][joint::PELVIS] = p.map(|[x, z]| Target { x, y: None, z });
        }
        for &[j, frame, x, y, z] in &self.keyframes {
            if j < 0.0 || j.fract() != 0.0 || j as usize >= JOINTS {
                return Err(format!(
                    "keyframe joint {j} is not a joint index 0..{JOINTS}"
                ));
            }
            let j = j as usize;
            joints[frame_index(frame, self.frames)?][j] = Some(Target { x, y: Some(y), z });
        }
        if joints.iter().all(|f| f.iter().all(Option::is_none)) {
            return Err("no path, waypoint or keyframe".into());
        }
        Ok(ControlTargets::from_fn(self.frames, |t, j| joints[t][j]))
    }
}

fn frame_index(frame: f32, frames: usize) -> Result<usize, String> {
    if frame < 0.0 || frame.fract() != 0.0 || frame as usize >= frames {
        return Err(format!(
            "frame {frame} is not a whole number in 0..{frames}"
        ));
    }
    Ok(frame as usize)
}

impl PathSpec {
    /// The pelvis' ground point at frame `t`.
    pub fn at(&self, t: usize) -> [f32; 2] {
        let s = self.speed_mps * t as f32 / FPS;
        let heading = self.heading_deg.to_radians();
        let dir = |h: f32| Vec3::new(h.sin(), 0.0, h.cos());
        let start = Vec3::new(self.start[0], 0.0, self.start[1]);
        let p = match self.kind {
            PathKind::Still => start,
            PathKind::Line => start + dir(heading) * s,
            PathKind::Arc => {
                // A left turn (positive) raises the heading: facing +Z, the body's left is +X.
                let r = self.radius_m.max(1e-3);
                let turn = self.turn_deg.to_radians();
                let angle = (s / r).min(turn.abs()) * turn.signum();
                let centre = start + dir(heading + std::f32::consts::FRAC_PI_2 * turn.signum()) * r;
                let on_arc = centre + glam::Quat::from_rotation_y(angle) * (start - centre);
                on_arc + dir(heading + angle) * (s - angle.abs() * r).max(0.0)
            }
            PathKind::Corner => {
                let first = self.first_m.max(0.0);
                if s <= first {
                    start + dir(heading) * s
                } else {
                    start
                        + dir(heading) * first
                        + dir(heading + self.turn_deg.to_radians()) * (s - first)
                }
            }
        };
        [p.x, p.z]
    }
}

/// One case's scores.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CaseScore {
    pub name: String,
    pub prompt: String,
    pub controlled: ControlMetrics,
    /// Skating of the same prompt and seeds without targets.
    pub uncontrolled_skating_ratio: f64,
}

/// A suite's scores, case by case and over every motion.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ControlReport {
    pub cases: Vec<CaseScore>,
    pub controlled: ControlMetrics,
    pub uncontrolled_skating_ratio: f64,
    pub samples_per_case: usize,
}

/// Generates every case `samples` times with and without its targets (seeds `seed + k`) and
/// scores them.
pub fn run_control_suite(
    model: &LoadedModel,
    suite: &ControlSuite,
    samples: usize,
    sampler: &SamplerConfig,
    progress: &mut dyn FnMut(&str),
) -> Result<ControlReport, EvalError> {
    let mut cases = Vec::with_capacity(suite.case.len());
    let mut all_controlled: Vec<(Vec<[Vec3; JOINTS]>, ControlTargets)> = Vec::new();
    let mut all_free: Vec<Vec<[Vec3; JOINTS]>> = Vec::new();
    let mut quiet = |_: SampleProgress| ControlFlow::Continue(());
    for case in &suite.case {
        progress(&case.name);
        let targets = case.targets().map_err(EvalError::Config)?;
        let prompts = vec![case.prompt.as_str(); samples];
        let free = model
            .generate(&prompts, case.frames, sampler, &mut quiet)
            .map_err(|e| EvalError::Config(format!("case {:?}: {e}", case.name)))?;
        let mut controlled = Vec::with_capacity(samples);
        for k in 0..samples {
            let seeded = SamplerConfig {
                seed: sampler.seed + k as u64,
                ..sampler.clone()
            };
            let m = model
                .generate_controlled(&case.prompt, &targets, &seeded, &mut quiet)
                .map_err(|e| EvalError::Config(format!("case {:?}: {e}", case.name)))?;
            controlled.push(m.motion.joints);
        }
        let runs: Vec<(&[[Vec3; JOINTS]], &ControlTargets)> = controlled
            .iter()
            .map(|j| (j.as_slice(), &targets))
            .collect();
        let free_joints: Vec<&[[Vec3; JOINTS]]> =
            free.iter().map(|m| m.joints.as_slice()).collect();
        cases.push(CaseScore {
            name: case.name.clone(),
            prompt: case.prompt.clone(),
            controlled: control_metrics(&runs, FPS),
            uncontrolled_skating_ratio: mean_skating_ratio(&free_joints, FPS),
        });
        all_controlled.extend(controlled.into_iter().map(|j| (j, targets.clone())));
        all_free.extend(free.into_iter().map(|m| m.joints));
    }
    let runs: Vec<(&[[Vec3; JOINTS]], &ControlTargets)> = all_controlled
        .iter()
        .map(|(j, t)| (j.as_slice(), t))
        .collect();
    let free: Vec<&[[Vec3; JOINTS]]> = all_free.iter().map(Vec::as_slice).collect();
    Ok(ControlReport {
        cases,
        controlled: control_metrics(&runs, FPS),
        uncontrolled_skating_ratio: mean_skating_ratio(&free, FPS),
        samples_per_case: samples,
    })
}

impl ControlReport {
    /// The report as a Markdown table (errors in cm, skating as a share of frames).
    pub fn markdown(&self) -> String {
        let mut out = String::from(
            "| case | prompt | mean error (cm) | max error (cm) | > 50 cm | skating | skating, uncontrolled |\n|---|---|---|---|---|---|---|\n",
        );
        let row = |name: &str, prompt: &str, m: &ControlMetrics, free: f64| {
            format!(
                "| {name} | {prompt} | {:.2} | {:.2} | {:.0}% | {:.3} | {free:.3} |\n",
                100.0 * m.mean_error_m,
                100.0 * m.max_error_m,
                100.0 * m.fail_share,
                m.skating_ratio
            )
        };
        for c in &self.cases {
            out += &row(
                &c.name,
                &c.prompt,
                &c.controlled,
                c.uncontrolled_skating_ratio,
            );
        }
        out += &row(
            "**all**",
            "",
            &self.controlled,
            self.uncontrolled_skating_ratio,
        );
        out
    }
}
