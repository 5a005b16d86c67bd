//! `POST /api/generate`: the JSON body, its defaults and its validation. Everything a request
//! can get wrong is found here, before it is queued, and named by field.

use semboost_diffusion::sampling::{check_guidance, default_frames, seconds_to_frames};
use semboost_diffusion::{DoubleTake, LongPlan, SamplerConfig, SamplingSettings};
use semboost_motion::control::ControlTargets;
use semboost_motion::skeleton::{FPS, JOINTS};
use serde::Deserialize;

use crate::error::ApiError;
use crate::limits::*;

/// The body of `POST /api/generate`. Unknown fields are refused, so a typo is not silently
/// ignored.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenerateRequest {
    /// The prompt; `A.|B.` makes one long motion, a segment per caption (DoubleTake).
    pub text: String,
    /// Which model (default: the first one the server loaded).
    pub checkpoint: Option<String>,
    /// Length in frames (20 fps), of each segment for a long motion; or give `seconds`.
    pub frames: Option<usize>,
    /// Length in seconds (default 6 s, capped by the model's window), of each segment for a
    /// long motion.
    pub seconds: Option<f64>,
    /// Denoising steps (DDIM, respaced from the model's T). Default 50.
    pub steps: Option<usize>,
    /// Classifier-free guidance scale (1 = the conditional model alone). Default 2.5.
    pub guidance: Option<f32>,
    /// Seed of the noise. Default 0.
    pub seed: Option<u64>,
    /// Samples of the prompt, each with its own noise. Default 1.
    pub samples: Option<usize>,
    /// A pelvis trajectory in the world, one `[x, z]` (metres) or `null` (free) per frame, as
    /// `semboost generate --trajectory`; its length is the motion's unless `frames`/`seconds`
    /// say otherwise.
    pub trajectory: Option<Vec<Option<[f32; 2]>>>,
    /// Joint targets, per frame a list of 22 `[x, y, z]` or `null` (free), as
    /// `semboost generate --control`.
    pub control: Option<Vec<Vec<Option<[f32; 3]>>>>,
}

/// What a model reports about itself, for validation.
#[derive(Debug, Clone, Copy)]
pub struct ModelLimits {
    pub max_frames: usize,
    pub diffusion_steps: usize,
}

/// A request that passed every check.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidRequest {
    pub checkpoint: String,
    /// The prompt's segments: one, or several for a long motion.
    pub segments: Vec<String>,
    /// Frames of each segment (handshakes included, as `semboost generate --length`).
    pub frames: usize,
    /// Frames of the whole motion: `frames`, or DoubleTake's Σ − (n − 1)·handshake.
    pub total_frames: usize,
    pub steps: usize,
    pub guidance: f32,
    pub seed: u64,
    pub samples: usize,
    /// World-space targets (`trajectory` or `control`), checked and cut to `frames`.
    pub targets: Option<ControlTargets>,
}

impl ValidRequest {
    /// The sampler settings: DDIM with η = 0, as `semboost generate` samples by default.
    pub fn sampler(&self, diffusion_steps: usize) -> SamplerConfig {
        self.settings().sampler_config(diffusion_steps)
    }

    /// The sampling settings: `semboost generate`'s defaults with this request's steps,
    /// guidance and seed.
    pub fn settings(&self) -> SamplingSettings {
        SamplingSettings {
            steps: self.steps,
            guidance: self.guidance,
            seed: self.seed,
            ..SamplingSettings::default()
        }
    }

    /// The caption the model is conditioned on.
    pub fn text(&self) -> String {
        self.segments.join(" | ")
    }

    /// Whether this is a long motion (several segments).
    pub fn is_long(&self) -> bool {
        self.segments.len() > 1
    }

    /// Denoising steps of the whole run: a long motion's second take refines the seams with
    /// as many steps again; controlled samples run one by one.
    pub fn steps_total(&self) -> usize {
        if self.is_long() {
            2 * self.steps
        } else if self.targets.is_some() {
            // Controlled samples are denoised one after another.
            self.samples * self.steps
        } else {
            self.steps
        }
    }
}

/// Parses a request body (any content type: scripts often send JSON as a form).
pub fn parse(body: &[u8]) -> Result<GenerateRequest, ApiError> {
    serde_json::from_slice(body)
        .map_err(|e| ApiError::field("body", format!("malformed JSON request body: {e}")))
}

/// Checks `request` against the limits and the model `lookup` finds by name; `default` is the
/// model used when the request names none.
pub fn validate(
    request: &GenerateRequest,
    default: &str,
    lookup: impl Fn(&str) -> Option<ModelLimits>,
) -> Result<ValidRequest, ApiError> {
    let checkpoint = request.checkpoint.as_deref().unwrap_or(default).to_string();
    let model = lookup(&checkpoint).ok_or_else(|| {
        ApiError::field(
            "checkpoint",
            format!("unknown checkpoint {checkpoint:?} (GET /api/models lists them)"),
        )
    })?;
    let segments = segments(&request.text)?;
    let targets = targets(request)?;
    if targets.is_some() && segments.len() > 1 {
        return Err(ApiError::field(
            "text",
            "trajectory and control apply to one caption, not to a long motion ('|'-separated)",
        ));
    }
    let frames = match (&targets, request.frames, request.seconds) {
        (Some((_, t)), None, None) => *t,
        _ => frames(request, model.max_frames)?,
    };
    check_frames(frames, model.max_frames, request)?;
    let targets = targets.map(|(t, _)| t.with_frames(frames));
    let samples = samples(request.samples)?;
    let total_frames = long_motion_frames(&segments, frames, samples, model.max_frames)?;
    Ok(ValidRequest {
        targets,
        segments,
        frames,
        total_frames,
        steps: steps(request.steps, model.diffusion_steps)?,
        guidance: guidance(request.guidance)?,
        seed: request.seed.unwrap_or(0),
        samples,
        checkpoint,
    })
}

/// Frames of the whole motion; for several segments, DoubleTake's layout checked as
/// `semboost generate` checks it (each segment 2·handshake + 2·blend + 10 ..= the window).
fn long_motion_frames(
    segments: &[String],
    frames: usize,
    samples: usize,
    window: usize,
) -> Result<usize, ApiError> {
    if segments.len() == 1 {
        return Ok(frames);
    }
    if samples != 1 {
        return Err(ApiError::field(
            "samples",
            "a long motion ('|'-separated segments) is one sample; ask again with another seed",
        ));
    }
    let plan = LongPlan::new(
        &vec![frames; segments.len()],
        DoubleTake::default(),
        window.min(MAX_FRAMES),
    )
    .map_err(|e| ApiError::field("frames", format!("each segment's length: {e}")))?;
    let total = plan.total_frames();
    if total > MAX_LONG_FRAMES {
        return Err(ApiError::field(
            "frames",
            format!(
                "the long motion would have {total} frames, at most {MAX_LONG_FRAMES} ({:.0} s) are served",
                MAX_LONG_FRAMES as f32 / FPS
            ),
        ));
    }
    Ok(total)
}

fn segments(text: &str) -> Result<Vec<String>, ApiError> {
    let chars = text.chars().count();
    if chars > MAX_TEXT_CHARS {
        return Err(ApiError::field(
            "text",
            format!("the prompt has {chars} characters, at most {MAX_TEXT_CHARS} are accepted"),
        ));
    }
    if text
        .chars()
        .any(|c| c.is_control() && c != '\n' && c != '\t')
    {
        return Err(ApiError::field(
            "text",
            "the prompt contains control characters",
        ));
    }
    let segments: Vec<String> = text
        .split('|')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect();
    match segments.len() {
        0 => Err(ApiError::field(
            "text",
            "the prompt is empty; describe the motion, e.g. \"a person walks forward\"",
        )),
        n if n > MAX_SEGMENTS => Err(ApiError::field(
            "text",
            format!("the prompt has {n} '|'-separated segments; at most {MAX_SEGMENTS} are served"),
        )),
        _ => Ok(segments),
    }
}

fn frames(request: &GenerateRequest, window: usize) -> Result<usize, ApiError> {
    let cap = window.min(MAX_FRAMES);
    match (request.frames, request.seconds) {
        (Some(_), Some(_)) => Err(ApiError::field(
            "seconds",
            "give frames or seconds, not both",
        )),
        (Some(n), None) => Ok(n),
        (None, Some(s)) => seconds_to_frames(s).ok_or_else(|| {
            ApiError::field("seconds", format!("seconds must be a number > 0, got {s}"))
        }),
        (None, None) => Ok(default_frames(cap)),
    }
}

/// `frames` is within 1..=the window (the field named is the one that set it).
fn check_frames(frames: usize, window: usize, request: &GenerateRequest) -> Result<(), ApiError> {
    let cap = window.min(MAX_FRAMES);
    if frames == 0 || frames > cap {
        let field = match (request.frames, request.seconds) {
            (Some(_), _) => "frames",
            (None, Some(_)) => "seconds",
            _ if request.trajectory.is_some() => "trajectory",
            _ if request.control.is_some() => "control",
            _ => "seconds",
        };
        return Err(ApiError::field(
            field,
            format!(
                "the length is {frames} frames; expected 1..={cap} frames ({:.1} s at {FPS} fps, \
                 this checkpoint's limit)",
                cap as f32 / FPS
            ),
        ));
    }
    Ok(())
}

/// The request's `trajectory` or `control` as checked targets, with their frame count.
fn targets(request: &GenerateRequest) -> Result<Option<(ControlTargets, usize)>, ApiError> {
    let (field, shape, values): (&'static str, Vec<usize>, Vec<f32>) =
        match (&request.trajectory, &request.control) {
            (None, None) => return Ok(None),
            (Some(_), Some(_)) => {
                return Err(ApiError::field(
                    "control",
                    "give trajectory or control, not both",
                ))
            }
            (Some(rows), None) => {
                let values = rows
                    .iter()
                    .flat_map(|p| p.unwrap_or([f32::NAN; 2]))
                    .collect();
                ("trajectory", vec![rows.len(), 2], values)
            }
            (None, Some(rows)) => {
                if let Some(t) = rows.iter().position(|r| r.len() != JOINTS) {
                    return Err(ApiError::field(
                        "control",
                        format!(
                        "frame {t} lists {} joints; each frame lists {JOINTS} ([x, y, z] or null)",
                        rows[t].len()
                    ),
                    ));
                }
                let values = rows
                    .iter()
                    .flatten()
                    .flat_map(|p| p.unwrap_or([f32::NAN; 3]))
                    .collect();
                ("control", vec![rows.len(), JOINTS, 3], values)
            }
        };
    if shape[0] > MAX_FRAMES {
        return Err(ApiError::field(
            field,
            format!(
                "{} frames of targets; at most {MAX_FRAMES} are served",
                shape[0]
            ),
        ));
    }
    let targets = ControlTargets::from_array(&shape, &values)
        .map_err(|e| ApiError::field(field, e.to_string()))?;
    targets
        .check_reachable()
        .map_err(|e| ApiError::field(field, e.to_string()))?;
    Ok(Some((targets, shape[0])))
}

fn steps(steps: Option<usize>, diffusion_steps: usize) -> Result<usize, ApiError> {
    let settings = SamplingSettings {
        steps: steps.unwrap_or(DEFAULT_STEPS.min(diffusion_steps)),
        ..SamplingSettings::default()
    };
    settings
        .check_for_model(diffusion_steps)
        .map_err(|e| ApiError::field(e.field, e.named(e.field)))?;
    Ok(settings.steps)
}

fn guidance(guidance: Option<f32>) -> Result<f32, ApiError> {
    let g = guidance.unwrap_or(DEFAULT_GUIDANCE);
    check_guidance(g).map_err(|e| ApiError::field(e.field, e.named(e.field)))?;
    Ok(g)
}

fn samples(samples: Option<usize>) -> Result<usize, ApiError> {
    let n = samples.unwrap_or(1);
    if n == 0 || n > MAX_SAMPLES {
        return Err(ApiError::field(
            "samples",
            format!("samples is {n}; expected 1..={MAX_SAMPLES}"),
        ));
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: ModelLimits = ModelLimits {
        max_frames: 120,
        diffusion_steps: 1000,
    };

    fn check(body: &str) -> Result<ValidRequest, ApiError> {
        let request = parse(body.as_bytes())?;
        validate(&request, "demo", |name| (name == "demo").then_some(MODEL))
    }

    fn field_of(body: &str) -> Option<&'static str> {
        check(body).err().and_then(|e| e.field)
    }

    #[test]
    fn defaults_fill_a_bare_prompt() {
        let ok = check(r#"{"text": "a person walks"}"#).unwrap();
        assert_eq!(ok.checkpoint, "demo");
        assert_eq!(ok.segments, ["a person walks"]);
        assert_eq!((ok.frames, ok.steps, ok.samples, ok.seed), (120, 50, 1, 0));
        assert_eq!(ok.guidance, DEFAULT_GUIDANCE);
    }

    #[test]
    fn a_story_is_one_long_motion() {
        let ok = check(
            r#"{"text": "a person walks. | a person turns left.|a person sits", "frames": 100}"#,
        )
        .unwrap();
        assert_eq!(
            ok.segments,
            ["a person walks.", "a person turns left.", "a person sits"]
        );
        // 3 × 100 − 2 handshakes of 20.
        assert_eq!((ok.frames, ok.total_frames), (100, 260));
        assert_eq!(ok.steps_total(), 2 * ok.steps);
        assert_eq!(
            ok.text(),
            "a person walks. | a person turns left. | a person sits"
        );
    }

    #[test]
    fn a_trajectory_sets_the_length_and_is_checked() {
        let ok =
            check(r#"{"text": "a person walks", "trajectory": [[0, 0], null, [0, 0.1]]}"#).unwrap();
        assert_eq!(ok.frames, 3);
        assert_eq!(ok.targets.as_ref().unwrap().count(), 2);
        assert_eq!(ok.steps_total(), ok.steps);
        let cut =
            check(r#"{"text": "a", "trajectory": [[0, 0], [0, 0.01]], "frames": 40}"#).unwrap();
        assert_eq!(cut.targets.unwrap().frames(), 40);
        let fast = check(r#"{"text": "a person runs", "trajectory": [[0, 0], [0, 5]]}"#);
        assert!(
            fast.as_ref().unwrap_err().message.contains("m/s"),
            "{fast:?}"
        );
        assert_eq!(
            field_of(r#"{"text": "a", "trajectory": [[0, 0], [0, 5]]}"#),
            Some("trajectory")
        );
        assert_eq!(
            field_of(r#"{"text": "a", "control": [[null]]}"#),
            Some("control")
        );
        assert_eq!(
            field_of(r#"{"text": "a", "trajectory": [[0, 0]], "control": []}"#),
            Some("control")
        );
        assert_eq!(
            field_of(r#"{"text": "a.|b.", "trajectory": [[0, 0]]}"#),
            Some("text")
        );
        assert_eq!(
            field_of(r#"{"text": "a", "trajectory": [null, null]}"#),
            Some("trajectory")
        );
    }

    #[test]
    fn seconds_become_frames() {
        let ok = check(r#"{"text": "walk", "seconds": 2.5}"#).unwrap();
        assert_eq!(ok.frames, 50);
    }

    #[test]
    fn each_bad_field_is_named() {
        let long = format!(r#"{{"text": "{}"}}"#, "a".repeat(MAX_TEXT_CHARS + 1));
        assert_eq!(field_of(&long), Some("text"));
        assert_eq!(field_of(r#"{"text": "  "}"#), Some("text"));
        let story = vec!["walk."; MAX_SEGMENTS + 1].join("|");
        assert_eq!(field_of(&format!(r#"{{"text": "{story}"}}"#)), Some("text"));
        assert_eq!(
            field_of(r#"{"text": "walk.|run.", "samples": 2}"#),
            Some("samples")
        );
        // 60 frames per segment: shorter than DoubleTake's 70 (2·20 + 2·10 + 10).
        assert_eq!(
            field_of(r#"{"text": "walk.|run.", "frames": 60}"#),
            Some("frames")
        );
        assert_eq!(field_of(r#"{"text": "w", "frames": 0}"#), Some("frames"));
        assert_eq!(field_of(r#"{"text": "w", "frames": 121}"#), Some("frames"));
        assert_eq!(field_of(r#"{"text": "w", "seconds": -1}"#), Some("seconds"));
        assert_eq!(
            field_of(r#"{"text": "w", "frames": 5, "seconds": 1}"#),
            Some("seconds")
        );
        assert_eq!(field_of(r#"{"text": "w", "steps": 0}"#), Some("steps"));
        assert_eq!(field_of(r#"{"text": "w", "steps": 1001}"#), Some("steps"));
        assert_eq!(
            field_of(r#"{"text": "w", "guidance": 99}"#),
            Some("guidance")
        );
        assert_eq!(field_of(r#"{"text": "w", "samples": 5}"#), Some("samples"));
        assert_eq!(
            field_of(r#"{"text": "w", "checkpoint": "nope"}"#),
            Some("checkpoint")
        );
        assert_eq!(field_of(r#"{"text": "w", "colour": 1}"#), Some("body"));
        assert_eq!(field_of(r#"{"text": "#), Some("body"));
    }

    #[test]
    fn full_steps_sample_the_unrespaced_schedule() {
        let ok = check(r#"{"text": "w", "steps": 1000, "guidance": 1}"#).unwrap();
        let sampler = ok.sampler(MODEL.diffusion_steps);
        assert!(matches!(
            sampler.respacing,
            semboost_diffusion::Respacing::Full
        ));
        assert_eq!(sampler.guidance_scale, None);
    }
}
