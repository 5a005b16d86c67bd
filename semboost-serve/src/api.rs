//! The HTTP routes (README "Serving a web page" documents them):
//!
//! - `GET /`: the page. `GET /api/models`: models, limits, defaults, formats.
//! - `POST /api/generate` (JSON [`GenerateRequest`](crate::request::GenerateRequest)) → 202 and
//!   the job's status, whose `id` the other routes take.
//! - `GET /api/jobs/{id}[?wait=S&since=V | ?wait=S&until=done]`: status; with `wait`, answers at
//!   the next change after version `V`, or once the job is finished, or after `S` seconds, so
//!   pollers need not spin.
//! - `GET /api/jobs/{id}/{sample}/joints.json | joints.npy | motion.bvh | motion.<exporter>`.
//!
//! Every refusal is a 4xx with `{"error": "...", "field": ...}`; a 5xx only when a file cannot
//! be made.

use std::sync::Arc;
use std::time::Duration;

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{DefaultBodyLimit, FromRequest, Path, Query, Request, State};
use axum::http::{header, StatusCode};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use semboost_diffusion::pipeline::GeneratedMotion;
use serde::Deserialize;
use serde_json::{json, Value};

use crate::error::ApiError;
use crate::limits::*;
use crate::queue::{unknown_job, JobState, JobStatus};
use crate::{formats, page, AppState};

/// The router of the page and the API.
pub fn router(state: AppState) -> Router {
    Router::new()
        .route("/", get(|| async { Html(page::INDEX_HTML) }))
        .route("/api/models", get(models))
        .route("/api/generate", post(generate))
        .route("/api/jobs/{id}", get(job))
        .route("/api/jobs/{id}/{sample}/{file}", get(download))
        .fallback(|| async { ApiError::not_found("no such page or API route") })
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .with_state(state)
}

async fn models(State(state): State<AppState>) -> Json<Value> {
    let models: Vec<Value> = state
        .jobs
        .models()
        .iter()
        .map(|m| {
            json!({
                "name": m.name,
                "description": m.description,
                "max_frames": m.limits.max_frames.min(MAX_FRAMES),
                "diffusion_steps": m.limits.diffusion_steps,
            })
        })
        .collect();
    let formats: Vec<&str> = std::iter::once("joints.json")
        .chain(formats::DOWNLOADS.iter().map(|(name, _)| *name))
        .collect();
    Json(json!({
        "models": models,
        "formats": formats,
        "limits": {
            "max_text_chars": MAX_TEXT_CHARS,
            "max_frames": MAX_FRAMES,
            "max_segments": MAX_SEGMENTS,
            "max_long_frames": MAX_LONG_FRAMES,
            "max_samples": MAX_SAMPLES,
            "max_steps": MAX_STEPS,
            "max_guidance": MAX_GUIDANCE,
            "max_queue": MAX_QUEUE,
            "max_kept_jobs": MAX_KEPT_JOBS,
            "max_body_bytes": MAX_BODY_BYTES,
            "max_wait_s": MAX_WAIT_S,
        },
        "defaults": {
            "seconds": DEFAULT_SECONDS,
            "steps": DEFAULT_STEPS,
            "guidance": DEFAULT_GUIDANCE,
            "seed": 0,
            "samples": 1,
        },
    }))
}

async fn generate(State(state): State<AppState>, request: Request) -> Result<Response, ApiError> {
    let body = read_body(request, state.connection_limits.body_read_timeout).await?;
    let request = crate::request::parse(&body)?;
    let valid = state.jobs.validate(&request)?;
    let status = state.jobs.submit(valid)?;
    Ok((StatusCode::ACCEPTED, Json(view(&status))).into_response())
}

/// The request's body, within `MAX_BODY_BYTES` (`413`) and `timeout` (`408`: a client that
/// sends its headers and then holds the body back must not hold a connection forever).
async fn read_body(request: Request, timeout: Duration) -> Result<Bytes, ApiError> {
    match tokio::time::timeout(timeout, Bytes::from_request(request, &())).await {
        Ok(body) => body.map_err(|r: BytesRejection| ApiError::new(r.status(), r.body_text())),
        Err(_) => Err(ApiError::new(
            StatusCode::REQUEST_TIMEOUT,
            format!(
                "the request body did not arrive within {} s",
                timeout.as_secs_f64()
            ),
        )),
    }
}

#[derive(Deserialize)]
struct Poll {
    wait: Option<f64>,
    since: Option<u64>,
    /// `done`: answer only once the job is done or failed (scripts need no progress).
    until: Option<String>,
}

async fn job(
    State(state): State<AppState>,
    Path(id): Path<String>,
    poll: Result<Query<Poll>, QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let id = job_id(&id)?;
    let Query(poll) = poll.map_err(|r| ApiError::field("query", r.body_text()))?;
    let wait = poll.wait.unwrap_or(0.0);
    if !(wait.is_finite() && (0.0..=MAX_WAIT_S).contains(&wait)) {
        return Err(ApiError::field(
            "wait",
            format!("wait is {wait}; expected 0..={MAX_WAIT_S} seconds"),
        ));
    }
    let only_finished = match poll.until.as_deref() {
        None => false,
        Some("done") => true,
        Some(other) => {
            return Err(ApiError::field(
                "until",
                format!("until is {other:?}; the only value is \"done\""),
            ))
        }
    };
    let status = state
        .jobs
        .wait(id, poll.since, only_finished, Duration::from_secs_f64(wait))
        .await
        .ok_or_else(|| unknown_job(id))?;
    Ok(Json(view(&status)))
}

/// A status with the links of its results once it is done.
fn view(status: &JobStatus) -> Value {
    let mut value = serde_json::to_value(status).unwrap_or(Value::Null);
    if status.state == JobState::Done {
        let results: Vec<Value> = (0..status.samples)
            .map(|k| {
                let base = format!("/api/jobs/{}/{k}", status.id);
                let files: serde_json::Map<String, Value> = formats::DOWNLOADS
                    .iter()
                    .map(|(name, format)| {
                        (format.extension().into(), json!(format!("{base}/{name}")))
                    })
                    .collect();
                json!({ "sample": k, "joints": format!("{base}/joints.json"), "files": files })
            })
            .collect();
        value["results"] = json!(results);
    }
    value
}

async fn download(
    State(state): State<AppState>,
    Path((id, sample, file)): Path<(String, String, String)>,
) -> Result<Response, ApiError> {
    let id = job_id(&id)?;
    let sample: usize = sample
        .parse()
        .map_err(|_| ApiError::not_found(format!("sample {sample:?} is not a number")))?;
    let motion = state.jobs.motion(id, sample)?;
    if file == "joints.json" {
        return Ok(Json(formats::joints_json(&motion)).into_response());
    }
    let name = format!("semboost-{id}-{sample}-{file}");
    let format = formats::download_format(&file).ok_or_else(|| {
        ApiError::not_found(format!("no format {file:?} (GET /api/models lists them)"))
    })?;
    let content_type = format.content_type();
    let bytes = blocking(motion, move |m| formats::export(m, format)).await?;
    let disposition = format!("attachment; filename=\"{name}\"");
    Ok((
        [
            (header::CONTENT_TYPE, content_type.to_string()),
            (header::CONTENT_DISPOSITION, disposition),
        ],
        bytes,
    )
        .into_response())
}

/// Runs a CPU-bound export off the async executor.
async fn blocking(
    motion: Arc<GeneratedMotion>,
    make: impl FnOnce(&GeneratedMotion) -> Result<Vec<u8>, String> + Send + 'static,
) -> Result<Vec<u8>, ApiError> {
    let internal = |why: String| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, why);
    tokio::task::spawn_blocking(move || make(&motion))
        .await
        .map_err(|e| internal(e.to_string()))?
        .map_err(internal)
}

fn job_id(id: &str) -> Result<u64, ApiError> {
    id.parse()
        .map_err(|_| ApiError::not_found(format!("job id {id:?} is not a number")))
}
