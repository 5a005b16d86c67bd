//! Errors of BVH reading, writing and retargeting; each names the file (when known) and the line.

use std::fmt;
use std::path::PathBuf;

/// What is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BvhProblem {
    #[error("expected {expected}, found {found:?}")]
    Syntax { expected: String, found: String },
    #[error("file ends early: expected {expected}")]
    UnexpectedEnd { expected: String },
    #[error("not a number: {token:?}")]
    Number { token: String },
    #[error("unknown channel {name:?}")]
    UnknownChannel { name: String },
    #[error("CHANNELS declares {declared} channel(s) but lists {listed}")]
    ChannelDeclaration { declared: usize, listed: usize },
    #[error("frame {frame} has {found} value(s), expected {expected} (one per channel)")]
    ChannelCount {
        frame: usize,
        expected: usize,
        found: usize,
    },
    #[error("Frames: declares {declared} frame(s) but the file has {found}")]
    FrameCount { declared: usize, found: usize },
    #[error("invalid frame time {0} (expected 0.0001 to 10 seconds per frame)")]
    FrameTime(f64),
    #[error("{frames} frames at 20 fps after resampling; at most {max} are accepted")]
    TooManyFrames { frames: usize, max: usize },
    #[error("non-finite value {0}")]
    NonFinite(f32),
    #[error("no joints in HIERARCHY")]
    NoJoints,
    #[error("hierarchy nested deeper than {max} joints (limits::MAX_BVH_DEPTH)")]
    TooDeep { max: usize },
    #[error("hierarchy has more than {max} joints and end sites (limits::MAX_BVH_JOINTS)")]
    TooManyJoints { max: usize },
    #[error("Frames: declares {declared} frames; at most {max} are accepted (limits::MAX_MOTION_FRAMES)")]
    DeclaredFrames { declared: usize, max: usize },
    #[error("{joints} joints × {frames} frames = {product} joint-frames; at most {max} are accepted (limits::MAX_BVH_JOINT_FRAMES)")]
    TooManyJointFrames {
        joints: usize,
        frames: usize,
        product: usize,
        max: usize,
    },
    #[error("joint name {0:?} appears twice")]
    DuplicateJoint(String),
    #[error("cannot map the 22 HumanML3D joints; missing: {}", .0.join(", "))]
    UnknownJoints(Vec<String>),
    #[error("joint {joint:?}: {problem}")]
    Topology { joint: String, problem: String },
    #[error("name map: {0}")]
    NameMap(String),
    #[error("motion has no frames")]
    NoFrames,
    #[error("{0}")]
    Io(String),
}

/// A BVH error with where it happened.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhError {
    pub path: Option<PathBuf>,
    /// 1-based line number.
    pub line: Option<usize>,
    pub problem: BvhProblem,
}

impl BvhError {
    pub fn new(problem: BvhProblem) -> Self {
        Self {
            path: None,
            line: None,
            problem,
        }
    }

    pub fn at(line: usize, problem: BvhProblem) -> Self {
        Self {
            path: None,
            line: Some(line),
            problem,
        }
    }

    /// Attaches the file name.
    pub fn in_file(mut self, path: impl Into<PathBuf>) -> Self {
        self.path = Some(path.into());
        self
    }
}

impl fmt::Display for BvhError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.path, self.line) {
            (Some(p), Some(l)) => write!(f, "{}:{l}: {}", p.display(), self.problem),
            (Some(p), None) => write!(f, "{}: {}", p.display(), self.problem),
            (None, Some(l)) => write!(f, "line {l}: {}", self.problem),
            (None, None) => write!(f, "{}", self.problem),
        }
    }
}

impl std::error::Error for BvhError {}
