//! The job table and one worker thread per model.
//!
//! Sampling is CPU-heavy and blocking, so it never runs on the async executor: each model has a
//! dedicated std thread that takes job ids from a channel in FIFO order and runs one at a time.
//! A job lives in the table, not in the request that made it, so a client that disconnects only
//! stops watching; its job, and everyone else's, runs to the end. Finished jobs are kept for
//! download up to [`MAX_KEPT_JOBS`], then the oldest is forgotten, so memory stays bounded.
//!
//! Every change (queued, started, a denoising step, finished) bumps the job's `version` and a
//! `watch` channel, which lets a status poll wait for the next change instead of spinning.

use std::collections::{HashMap, VecDeque};
use std::ops::ControlFlow;
use std::panic::AssertUnwindSafe;
use std::sync::mpsc;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use axum::http::StatusCode;
use semboost_diffusion::pipeline::GeneratedMotion;
use semboost_diffusion::SampleProgress;
use serde::Serialize;
use tokio::sync::watch;

use crate::error::{ApiError, ServeError};
use crate::limits::{MAX_KEPT_JOBS, MAX_QUEUE};
use crate::model::{MotionModel, NamedModel};
use crate::request::{self, GenerateRequest, ModelLimits, ValidRequest};

/// Where a job is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    Queued,
    Running,
    Done,
    Failed,
}

impl JobState {
    pub fn is_finished(self) -> bool {
        matches!(self, Self::Done | Self::Failed)
    }
}

/// A snapshot of one job, as `GET /api/jobs/{id}` reports it.
#[derive(Clone, Debug, Serialize)]
pub struct JobStatus {
    pub id: u64,
    pub checkpoint: String,
    pub state: JobState,
    /// Jobs of the same model ahead of this one, the running one included; only while queued.
    pub position: Option<usize>,
    pub steps_done: usize,
    pub steps_total: usize,
    /// The caption the model is (or was) conditioned on.
    pub text: String,
    pub frames: usize,
    pub samples: usize,
    pub seed: u64,
    pub guidance: f32,
    /// Changes with every state change, step or move up the queue (`?since=` of a poll).
    pub version: u64,
    /// Seconds from submission to now, or to the end once finished.
    pub elapsed_s: f64,
    /// Why a failed job failed.
    pub error: Option<String>,
}

/// One model served: its name, what requests are checked against, and its worker's queue.
pub struct ModelEntry {
    pub name: String,
    pub limits: ModelLimits,
    pub description: String,
    sender: mpsc::Sender<u64>,
}

struct Job {
    request: ValidRequest,
    state: JobState,
    steps_done: usize,
    version: u64,
    motions: Vec<Arc<GeneratedMotion>>,
    error: Option<String>,
    submitted: Instant,
    finished: Option<Instant>,
}

#[derive(Default)]
struct Table {
    next_id: u64,
    jobs: HashMap<u64, Job>,
    /// Finished job ids, oldest first (eviction order).
    finished: VecDeque<u64>,
}

/// The state workers and handlers share.
struct Shared {
    table: Mutex<Table>,
    changed: watch::Sender<u64>,
}

impl Shared {
    /// The table; a worker that panicked while holding it left no half-made change worth
    /// refusing every later request for.
    fn table(&self) -> MutexGuard<'_, Table> {
        self.table.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn notify(&self) {
        self.changed.send_modify(|v| *v = v.wrapping_add(1));
    }

    /// Marks `id` running and bumps every job of its model still waiting (they moved up).
    fn start(&self, id: u64) -> Option<ValidRequest> {
        let request = {
            let mut table = self.table();
            let job = table.jobs.get_mut(&id)?;
            job.state = JobState::Running;
            job.version += 1;
            let request = job.request.clone();
            for other in table.jobs.values_mut() {
                if other.state == JobState::Queued && other.request.checkpoint == request.checkpoint
                {
                    other.version += 1;
                }
            }
            request
        };
        self.notify();
        Some(request)
    }

    fn progress(&self, id: u64, done: usize) {
        if let Some(job) = self.table().jobs.get_mut(&id) {
            job.steps_done = done;
            job.version += 1;
        }
        self.notify();
    }

    fn finish(&self, id: u64, result: Result<Vec<GeneratedMotion>, String>) {
        {
            let mut table = self.table();
            if let Some(job) = table.jobs.get_mut(&id) {
                match result {
                    Ok(motions) => {
                        job.state = JobState::Done;
                        job.motions = motions.into_iter().map(Arc::new).collect();
                    }
                    Err(why) => {
                        job.state = JobState::Failed;
                        job.error = Some(why);
                    }
                }
                job.version += 1;
                job.finished = Some(Instant::now());
                table.finished.push_back(id);
            }
            while table.finished.len() > MAX_KEPT_JOBS {
                if let Some(old) = table.finished.pop_front() {
                    table.jobs.remove(&old);
                }
            }
        }
        self.notify();
    }
}

/// Every model's queue and the jobs of all of them.
pub struct Jobs {
    shared: Arc<Shared>,
    models: Vec<ModelEntry>,
}

impl Jobs {
    /// Starts a worker thread per model (they end when `Jobs` is dropped).
    pub fn start(models: Vec<NamedModel>) -> Result<Self, ServeError> {
        if models.is_empty() {
            return Err(ServeError::NoModels);
        }
        let shared = Arc::new(Shared {
            table: Mutex::new(Table::default()),
            changed: watch::Sender::new(0),
        });
        let mut entries: Vec<ModelEntry> = Vec::with_capacity(models.len());
        for NamedModel { name, model } in models {
            check_name(&name, &entries)?;
            entries.push(spawn_worker(name, model, &shared)?);
        }
        Ok(Self {
            shared,
            models: entries,
        })
    }

    /// The models, in the order they were given (the first is the default).
    pub fn models(&self) -> &[ModelEntry] {
        &self.models
    }

    /// Checks a parsed request against the limits and the model it names.
    pub fn validate(&self, request: &GenerateRequest) -> Result<ValidRequest, ApiError> {
        let default = self.models.first().map_or("", |m| m.name.as_str());
        request::validate(request, default, |name| {
            self.models
                .iter()
                .find(|m| m.name == name)
                .map(|m| m.limits)
        })
    }

    /// Queues `request` on its model; refused with 503 when [`MAX_QUEUE`] are already waiting.
    pub fn submit(&self, request: ValidRequest) -> Result<JobStatus, ApiError> {
        let entry = self
            .models
            .iter()
            .find(|m| m.name == request.checkpoint)
            .ok_or_else(|| ApiError::field("checkpoint", "unknown checkpoint"))?;
        let id = {
            let mut table = self.shared.table();
            let pending = table
                .jobs
                .values()
                .filter(|j| !j.state.is_finished() && j.request.checkpoint == entry.name)
                .count();
            if pending >= MAX_QUEUE {
                return Err(ApiError::new(
                    StatusCode::SERVICE_UNAVAILABLE,
                    format!(
                        "the queue of {:?} is full ({MAX_QUEUE} requests); try again in a few seconds",
                        entry.name
                    ),
                ));
            }
            table.next_id += 1;
            let id = table.next_id;
            table.jobs.insert(id, Job::new(request));
            id
        };
        if entry.sender.send(id).is_err() {
            self.shared
                .finish(id, Err("the model's worker has stopped".into()));
        }
        self.shared.notify();
        self.status(id)
            .ok_or_else(|| ApiError::not_found(format!("job {id} vanished")))
    }

    /// The job's current status, if it is known (queued, running, or among the kept finished).
    pub fn status(&self, id: u64) -> Option<JobStatus> {
        let table = self.shared.table();
        let job = table.jobs.get(&id)?;
        let position = (job.state == JobState::Queued).then(|| {
            table
                .jobs
                .iter()
                .filter(|(other, j)| {
                    **other < id
                        && !j.state.is_finished()
                        && j.request.checkpoint == job.request.checkpoint
                })
                .count()
        });
        Some(job.status(id, position))
    }

    /// Waits up to `timeout` for the job's version to differ from `since` (returns at once if
    /// it already does, or the job is finished); with `only_finished`, for the job to finish.
    pub async fn wait(
        &self,
        id: u64,
        since: Option<u64>,
        only_finished: bool,
        timeout: Duration,
    ) -> Option<JobStatus> {
        let mut changed = self.shared.changed.subscribe();
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            // Subscribed before looking, so a change between the look and the wait is seen.
            let status = self.status(id)?;
            let changed_since = !only_finished && since != Some(status.version);
            if changed_since || status.state.is_finished() {
                return Some(status);
            }
            match tokio::time::timeout_at(deadline, changed.changed()).await {
                Ok(Ok(())) => continue,
                _ => return Some(status),
            }
        }
    }

    /// Sample `sample` of a finished job.
    pub fn motion(&self, id: u64, sample: usize) -> Result<Arc<GeneratedMotion>, ApiError> {
        let table = self.shared.table();
        let job = table.jobs.get(&id).ok_or_else(|| unknown_job(id))?;
        match job.state {
            JobState::Done => job.motions.get(sample).cloned().ok_or_else(|| {
                ApiError::not_found(format!(
                    "job {id} has samples 0..{}, not {sample}",
                    job.motions.len()
                ))
            }),
            JobState::Failed => Err(ApiError::new(
                StatusCode::CONFLICT,
                format!("job {id} failed: {}", job.error.as_deref().unwrap_or("")),
            )),
            _ => Err(ApiError::new(
                StatusCode::CONFLICT,
                format!("job {id} has not finished yet"),
            )),
        }
    }
}

/// 404 for a job id the table does not hold.
pub fn unknown_job(id: u64) -> ApiError {
    ApiError::not_found(format!(
        "no job {id} (unknown, or finished long ago: the last {MAX_KEPT_JOBS} are kept)"
    ))
}

impl Job {
    fn new(request: ValidRequest) -> Self {
        Self {
            request,
            state: JobState::Queued,
            steps_done: 0,
            version: 0,
            motions: Vec::new(),
            error: None,
            submitted: Instant::now(),
            finished: None,
        }
    }

    fn status(&self, id: u64, position: Option<usize>) -> JobStatus {
        let end = self.finished.unwrap_or_else(Instant::now);
        let r = &self.request;
        JobStatus {
            id,
            checkpoint: r.checkpoint.clone(),
            state: self.state,
            position,
            steps_done: self.steps_done,
            steps_total: r.steps_total(),
            // Where several samples came back, they share the caption.
            text: self
                .motions
                .first()
                .map_or_else(|| r.text(), |m| m.text.clone()),
            frames: r.total_frames,
            samples: r.samples,
            seed: r.seed,
            guidance: r.guidance,
            version: self.version,
            elapsed_s: end.duration_since(self.submitted).as_secs_f64(),
            error: self.error.clone(),
        }
    }
}

fn check_name(name: &str, taken: &[ModelEntry]) -> Result<(), ServeError> {
    let why = if name.is_empty() || name.len() > 64 {
        "must have 1 to 64 characters"
    } else if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c))
    {
        "may only use letters, digits, '_', '.' and '-'"
    } else if taken.iter().any(|m| m.name == name) {
        "is given twice"
    } else {
        return Ok(());
    };
    Err(ServeError::ModelName {
        name: name.into(),
        why: why.into(),
    })
}

fn spawn_worker(
    name: String,
    model: Box<dyn MotionModel>,
    shared: &Arc<Shared>,
) -> Result<ModelEntry, ServeError> {
    let limits = ModelLimits {
        max_frames: model.max_frames(),
        diffusion_steps: model.diffusion_steps(),
    };
    let description = model.describe();
    let (sender, receiver) = mpsc::channel();
    let shared = Arc::clone(shared);
    std::thread::Builder::new()
        .name(format!("sample-{name}"))
        .spawn(move || work(model.as_ref(), &receiver, &shared))
        .map_err(|source| ServeError::Worker {
            name: name.clone(),
            source,
        })?;
    Ok(ModelEntry {
        name,
        limits,
        description,
        sender,
    })
}

/// The worker loop: one job at a time until every sender is gone.
fn work(model: &dyn MotionModel, jobs: &mpsc::Receiver<u64>, shared: &Shared) {
    while let Ok(id) = jobs.recv() {
        let Some(request) = shared.start(id) else {
            continue;
        };
        let result = run_job(model, &request, &mut |done| shared.progress(id, done));
        shared.finish(id, result);
    }
}

/// Samples one request; a panic in the model fails this job, not the worker.
fn run_job(
    model: &dyn MotionModel,
    request: &ValidRequest,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<GeneratedMotion>, String> {
    let text = request.text();
    let texts = vec![text.as_str(); request.samples];
    let segments: Vec<(&str, usize)> = request
        .segments
        .iter()
        .map(|s| (s.as_str(), request.frames))
        .collect();
    let sampler = request.sampler(model.diffusion_steps());
    let run = std::panic::catch_unwind(AssertUnwindSafe(|| {
        let mut report = |p: SampleProgress| {
            progress(p.done);
            ControlFlow::Continue(())
        };
        if let Some(targets) = &request.targets {
            // One sample at a time, each with its own seed (as `semboost generate --trajectory`),
            // the steps counted across them.
            (0..request.samples)
                .map(|k| {
                    let seeded = semboost_diffusion::SamplerConfig {
                        seed: sampler.seed + k as u64,
                        ..sampler.clone()
                    };
                    let mut report = |p: SampleProgress| {
                        report(SampleProgress {
                            done: k * request.steps + p.done,
                            ..p
                        })
                    };
                    model.generate_controlled(&text, targets, &seeded, &mut report)
                })
                .collect()
        } else if request.is_long() {
            model
                .generate_long(&segments, &sampler, &mut report)
                .map(|motion| vec![motion])
        } else {
            model.generate(&texts, request.frames, &sampler, &mut report)
        }
    }));
    match run {
        Ok(Ok(motions)) => Ok(motions),
        Ok(Err(e)) => Err(e.to_string()),
        Err(_) => Err("the sampler panicked (a bug: please report it)".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use semboost_diffusion::{DiffusionError, SampleProgress, SamplerConfig};
    use semboost_motion::features::Features;

    /// Answers at once with an empty motion per caption.
    struct Instant0;

    impl MotionModel for Instant0 {
        fn max_frames(&self) -> usize {
            10
        }
        fn diffusion_steps(&self) -> usize {
            10
        }
        fn describe(&self) -> String {
            String::new()
        }
        fn generate(
            &self,
            texts: &[&str],
            frames: usize,
            _: &SamplerConfig,
            _: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
        ) -> Result<Vec<GeneratedMotion>, DiffusionError> {
            Ok(texts
                .iter()
                .map(|t| GeneratedMotion {
                    text: t.to_string(),
                    features: Features::zeros(frames, 263),
                    joints: Vec::new(),
                })
                .collect())
        }
    }

    fn request() -> ValidRequest {
        let body = GenerateRequest {
            text: "walk".into(),
            frames: Some(2),
            steps: Some(2),
            ..Default::default()
        };
        request::validate(&body, "m", |_| {
            Some(ModelLimits {
                max_frames: 10,
                diffusion_steps: 10,
            })
        })
        .unwrap()
    }

    #[test]
    fn the_oldest_finished_jobs_are_forgotten() {
        let jobs = Jobs::start(vec![NamedModel::new("m", Instant0)]).unwrap();
        let finish = |id: u64| {
            while !jobs.status(id).is_some_and(|s| s.state.is_finished()) {
                std::thread::sleep(Duration::from_millis(1));
            }
            id
        };
        // One at a time: more than MAX_QUEUE at once would be refused.
        let ids: Vec<u64> = (0..=MAX_KEPT_JOBS)
            .map(|_| finish(jobs.submit(request()).unwrap().id))
            .collect();
        let last = *ids.last().unwrap();
        assert!(jobs.status(ids[0]).is_none());
        assert_eq!(jobs.status(ids[1]).unwrap().state, JobState::Done);
        assert_eq!(jobs.motion(last, 0).unwrap().text, "walk");
    }

    #[test]
    fn model_names_are_checked() {
        let start = |names: &[&str]| {
            Jobs::start(
                names
                    .iter()
                    .map(|n| NamedModel::new(*n, Instant0))
                    .collect(),
            )
        };
        assert!(start(&["camd", "mdm-1.0_b"]).is_ok());
        assert!(matches!(start(&[]), Err(ServeError::NoModels)));
        for bad in [&["a", "a"][..], &["a b"], &[""], &["x/y"]] {
            assert!(
                matches!(start(bad), Err(ServeError::ModelName { .. })),
                "{bad:?}"
            );
        }
    }
}
