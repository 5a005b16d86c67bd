//! The stated limits of every command and library entry point (README "Errors and limits").
//!
//! Each is checked **before** work starts, so an absurd number is a clear error naming the flag or
//! key instead of a runaway allocation, a full disk or a stack overflow (issue #18). They sit in the
//! lowest crate so the readers here, the model and diffusion crates and the CLI share one value;
//! `semboost-cli/tests/limits_documented.rs` checks that the README table states these numbers.
//!
//! The values are generous for real use (HumanML3D clips are ≤ 196 frames, its captions ≤ ~60
//! words, motion-capture BVH rigs have ≤ ~100 joints nested ≤ ~30 deep) and small enough that the
//! worst accepted input fits a 24 GB machine.

/// Most frames of a motion read from a file (`.npy` joints or features, BVH): 2.8 hours at 20 fps,
/// 46 minutes at 120 fps; 200 000 × 22 × 3 floats are 53 MB.
pub const MAX_MOTION_FRAMES: usize = 200_000;

/// Most frames a generated or edited motion may have in all (a long motion's segments together).
pub const MAX_GENERATED_FRAMES: usize = 12_000;

/// Most samples per caption of one `generate` (`--num-samples`).
pub const MAX_SAMPLES: usize = 64;

/// Most motions one `generate` makes in all (captions × samples; they are denoised as one batch).
pub const MAX_MOTIONS: usize = 256;

/// Most denoising steps (`--steps`); also at most the model's own diffusion steps T.
pub const MAX_STEPS: usize = 1000;

/// Most clips `synth` writes (HumanML3D has 14 616; each clip is a few hundred kB on disk).
pub const MAX_SYNTH_CLIPS: usize = 100_000;

/// Deepest joint nesting of a BVH hierarchy (the root is depth 1).
pub const MAX_BVH_DEPTH: usize = 256;

/// Most joints (and end sites) of a BVH hierarchy.
pub const MAX_BVH_JOINTS: usize = 4096;

/// Most joint-frames of a BVH motion (joints × frames, checked from the hierarchy and `Frames:`
/// before the frames are read): 100 joints for 200 000 frames. Every stage after parsing holds
/// a transform per joint-frame, so this bounds the memory of a small file with many joints.
pub const MAX_BVH_JOINT_FRAMES: usize = 20_000_000;

/// Longest caption, in characters (`--text`, prompt files, dataset caption lines).
pub const MAX_CAPTION_CHARS: usize = 10_000;

/// Most captions of one command (`--prompts`, `--text-file`, repeated `--text`).
pub const MAX_CAPTIONS: usize = 100_000;

/// Largest denoiser a config may describe, in parameters, checked from the config before any
/// weight is allocated (the paper's CAMD has 45.8 M; training needs ~4 × its f32 bytes).
pub const MAX_MODEL_PARAMS: u64 = 1_000_000_000;

/// Largest file any reader loads whole into memory (a `.npy`, a checkpoint or pickle, a tokenizer).
pub const MAX_FILE_BYTES: u64 = 4 << 30;

/// Largest text file read whole: a config TOML, a prompts or caption file, a name map, a
/// released `args.json` (a prompts file of `MAX_CAPTIONS` long captions is far smaller).
pub const MAX_TEXT_FILE_BYTES: u64 = 64 << 20;

/// Widest embedding `metrics` accepts (the T2M evaluator's is 512): FID's covariances are D × D.
pub const MAX_EMBEDDING_DIM: usize = 4096;

/// Most worker threads a command may ask for (`bench --threads`, `synth --threads`).
pub const MAX_THREADS: usize = 256;

/// Largest side of a rendered GIF frame or strip panel, in pixels (`render --size`).
pub const MAX_RENDER_SIZE: u32 = 2048;

/// Most keyframes of a strip (`render --panels`).
pub const MAX_RENDER_PANELS: usize = 32;

/// Most frames of a rendered GIF (10 minutes at 20 fps); longer motions are rendered in parts.
pub const MAX_RENDER_FRAMES: usize = 12_000;

/// Largest coordinate of a motion, in metres, any command accepts: beyond it the file is in the
/// wrong unit or corrupt, and a renderer fitted to it would draw a floor of millions of tiles.
pub const MAX_ABS_COORD_M: f32 = 1.0e4;

/// Largest classifier-free guidance scale (`--guidance`; the paper samples at 2.5).
pub const MAX_GUIDANCE: f32 = 20.0;
