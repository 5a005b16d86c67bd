//! One `semboost eval` run, as MDM's `eval_humanml.py` drives the T2M protocol: per
//! replication, every test sample gets a random caption and a ground-truth crop (a multiple
//! of 4 frames, at most the models' window); each model generates one motion per sample with
//! that caption and length; the evaluator embeds real motions, generated motions and the
//! captions; FID, R-precision (batches of 32, samples shuffled), MM-Dist, Diversity and
//! optionally MultiModality follow, plus TS/HOS/LFS between each generated motion and its
//! real crop. The real row compares a second, independent draw of ground-truth crops and
//! captions with the first (so its FID is ≈ 0 and its R-precision is the ceiling).
//!
//! The evaluator always reads the dataset's *original* caption (the one it was trained on);
//! a model trained on enhanced captions is prompted with the enhanced variant of that caption.

use std::ops::ControlFlow;

use glam::Vec3;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semboost_diffusion::data::crop_window;
use semboost_motion::features::Features;
use semboost_motion::features::{features_263, recover_joints};
use semboost_motion::skeleton::JOINTS;

use super::generator::MotionGenerator;
use super::rows::MetricRow;
use super::settings::{MultiModalityOptions, ReportSettings};
use super::table::EvalReport;
use crate::data::{DatasetEvaluator, EvalSet};
use crate::error::EvalError;
use crate::evaluator::UNIT_LENGTH;
use crate::metrics::{
    evaluate_t2m, Embeddings, RepeatedEmbeddings, ReplicationStats, T2mInputs, T2mOptions,
    DIVERSITY_TIMES, MM_TIMES, T2M_BATCH_SIZE,
};
use crate::status_similarity::{ts_hos_lfs, ClipJoints, TsHosLfs};

/// The protocol's replications (`final_evaluations.py`: 20).
pub const DEFAULT_REPLICATIONS: usize = 20;
/// The protocol's longest evaluated motion (`max_motion_length`).
pub const DEFAULT_MAX_EVAL_LENGTH: usize = 196;
/// MultiModality texts of the protocol (`mm_num_samples = 100`).
pub const DEFAULT_MM_TEXTS: usize = 100;
/// Generations per MultiModality text (`mm_num_repeats = 30`).
pub const DEFAULT_MM_REPEATS: usize = 30;

/// How a run draws and measures.
#[derive(Clone, Debug)]
pub struct EvalRunOptions {
    /// Replications (≥ 1).
    pub replications: usize,
    /// Seed of captions, crops, order, index draws and noise.
    pub seed: u64,
    /// Longest crop (also capped by every model's window).
    pub max_length: usize,
    /// Diversity pairs (the protocol's 300; clamped below the samples used).
    pub diversity_times: usize,
    /// MultiModality, when wanted.
    pub multimodality: Option<MultiModalityOptions>,
}

impl Default for EvalRunOptions {
    fn default() -> Self {
        Self {
            replications: DEFAULT_REPLICATIONS,
            seed: 0,
            max_length: DEFAULT_MAX_EVAL_LENGTH,
            diversity_times: DIVERSITY_TIMES,
            multimodality: None,
        }
    }
}

/// A model to evaluate.
pub struct ModelUnderTest<'a> {
    /// Row label.
    pub name: String,
    /// Its generator.
    pub generator: &'a dyn MotionGenerator,
    /// Prompt with the enhanced caption variants (a model trained on enhanced captions).
    pub enhanced_prompts: bool,
    /// Architecture, for the report (`mdm`, `camd`, …).
    pub arch: Option<String>,
    /// Caption pool it was trained on (`original`, `enhanced`, `all`).
    pub captions: Option<String>,
}

/// Where a run is.
#[derive(Clone, Debug)]
pub struct EvalProgress {
    /// Motions generated or embedded so far.
    pub done: usize,
    /// Of this many.
    pub total: usize,
    /// What is running.
    pub stage: String,
}

/// One replication's numbers of one row.
#[derive(Clone, Debug, Default)]
struct RowValues {
    fid: Vec<f64>,
    fid_retries: usize,
    r_precision: Vec<[f64; 3]>,
    mm_dist: Vec<f64>,
    diversity: Vec<f64>,
    multimodality: Vec<f64>,
    status: Vec<TsHosLfs>,
}

/// Real crops and captions of one draw.
struct Draw {
    features: Vec<Features>,
    joints: Vec<Vec<[Vec3; JOINTS]>>,
    /// `(clip, caption)` indices.
    picks: Vec<(usize, usize)>,
}

fn joints_of(features: &Features, what: &str) -> Result<Vec<[Vec3; JOINTS]>, EvalError> {
    recover_joints(features).map_err(|source| EvalError::Features {
        what: what.to_string(),
        source,
    })
}

fn draw(
    set: &EvalSet,
    order: &[usize],
    window: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Draw, EvalError> {
    let mut out = Draw {
        features: Vec::with_capacity(order.len()),
        joints: Vec::with_capacity(order.len()),
        picks: Vec::with_capacity(order.len()),
    };
    for &i in order {
        let clip = &set.clips[i];
        let caption = rng.random_range(0..clip.captions.len());
        let plan = crop_window(clip.features.frames(), UNIT_LENGTH, window, rng);
        let dim = clip.features.dim;
        let crop = Features {
            dim,
            data: clip.features.data[plan.start * dim..(plan.start + plan.len) * dim].to_vec(),
        };
        out.joints.push(joints_of(&crop, &clip.name)?);
        out.features.push(crop);
        out.picks.push((i, caption));
    }
    Ok(out)
}

/// Generated features as the evaluator reads them. 269 features are turned into 263 through
/// their joints (HumanML3D's own processing), so the 263 IK block is real rather than zeros
/// (one frame shorter: T joints give T − 1 feature rows).
fn for_evaluator(features: Features, pose_dim: usize, model: &str) -> Result<Features, EvalError> {
    match (features.dim, pose_dim) {
        (a, b) if a == b => Ok(features),
        (269, 263) => {
            let joints = joints_of(&features, model)?;
            features_263(&joints).map_err(|source| EvalError::Features {
                what: format!("263 features of a motion of {model}"),
                source,
            })
        }
        (got, expected) => Err(EvalError::DimMismatch {
            what: format!("motions of {model}"),
            got,
            expected,
            why: "the evaluator's pose features".into(),
        }),
    }
}

struct Context<'a> {
    set: &'a EvalSet,
    evaluator: &'a DatasetEvaluator,
    options: &'a EvalRunOptions,
    done: usize,
    total: usize,
}

impl Context<'_> {
    fn tick(
        &mut self,
        n: usize,
        stage: String,
        progress: &mut dyn FnMut(EvalProgress) -> ControlFlow<()>,
    ) -> Result<(), EvalError> {
        self.done += n;
        let flow = progress(EvalProgress {
            done: self.done,
            total: self.total,
            stage,
        });
        if flow.is_break() {
            return Err(EvalError::Interrupted);
        }
        Ok(())
    }

    fn texts(&self, picks: &[(usize, usize)], name: &str) -> Result<Embeddings, EvalError> {
        let captions: Vec<(&str, &[String])> = picks
            .iter()
            .map(|&(i, c)| {
                let cap = &self.set.clips[i].captions[c];
                (cap.text.as_str(), cap.tokens.as_slice())
            })
            .collect();
        self.evaluator.embed_texts(&captions, name)
    }

    fn motions(&self, clips: &[Features], name: &str) -> Result<Embeddings, EvalError> {
        let refs: Vec<&Features> = clips.iter().collect();
        self.evaluator.embed_motions(&refs, name)
    }

    fn t2m_options(&self, n_used: usize, seed: u64) -> T2mOptions {
        T2mOptions {
            diversity_times: self.options.diversity_times.min(n_used.saturating_sub(1)),
            mm_times: MM_TIMES,
            seed,
            ..T2mOptions::default()
        }
    }
}

fn record(values: &mut RowValues, metrics: crate::metrics::T2mMetrics, status: TsHosLfs) {
    values.fid.push(metrics.fid.fid);
    values.fid_retries += usize::from(metrics.fid.eps_retry);
    values.r_precision.push(metrics.r_precision);
    values.mm_dist.push(metrics.matching_score);
    values.diversity.push(metrics.diversity);
    if let Some(mm) = metrics.multimodality {
        values.multimodality.push(mm);
    }
    values.status.push(status);
}

fn status_of(
    real: &[Vec<[Vec3; JOINTS]>],
    generated: &[Vec<[Vec3; JOINTS]>],
) -> Result<TsHosLfs, EvalError> {
    let r: Vec<&ClipJoints> = real.iter().map(|c| c.as_slice()).collect();
    let g: Vec<&ClipJoints> = generated.iter().map(|c| c.as_slice()).collect();
    Ok(ts_hos_lfs(&r, &g)?)
}

/// Evaluates the ground truth and every model on `set` (see the module docs).
pub fn run_evaluation(
    set: &EvalSet,
    evaluator: &DatasetEvaluator,
    models: &[ModelUnderTest<'_>],
    options: &EvalRunOptions,
    settings: ReportSettings,
    progress: &mut dyn FnMut(EvalProgress) -> ControlFlow<()>,
) -> Result<EvalReport, EvalError> {
    if options.replications == 0 {
        return Err(EvalError::Config("replications must be ≥ 1".into()));
    }
    let n = set.clips.len();
    if n < T2M_BATCH_SIZE {
        return Err(EvalError::TooFewClips {
            what: "the evaluation split".into(),
            have: n,
            need: T2M_BATCH_SIZE,
            why: "R-precision ranks complete batches of 32",
        });
    }
    let window = models
        .iter()
        .map(|m| m.generator.max_frames())
        .fold(options.max_length, usize::min);
    if window < UNIT_LENGTH {
        return Err(EvalError::Config(format!(
            "evaluation window {window} frames is shorter than one {UNIT_LENGTH}-frame unit"
        )));
    }
    let mm = options.multimodality.map(|m| MultiModalityOptions {
        texts: m.texts.min(n),
        repeats: m.repeats,
    });
    if let Some(m) = mm {
        if m.repeats <= MM_TIMES || m.texts == 0 {
            return Err(EvalError::Config(format!(
                "MultiModality needs ≥ 1 text and more than {MM_TIMES} repeats, got {} × {}",
                m.texts, m.repeats
            )));
        }
    }
    let per_model = n + mm.map_or(0, |m| m.texts * m.repeats);
    let mut ctx = Context {
        set,
        evaluator,
        options,
        done: 0,
        total: options.replications * (2 * n + models.len() * per_model),
    };
    let mut real_values = RowValues::default();
    let mut model_values = vec![RowValues::default(); models.len()];
    for r in 0..options.replications {
        let rep_seed = options.seed.wrapping_add(r as u64);
        let mut rng = ChaCha8Rng::seed_from_u64(rep_seed);
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut rng);
        let stage = |what: &str| format!("replication {}/{}: {what}", r + 1, options.replications);
        let gt = draw(set, &order, window, &mut rng)?;
        let gt_motion = ctx.motions(&gt.features, "ground-truth motions")?;
        let gt_text = ctx.texts(&gt.picks, "ground-truth captions")?;
        ctx.tick(n, stage("ground truth"), progress)?;
        let second = draw(set, &order, window, &mut rng)?;
        let real_motion = ctx.motions(&second.features, "real motions (second draw)")?;
        let real_text = ctx.texts(&second.picks, "real captions (second draw)")?;
        let real = evaluate_t2m(
            T2mInputs {
                gt_motion: &gt_motion,
                gen_text: &real_text,
                gen_motion: &real_motion,
                mm_motion: None,
            },
            &ctx.t2m_options(n / T2M_BATCH_SIZE * T2M_BATCH_SIZE, rep_seed),
        )?;
        record(
            &mut real_values,
            real,
            status_of(&gt.joints, &second.joints)?,
        );
        ctx.tick(n, stage("real row"), progress)?;
        let lengths: Vec<usize> = gt.features.iter().map(Features::frames).collect();
        for (m, model) in models.iter().enumerate() {
            let prompts: Vec<&str> = gt
                .picks
                .iter()
                .map(|&(i, c)| set.clips[i].captions[c].prompt(model.enhanced_prompts))
                .collect();
            let noise_seed = rep_seed.wrapping_mul(1_000_003).wrapping_add(m as u64);
            let generated = model.generator.generate(&prompts, &lengths, noise_seed)?;
            let generated: Vec<Features> = generated
                .into_iter()
                .map(|f| for_evaluator(f, evaluator.pose_dim(), &model.name))
                .collect::<Result<_, _>>()?;
            let joints: Vec<Vec<[Vec3; JOINTS]>> = generated
                .iter()
                .enumerate()
                .map(|(k, f)| joints_of(f, &format!("{} motion {k}", model.name)))
                .collect::<Result<_, _>>()?;
            let gen_motion = ctx.motions(&generated, &format!("motions of {}", model.name))?;
            ctx.tick(n, stage(&model.name), progress)?;
            let mm_motion = match mm {
                None => None,
                Some(mm) => {
                    let rows: Vec<usize> = (0..mm.texts)
                        .flat_map(|t| std::iter::repeat_n(t, mm.repeats))
                        .collect();
                    let p: Vec<&str> = rows.iter().map(|&t| prompts[t]).collect();
                    let l: Vec<usize> = rows.iter().map(|&t| lengths[t]).collect();
                    let repeated = model
                        .generator
                        .generate(&p, &l, noise_seed.wrapping_add(7_919))?
                        .into_iter()
                        .map(|f| for_evaluator(f, evaluator.pose_dim(), &model.name))
                        .collect::<Result<Vec<_>, _>>()?;
                    let emb = ctx.motions(&repeated, "MultiModality motions")?;
                    ctx.tick(
                        rows.len(),
                        stage(&format!("{} MultiModality", model.name)),
                        progress,
                    )?;
                    Some(RepeatedEmbeddings::new(
                        format!("MultiModality motions of {}", model.name),
                        mm.texts,
                        mm.repeats,
                        emb.dim(),
                        emb.as_slice().to_vec(),
                    )?)
                }
            };
            let metrics = evaluate_t2m(
                T2mInputs {
                    gt_motion: &gt_motion,
                    gen_text: &gt_text,
                    gen_motion: &gen_motion,
                    mm_motion: mm_motion.as_ref(),
                },
                &ctx.t2m_options(n / T2M_BATCH_SIZE * T2M_BATCH_SIZE, rep_seed),
            )?;
            record(
                &mut model_values[m],
                metrics,
                status_of(&gt.joints, &joints)?,
            );
        }
    }
    let mut settings = settings;
    settings.clips = n;
    settings.replications = options.replications;
    settings.seed = options.seed;
    settings.window = window;
    settings.r_precision_batch = T2M_BATCH_SIZE;
    settings.diversity_times = options
        .diversity_times
        .min(n / T2M_BATCH_SIZE * T2M_BATCH_SIZE - 1);
    settings.multimodality = mm;
    Ok(EvalReport {
        settings,
        real: row("Real motion", None, None, &real_values)?,
        models: models
            .iter()
            .zip(&model_values)
            .map(|(m, v)| row(&m.name, m.arch.clone(), m.captions.clone(), v))
            .collect::<Result<_, _>>()?,
    })
}

fn row(
    name: &str,
    arch: Option<String>,
    captions: Option<String>,
    v: &RowValues,
) -> Result<MetricRow, EvalError> {
    let stats = |values: Vec<f64>| ReplicationStats::from_values(&values);
    let status = |f: fn(&TsHosLfs) -> f64| stats(v.status.iter().map(f).collect());
    Ok(MetricRow {
        name: name.to_string(),
        arch,
        captions,
        r_precision: ReplicationStats::from_rows(&v.r_precision)?,
        fid: stats(v.fid.clone())?,
        mm_dist: stats(v.mm_dist.clone())?,
        diversity: stats(v.diversity.clone())?,
        multimodality: if v.multimodality.is_empty() {
            None
        } else {
            Some(stats(v.multimodality.clone())?)
        },
        ts: status(|s| s.ts.paired)?,
        hos: status(|s| s.hos.paired)?,
        lfs: status(|s| s.lfs.paired)?,
        ts_pooled: status(|s| s.ts.pooled)?,
        hos_pooled: status(|s| s.hos.pooled)?,
        lfs_pooled: status(|s| s.lfs.pooled)?,
        fid_eps_retries: v.fid_retries,
    })
}
