//! The table of bad inputs (issue #18, README "Errors and limits"): one row per case — the
//! command, the input it makes, the exit code and message fragment expected, and the files that
//! must be left untouched. Every case must fail cleanly (exit 1 or 2, never a panic's 101 or an
//! abort), quickly (each has a wall-clock bound), say what was wrong, and leave pre-existing
//! outputs byte for byte as they were.
//!
//! Cases that must succeed with a warning (a lossy step, an ignored option) are in the second
//! table.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use semboost_motion::limits;

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const DEMO_MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");
/// Content of every pre-existing output a case names as untouched.
const PRECIOUS: &[u8] = b"pre-existing output that a failing command must not replace";
/// Every case is refused before real work: far below this.
const CASE_TIME_LIMIT: Duration = Duration::from_secs(60);

/// One bad input.
struct Case {
    name: &'static str,
    /// Arguments; run in a fresh temp dir where `make` wrote its files.
    args: Vec<String>,
    make: fn(&Path),
    /// Expected exit code (1: refused by semboost, 2: refused by the argument parser).
    code: i32,
    /// A fragment of stderr (case-sensitive).
    message: &'static str,
    /// Files created with [`PRECIOUS`] content before the run, compared after it.
    untouched: &'static [&'static str],
}

fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

fn nothing(_: &Path) {}

/// A `.npy` float32 file with any values (NaN included), written by hand so the test does not
/// depend on our writer, which refuses non-finite data.
fn raw_npy(path: &Path, shape: &[usize], values: &[f32]) {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_text}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    for v in values {
        bytes.extend(v.to_le_bytes());
    }
    std::fs::write(path, bytes).unwrap();
}

/// A standing pose repeated: plausible joints (metres) for `frames` frames.
fn joints_values(frames: usize) -> Vec<f32> {
    use semboost_motion::skeleton::{PARENTS, TARGET_OFFSETS};
    let mut joints = [[0.0f32, 0.95, 0.0]; 22];
    for j in 1..22 {
        let parent = joints[PARENTS[j] as usize];
        joints[j] = std::array::from_fn(|k| parent[k] + TARGET_OFFSETS[j][k]);
    }
    let pose: Vec<f32> = joints.iter().flatten().copied().collect();
    pose.iter().copied().cycle().take(frames * 66).collect()
}

fn joints_file(dir: &Path, name: &str, frames: usize) {
    raw_npy(&dir.join(name), &[frames, 22, 3], &joints_values(frames));
}

/// A one-joint-chain BVH nested `depth` joints deep.
fn deep_bvh(depth: usize) -> String {
    let mut s = String::from("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    for i in 0..depth {
        s.push_str(&format!(
            "JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        ));
    }
    s.push_str("End Site\n{\nOFFSET 0 1 0\n}\n");
    for _ in 0..=depth {
        s.push_str("}\n");
    }
    s.push_str("MOTION\nFrames: 0\nFrame Time: 0.05\n");
    s
}

/// A root with `joints` channel-less children and `frames` declared frames: few bytes, many
/// joint-frames.
fn wide_bvh(joints: usize, frames: usize) -> String {
    let mut s = String::from(
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n",
    );
    for i in 0..joints - 1 {
        s.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n}}\n"));
    }
    s.push_str(&format!("}}\nMOTION\nFrames: {frames}\nFrame Time: 0.05\n"));
    for _ in 0..frames {
        s.push_str("0 0 0\n");
    }
    s
}

/// A valid 22-joint BVH of `frames` frames at `frame_time`, exported by semboost itself.
fn exported_bvh(dir: &Path, name: &str, frames: usize) {
    joints_file(dir, "pose.npy", frames);
    let out = Command::new(BIN)
        .current_dir(dir)
        .args(["bvh", "export", "--joints", "pose.npy", "--out", name])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn with_frame_time(dir: &Path, name: &str, frame_time: &str) {
    exported_bvh(dir, "src.bvh", 10);
    let text = std::fs::read_to_string(dir.join("src.bvh")).unwrap();
    let line = text.lines().find(|l| l.starts_with("Frame Time")).unwrap();
    let text = text.replace(line, &format!("Frame Time: {frame_time}"));
    std::fs::write(dir.join(name), text).unwrap();
}

fn huge_model_config(dir: &Path) {
    std::fs::write(
        dir.join("huge.toml"),
        "[model]\narch = \"camd\"\nlatent_dim = 65536\nnum_layers = 64\n",
    )
    .unwrap();
}

fn demo_copy_with_zero_std(dir: &Path) {
    let model = dir.join("model");
    std::fs::create_dir(&model).unwrap();
    for entry in std::fs::read_dir(DEMO_MODEL).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), model.join(entry.file_name())).unwrap();
    }
    let mut std = vec![1.0f32; 263];
    std[7] = 0.0;
    raw_npy(&model.join("std.npy"), &[263], &std);
}

const MDM_FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../testdata/reference/denoisers/mdm"
);

/// A copy of the MDM reference fixture in `dir/fx` whose input `name` is replaced.
fn fixture_with(dir: &Path, name: &str, dtype: safetensors::Dtype, shape: &[usize], data: &[u8]) {
    use safetensors::tensor::{SafeTensors, TensorView};
    let fx = dir.join("fx");
    std::fs::create_dir(&fx).unwrap();
    for entry in std::fs::read_dir(MDM_FIXTURE).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), fx.join(entry.file_name())).unwrap();
    }
    let bytes = std::fs::read(fx.join("inputs.safetensors")).unwrap();
    let inputs = SafeTensors::deserialize(&bytes).unwrap();
    let mut tensors: Vec<(String, TensorView<'_>)> = inputs
        .tensors()
        .into_iter()
        .filter(|(n, _)| n != name)
        .collect();
    tensors.push((
        name.to_string(),
        TensorView::new(dtype, shape.to_vec(), data).unwrap(),
    ));
    let out = safetensors::serialize(tensors, None).unwrap();
    std::fs::write(fx.join("inputs.safetensors"), out).unwrap();
}

/// `import mdm` of the released-format fixture (testdata/released) into `out`.
fn released_import_into(out: &str) -> Vec<String> {
    let released = concat!(env!("CARGO_MANIFEST_DIR"), "/../testdata/released");
    let file = |name: &str| format!("{released}/{name}");
    vec![
        "import".into(),
        "mdm".into(),
        "--weights".into(),
        file("denoisers/mdm_text64.pt"),
        "--config".into(),
        file("args_mdm.json"),
        "--clip".into(),
        file("clip/tiny_state_dict.pt"),
        "--mean".into(),
        file("Mean.npy"),
        "--std".into(),
        file("Std.npy"),
        "--out".into(),
        out.into(),
    ]
}

fn i64_bytes(values: &[i64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn bad_cases() -> Vec<Case> {
    let too_many_samples = (limits::MAX_SAMPLES + 1).to_string();
    let too_many_steps = (limits::MAX_STEPS + 1).to_string();
    let too_many_clips = (limits::MAX_SYNTH_CLIPS + 1).to_string();
    let too_many_panels = (limits::MAX_RENDER_PANELS + 1).to_string();
    let long_caption = "walk ".repeat(limits::MAX_CAPTION_CHARS / 5 + 1);
    vec![
        // --- crashes ---------------------------------------------------------------------
        Case {
            // This test binary is built without `cuda` (CI cannot link burn's CUDA backend); a
            // cuda build without a driver is refused by semboost_model::backend's checks.
            name: "--device cuda in a build without the cuda feature",
            args: args(&[
                "--device",
                "cuda:1",
                "generate",
                "--text",
                "a person walks",
                "--out",
                "keep.npy",
            ]),
            make: nothing,
            code: 1,
            message: "--device cuda:1",
            untouched: &["keep.npy"],
        },
        Case {
            name: "--device with a bad CUDA index",
            args: args(&[
                "--device",
                "cuda:x",
                "generate",
                "--text",
                "a person walks",
                "--out",
                "m.npy",
            ]),
            make: nothing,
            code: 2,
            message: "cuda or cuda:N",
            untouched: &[],
        },
        Case {
            name: "bvh nested far deeper than MAX_BVH_DEPTH",
            args: args(&["bvh", "import", "deep.bvh", "--out", "keep.npy"]),
            make: |d| std::fs::write(d.join("deep.bvh"), deep_bvh(30_000)).unwrap(),
            code: 1,
            message: "deep.bvh",
            untouched: &["keep.npy"],
        },
        Case {
            name: "render of a bvh nested far too deep",
            args: args(&["render", "deep.bvh", "--out", "keep.gif"]),
            make: |d| std::fs::write(d.join("deep.bvh"), deep_bvh(30_000)).unwrap(),
            code: 1,
            message: "deep.bvh",
            untouched: &["keep.gif"],
        },
        Case {
            name: "--num-samples that overflows usize arithmetic",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--num-samples",
                "18446744073709551615",
                "--out",
                "keep.npy",
            ]),
            make: nothing,
            code: 1,
            message: "--num-samples must be between 1 and",
            untouched: &["keep.npy"],
        },
        Case {
            name: "model config far beyond MAX_MODEL_PARAMS (model-info)",
            args: args(&["model-info", "--config", "huge.toml"]),
            make: huge_model_config,
            code: 1,
            message: "parameters",
            untouched: &[],
        },
        Case {
            name: "generate --length beyond the model's window",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--length",
                "6000",
                "--out",
                "keep.npy",
            ]),
            make: nothing,
            code: 1,
            message: "outside 1..=",
            untouched: &["keep.npy"],
        },
        Case {
            name: "generate --length 0",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--length",
                "0",
                "--out",
                "keep.npy",
            ]),
            make: nothing,
            code: 1,
            message: "length 0 frames",
            untouched: &["keep.npy"],
        },
        Case {
            name: "forward: timestep beyond the embedding table",
            args: args(&["forward", "--fixture", "fx", "--out", "keep.safetensors"]),
            make: |d| {
                fixture_with(
                    d,
                    "timesteps",
                    safetensors::Dtype::I64,
                    &[2],
                    &i64_bytes(&[6000, 1]),
                )
            },
            code: 1,
            message: "invalid input `timesteps`: 6000 is outside 0..5000",
            untouched: &["keep.safetensors"],
        },
        Case {
            name: "forward: a batch of 3 timesteps for 2 motions",
            args: args(&["forward", "--fixture", "fx", "--out", "keep.safetensors"]),
            make: |d| {
                fixture_with(
                    d,
                    "timesteps",
                    safetensors::Dtype::I64,
                    &[3],
                    &i64_bytes(&[1, 2, 3]),
                )
            },
            code: 1,
            message: "3 values for a batch of 2",
            untouched: &["keep.safetensors"],
        },
        Case {
            name: "forward: x_t of the wrong width",
            args: args(&["forward", "--fixture", "fx", "--out", "keep.safetensors"]),
            make: |d| {
                fixture_with(
                    d,
                    "x_t",
                    safetensors::Dtype::F32,
                    &[2, 196, 262],
                    &vec![0u8; 2 * 196 * 262 * 4],
                )
            },
            code: 1,
            message: "invalid input `x_t`",
            untouched: &["keep.safetensors"],
        },
        Case {
            name: "forward: x_t of 6000 frames",
            args: args(&["forward", "--fixture", "fx", "--out", "keep.safetensors"]),
            make: |d| {
                fixture_with(
                    d,
                    "x_t",
                    safetensors::Dtype::F32,
                    &[2, 6000, 263],
                    &vec![0u8; 2 * 6000 * 263 * 4],
                )
            },
            code: 1,
            message: "invalid input `x_t`",
            untouched: &["keep.safetensors"],
        },
        // --- runaway work ----------------------------------------------------------------
        Case {
            name: "--num-samples one past MAX_SAMPLES",
            args: vec![
                "generate".into(),
                "--text".into(),
                "a person walks".into(),
                "--num-samples".into(),
                too_many_samples,
                "--out".into(),
                "keep.npy".into(),
            ],
            make: nothing,
            code: 1,
            message: "--num-samples must be between 1 and",
            untouched: &["keep.npy"],
        },
        Case {
            name: "captions × samples beyond MAX_MOTIONS",
            args: args(&[
                "generate",
                "--prompts",
                "many.txt",
                "--num-samples",
                "64",
                "--out",
                "keep.npy",
            ]),
            make: |d| std::fs::write(d.join("many.txt"), "a person walks\n".repeat(5)).unwrap(),
            code: 1,
            message: "motions; one generate makes at most",
            untouched: &["keep.npy"],
        },
        Case {
            name: "--steps beyond MAX_STEPS",
            args: vec![
                "generate".into(),
                "--text".into(),
                "a person walks".into(),
                "--steps".into(),
                too_many_steps,
                "--out".into(),
                "keep.npy".into(),
            ],
            make: nothing,
            code: 1,
            message: "--steps must be between 1 and",
            untouched: &["keep.npy"],
        },
        Case {
            name: "--guidance NaN",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--guidance",
                "NaN",
                "--out",
                "keep.npy",
            ]),
            make: nothing,
            code: 1,
            message: "--guidance must be between 0 and",
            untouched: &["keep.npy"],
        },
        Case {
            name: "synth --clips u64::MAX",
            args: args(&["synth", "--clips", "18446744073709551615", "--out", "ds"]),
            make: nothing,
            code: 1,
            message: "--clips must be between 1 and",
            untouched: &[],
        },
        Case {
            name: "synth --clips one past MAX_SYNTH_CLIPS",
            args: vec![
                "synth".into(),
                "--clips".into(),
                too_many_clips,
                "--out".into(),
                "ds".into(),
            ],
            make: nothing,
            code: 1,
            message: "--clips must be between 1 and",
            untouched: &[],
        },
        Case {
            name: "render of a motion with huge coordinates",
            args: args(&["render", "far.npy", "--out", "keep.gif"]),
            make: |d| {
                let mut v = joints_values(20);
                v[5] = 5.0e7;
                raw_npy(&d.join("far.npy"), &[20, 22, 3], &v);
            },
            code: 1,
            message: "far.npy",
            untouched: &["keep.gif"],
        },
        Case {
            name: "render --panels beyond MAX_RENDER_PANELS",
            args: vec![
                "render".into(),
                "j.npy".into(),
                "--strip".into(),
                "keep.png".into(),
                "--panels".into(),
                too_many_panels,
            ],
            make: |d| joints_file(d, "j.npy", 20),
            code: 1,
            message: "--panels must be between 1 and",
            untouched: &["keep.png"],
        },
        Case {
            name: "bvh frame time 1e30",
            args: args(&["bvh", "import", "slow.bvh", "--out", "keep.npy"]),
            make: |d| with_frame_time(d, "slow.bvh", "1e30"),
            code: 1,
            message: "invalid frame time",
            untouched: &["keep.npy"],
        },
        // --- outputs destroyed by a command that then fails ---------------------------------
        Case {
            name: "bvh import: second output in a missing folder",
            args: args(&[
                "bvh",
                "import",
                "ok.bvh",
                "--out",
                "keep.npy",
                "--rotations",
                "nodir/r.npy",
            ]),
            make: |d| exported_bvh(d, "ok.bvh", 10),
            code: 1,
            message: "nodir",
            untouched: &["keep.npy"],
        },
        Case {
            name: "generate: second output in a missing folder",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--steps",
                "2",
                "--out",
                "keep.npy",
                "--out",
                "nodir/x.gif",
            ]),
            make: nothing,
            code: 1,
            message: "nodir",
            untouched: &["keep.npy"],
        },
        Case {
            name: "render: strip in a missing folder",
            args: args(&[
                "render",
                "j.npy",
                "--out",
                "keep.gif",
                "--strip",
                "nodir/s.png",
            ]),
            make: |d| joints_file(d, "j.npy", 20),
            code: 1,
            message: "nodir",
            untouched: &["keep.gif"],
        },
        Case {
            name: "generate: the same output twice",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--steps",
                "2",
                "--out",
                "keep.npy",
                "--out",
                "keep.npy",
            ]),
            make: nothing,
            code: 1,
            message: "given for two outputs",
            untouched: &["keep.npy"],
        },
        Case {
            name: "encode: word output in a missing folder",
            args: args(&[
                "encode",
                "--text-encoder",
                "learned",
                "--text-weights",
                DEMO_MODEL,
                "--text",
                "a person walks",
                "--out",
                "keep.npy",
                "--words",
                "nodir/w.npy",
            ]),
            make: nothing,
            code: 1,
            message: "nodir",
            untouched: &["keep.npy"],
        },
        // --- silently wrong results --------------------------------------------------------
        Case {
            name: "bvh export with all-zero quaternions",
            args: args(&[
                "bvh",
                "export",
                "--joints",
                "j.npy",
                "--rotations",
                "zero.npy",
                "--out",
                "keep.bvh",
            ]),
            make: |d| {
                joints_file(d, "j.npy", 10);
                raw_npy(&d.join("zero.npy"), &[10, 22, 4], &[0.0; 10 * 22 * 4]);
            },
            code: 1,
            message: "quaternion norm",
            untouched: &["keep.bvh"],
        },
        Case {
            name: "bvh export of 0 frames",
            args: args(&[
                "bvh",
                "export",
                "--joints",
                "empty.npy",
                "--out",
                "keep.bvh",
            ]),
            make: |d| raw_npy(&d.join("empty.npy"), &[0, 22, 3], &[]),
            code: 1,
            message: "1..=200000 frames",
            untouched: &["keep.bvh"],
        },
        Case {
            name: "joints holding NaN",
            args: args(&["render", "nan.npy", "--out", "keep.gif"]),
            make: |d| {
                let mut v = joints_values(10);
                v[3] = f32::NAN;
                raw_npy(&d.join("nan.npy"), &[10, 22, 3], &v);
            },
            code: 1,
            message: "nan.npy: non-finite value",
            untouched: &["keep.gif"],
        },
        Case {
            name: "checkpoint with a std of 0",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--checkpoint",
                "model",
                "--steps",
                "2",
                "--out",
                "keep.npy",
            ]),
            make: demo_copy_with_zero_std,
            code: 1,
            message: "std of feature 7 is 0",
            untouched: &["keep.npy"],
        },
        Case {
            name: "caption longer than MAX_CAPTION_CHARS",
            args: vec![
                "generate".into(),
                "--text".into(),
                long_caption,
                "--steps".into(),
                "2".into(),
                "--out".into(),
                "keep.npy".into(),
            ],
            make: nothing,
            code: 1,
            message: "characters; at most",
            untouched: &["keep.npy"],
        },
        Case {
            name: "prompts file of blank lines",
            args: args(&["generate", "--prompts", "blank.txt", "--out", "keep.npy"]),
            make: |d| std::fs::write(d.join("blank.txt"), "\n  \n\n").unwrap(),
            code: 1,
            message: "blank.txt",
            untouched: &["keep.npy"],
        },
        Case {
            name: "enhance --dataset with a NaN feature file",
            args: args(&["enhance", "--dataset", "ds", "--out", "enhanced"]),
            make: |d| {
                let out = Command::new(BIN)
                    .current_dir(d)
                    .args(["synth", "--clips", "3", "--out", "ds"])
                    .output()
                    .unwrap();
                assert!(
                    out.status.success(),
                    "{}",
                    String::from_utf8_lossy(&out.stderr)
                );
                let mut v = vec![0.0f32; 60 * 263];
                v[100] = f32::NAN;
                raw_npy(&d.join("ds/new_joint_vecs/000001.npy"), &[60, 263], &v);
            },
            code: 1,
            message: "000001.npy",
            untouched: &[],
        },
        // --- outputs that would replace what the user has (issue #39) -------------------------
        Case {
            name: "render IN.npy --out IN.npy (a GIF over the joints)",
            args: args(&["render", "in.npy", "--out", "in.npy"]),
            make: nothing,
            code: 1,
            message: "--out writes .gif, but the path ends in \".npy\"",
            untouched: &["in.npy"],
        },
        Case {
            name: "bvh import B.bvh --out B.bvh (.npy over the BVH)",
            args: args(&["bvh", "import", "in.bvh", "--out", "in.bvh"]),
            make: nothing,
            code: 1,
            message: "--out writes .npy",
            untouched: &["in.bvh"],
        },
        Case {
            name: "features --out f.gif (a format the extension does not say)",
            args: args(&["features", "--joints", "j.npy", "--out", "f.gif"]),
            make: |d| joints_file(d, "j.npy", 10),
            code: 1,
            message: "--out writes .npy",
            untouched: &["f.gif"],
        },
        Case {
            name: "joints --features F --out F (an output that is the input)",
            args: args(&["joints", "--features", "keep.npy", "--out", "./keep.npy"]),
            make: nothing,
            code: 1,
            message: "is also the input",
            untouched: &["keep.npy"],
        },
        Case {
            name: "joints --out through a hard link to the input",
            args: args(&["joints", "--features", "f.npy", "--out", "link.npy"]),
            make: |d| {
                raw_npy(&d.join("f.npy"), &[2, 263], &[0.5; 2 * 263]);
                std::fs::hard_link(d.join("f.npy"), d.join("link.npy")).unwrap();
            },
            code: 1,
            message: "is also the input",
            untouched: &[],
        },
        Case {
            name: "edit --input M --out M",
            args: args(&[
                "edit",
                "--input",
                "keep.npy",
                "--keep-frames",
                "0-10",
                "--text",
                "a person waves",
                "--out",
                "keep.npy",
            ]),
            make: nothing,
            code: 1,
            message: "is also the input",
            untouched: &["keep.npy"],
        },
        Case {
            name: "generate --out t.npy --out ./t.npy (one file, two spellings)",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--out",
                "t.npy",
                "--out",
                "./t.npy",
            ]),
            make: nothing,
            code: 1,
            message: "given for two outputs of one command",
            untouched: &["t.npy"],
        },
        Case {
            name: "generate --out t.npy --out t.npy is refused before sampling",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--steps",
                "1000",
                "--out",
                "t.npy",
                "--out",
                "t.npy",
            ]),
            make: nothing,
            code: 1,
            message: "given for two outputs of one command",
            untouched: &["t.npy"],
        },
        Case {
            name: "import --out a folder that holds a config.toml and the user's files",
            args: released_import_into("project"),
            make: |d| std::fs::create_dir_all(d.join("project/src")).unwrap(),
            code: 1,
            message: "semboost did not write there (src/main.rs)",
            untouched: &["project/config.toml", "project/src/main.rs"],
        },
        Case {
            name: "evaluator train --out a regular file (was moved to a hidden .old file)",
            args: args(&[
                "evaluator",
                "train",
                "--dataset",
                "ds",
                "--out",
                "evaluator",
            ]),
            make: nothing,
            code: 1,
            message: "is a file, expected a directory",
            untouched: &["evaluator"],
        },
        Case {
            name: "evaluator train --out a directory holding the user's files",
            args: args(&["evaluator", "train", "--dataset", "ds", "--out", "mine"]),
            make: |d| std::fs::create_dir_all(d.join("mine/sub")).unwrap(),
            code: 1,
            message: "semboost did not write there",
            untouched: &["mine/notes.txt", "mine/sub/evaluator.bpk"],
        },
        // --- runaway work from small inputs (issue #39) --------------------------------------
        Case {
            name: "bvh with thousands of joints × many frames (MAX_BVH_JOINT_FRAMES)",
            args: args(&["bvh", "import", "wide.bvh", "--out", "keep.npy"]),
            make: |d| std::fs::write(d.join("wide.bvh"), wide_bvh(4000, 10_000)).unwrap(),
            code: 1,
            message: "limits::MAX_BVH_JOINT_FRAMES",
            untouched: &["keep.npy"],
        },
        Case {
            name: "metrics on 20000-wide embeddings (MAX_EMBEDDING_DIM)",
            args: args(&[
                "metrics",
                "--gt-motion",
                "e.npy",
                "--gen-motion",
                "e.npy",
                "--gen-text",
                "e.npy",
            ]),
            make: |d| raw_npy(&d.join("e.npy"), &[4, 20_000], &vec![0.5; 4 * 20_000]),
            code: 1,
            message: "limits::MAX_EMBEDDING_DIM",
            untouched: &[],
        },
        Case {
            name: "--config /dev/zero (MAX_TEXT_FILE_BYTES)",
            args: args(&["model-info", "--config", "/dev/zero"]),
            make: nothing,
            code: 1,
            message: "limits::MAX_TEXT_FILE_BYTES",
            untouched: &[],
        },
        Case {
            name: "train --config /dev/zero",
            args: args(&["train", "--config", "/dev/zero", "--out", "run"]),
            make: nothing,
            code: 1,
            message: "limits::MAX_TEXT_FILE_BYTES",
            untouched: &[],
        },
        Case {
            name: "generate --prompts /dev/zero",
            args: args(&["generate", "--prompts", "/dev/zero", "--out", "keep.npy"]),
            make: nothing,
            code: 1,
            message: "limits::MAX_TEXT_FILE_BYTES",
            untouched: &["keep.npy"],
        },
        Case {
            name: "bench --threads 100000 (MAX_THREADS)",
            args: args(&["bench", "--threads", "100000"]),
            make: nothing,
            code: 1,
            message: "limits::MAX_THREADS",
            untouched: &[],
        },
        // --- silence (issue #39) --------------------------------------------------------------
        Case {
            name: "all-zero 263 features",
            args: args(&["joints", "--features", "zeros.npy", "--out", "keep.npy"]),
            make: |d| raw_npy(&d.join("zeros.npy"), &[30, 263], &[0.0; 30 * 263]),
            code: 1,
            message: "every joint would sit on the pelvis",
            untouched: &["keep.npy"],
        },
        // --- unclear errors ------------------------------------------------------------------
        Case {
            name: "a missing input file is named once",
            args: args(&["render", "missing.npy", "--out", "keep.gif"]),
            make: nothing,
            code: 1,
            message: "missing.npy",
            untouched: &["keep.gif"],
        },
        Case {
            name: "a BOM-prefixed BVH is read (its error is about the motion, not the BOM)",
            args: args(&["bvh", "import", "bom.bvh", "--out", "keep.npy"]),
            make: |d| {
                exported_bvh(d, "src.bvh", 10);
                let text = std::fs::read_to_string(d.join("src.bvh")).unwrap();
                // Cut the last frame line: a frame-count error proves the BOM was skipped.
                let cut = text.trim_end().rsplit_once('\n').unwrap().0;
                std::fs::write(d.join("bom.bvh"), format!("\u{feff}{cut}\n")).unwrap();
            },
            code: 1,
            message: "declares 10 frame(s) but the file has 9",
            untouched: &["keep.npy"],
        },
        Case {
            name: "unknown flag",
            args: args(&["generate", "--txt", "a person walks"]),
            make: nothing,
            code: 2,
            message: "--txt",
            untouched: &[],
        },
        // --- spatial control (issue #40) ---------------------------------------------------
        Case {
            name: "--trajectory of the wrong shape",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--trajectory",
                "path.npy",
                "--out",
                "keep.npy",
            ]),
            make: |d| raw_npy(&d.join("path.npy"), &[10, 4], &[0.0; 40]),
            code: 1,
            message: "path.npy: a trajectory is (T, 2) pelvis x/z or (T, 3) x/y/z",
            untouched: &["keep.npy"],
        },
        Case {
            name: "--control with a target missing its z",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--control",
                "c.npy",
                "--out",
                "keep.npy",
            ]),
            make: |d| {
                let mut v = vec![f32::NAN; 2 * 22 * 3];
                v[0] = 0.5;
                raw_npy(&d.join("c.npy"), &[2, 22, 3], &v)
            },
            code: 1,
            message: "frame 0, joint pelvis: a target has finite x and z",
            untouched: &["keep.npy"],
        },
        Case {
            name: "--trajectory faster than a sprinter",
            args: args(&[
                "generate",
                "--text",
                "a person runs",
                "--trajectory",
                "p.npy",
                "--out",
                "keep.npy",
            ]),
            make: |d| {
                raw_npy(
                    &d.join("p.npy"),
                    &[3, 2],
                    &[0.0, 0.0, f32::NAN, f32::NAN, 0.0, 9.0],
                )
            },
            code: 1,
            message: "between its targets at frames 0 and 2",
            untouched: &["keep.npy"],
        },
        Case {
            name: "edit keep range beyond the input's frames",
            args: args(&[
                "edit",
                "--input",
                "j.npy",
                "--keep-frames",
                "0-50",
                "--text",
                "a person waves",
                "--out",
                "keep.npy",
            ]),
            make: |d| raw_npy(&d.join("j.npy"), &[20, 22, 3], &[0.1; 20 * 66]),
            code: 1,
            message: "keep range 0-50 is empty or outside the input's frames 0-20",
            untouched: &["keep.npy"],
        },
    ]
}

fn run_in(dir: &Path, args: &[String]) -> (Output, Duration) {
    let start = Instant::now();
    let output = Command::new(BIN)
        .current_dir(dir)
        .args(args)
        .env_remove("SEMBOOST_MODEL_DIR")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    (output, start.elapsed())
}

#[test]
fn every_bad_input_is_a_clean_error_that_touches_nothing() {
    let mut failures = Vec::new();
    for case in bad_cases() {
        let dir = tempfile::tempdir().unwrap();
        (case.make)(dir.path());
        for file in case.untouched {
            std::fs::write(dir.path().join(file), PRECIOUS).unwrap();
        }
        let (out, took) = run_in(dir.path(), &case.args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let mut problems = Vec::new();
        if out.status.code() != Some(case.code) {
            problems.push(format!(
                "exit {:?}, expected {}",
                out.status.code(),
                case.code
            ));
        }
        if !stderr.contains(case.message) {
            problems.push(format!("stderr lacks {:?}", case.message));
        }
        if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
            problems.push("panicked".into());
        }
        if took > CASE_TIME_LIMIT {
            problems.push(format!("took {took:?}"));
        }
        for file in case.untouched {
            if std::fs::read(dir.path().join(file)).ok().as_deref() != Some(PRECIOUS) {
                problems.push(format!("{file} was replaced"));
            }
        }
        let leftovers: Vec<String> = walk(dir.path())
            .into_iter()
            .filter(|name| name.contains(".partial-") || name.contains(".tmp-"))
            .collect();
        if !leftovers.is_empty() {
            problems.push(format!("temporary files left: {leftovers:?}"));
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{}: {}\n    stderr: {}",
                case.name,
                problems.join("; "),
                stderr.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} case(s) failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

fn walk(dir: &Path) -> Vec<String> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        names.push(entry.file_name().to_string_lossy().into_owned());
        if path.is_dir() {
            names.extend(walk(&path));
        }
    }
    names
}

/// A lossy step or an ignored option: the command succeeds and says so on stderr.
struct WarnCase {
    name: &'static str,
    args: Vec<String>,
    make: fn(&Path),
    warning: &'static str,
}

#[test]
fn lossy_steps_and_ignored_options_are_warned_about() {
    // 7 words a repeat: 98 words, beyond the shipped encoder's 64 tokens.
    let long_caption = "a person walks forward slowly and then ".repeat(14);
    let cases = vec![
        WarnCase {
            name: "caption truncated to the encoder's tokens",
            args: vec![
                "generate".into(),
                "--text".into(),
                long_caption,
                "--steps".into(),
                "2".into(),
                "--out".into(),
                "m.npy".into(),
            ],
            make: nothing,
            warning: "truncated to the encoder's",
        },
        WarnCase {
            name: "--eta with ddpm",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--steps",
                "2",
                "--sampler",
                "ddpm",
                "--eta",
                "0.5",
                "--out",
                "m.npy",
            ]),
            make: nothing,
            warning: "--eta applies to --sampler ddim",
        },
        WarnCase {
            name: "--features without a .npy output",
            args: args(&[
                "generate",
                "--text",
                "a person walks",
                "--steps",
                "2",
                "--features",
                "--out",
                "m.bvh",
            ]),
            make: nothing,
            warning: "--features applies to .npy outputs",
        },
        WarnCase {
            name: "bvh export --girdles with given rotations",
            args: args(&[
                "bvh",
                "export",
                "--joints",
                "j.npy",
                "--rotations",
                "r.npy",
                "--girdles",
                "per-bone",
                "--out",
                "m.bvh",
            ]),
            make: |d| {
                joints_file(d, "j.npy", 4);
                let identity: Vec<f32> = [1.0, 0.0, 0.0, 0.0].repeat(4 * 22);
                raw_npy(&d.join("r.npy"), &[4, 22, 4], &identity);
            },
            warning: "--girdles applies to rotations fitted",
        },
        WarnCase {
            name: "a caption with no word the encoder knows",
            args: args(&[
                "generate", "--text", "!!! ???", "--steps", "2", "--out", "m.npy",
            ]),
            make: nothing,
            warning: "has no word the model's vocabulary knows",
        },
        WarnCase {
            name: "--panels without --strip",
            args: args(&[
                "render", "j.npy", "--out", "m.gif", "--panels", "3", "--size", "96",
            ]),
            make: |d| joints_file(d, "j.npy", 4),
            warning: "--panels applies to --strip",
        },
    ];
    let mut failures = Vec::new();
    for case in cases {
        let dir = tempfile::tempdir().unwrap();
        (case.make)(dir.path());
        let (out, _) = run_in(dir.path(), &case.args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        if !out.status.success() || !stderr.contains(case.warning) {
            failures.push(format!(
                "{}: exit {:?}, stderr {}",
                case.name,
                out.status.code(),
                stderr.trim()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The learned encoder of a checkpoint directory is usable from `encode` (it used to want a
/// `text_encoder.json` no command writes).
#[test]
fn encode_reads_the_learned_encoder_of_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let (out, _) = run_in(
        dir.path(),
        &args(&[
            "encode",
            "--text-encoder",
            "learned",
            "--text-weights",
            DEMO_MODEL,
            "--text",
            "a person walks",
            "--text",
            "a person runs",
            "--out",
            "s.npy",
            "--words",
            "w.npy",
        ]),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sentence = semboost_motion::io::npy::read_array(&dir.path().join("s.npy")).unwrap();
    assert_eq!(sentence.shape[0], 2);
    let (a, b) = sentence.data.split_at(sentence.shape[1]);
    assert_ne!(a, b, "two captions, two embeddings");
    assert!(dir.path().join("w.npy").is_file());
}

/// Sends SIGINT to `child`, as a shell's Ctrl-C would.
fn interrupt(child: &std::process::Child) {
    // SAFETY: a signal to our own child process, which has not been waited for yet.
    let sent = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    assert_eq!(sent, 0, "{}", std::io::Error::last_os_error());
}

/// Ctrl-C while `generate` writes dozens of outputs: exit 130, and neither the staged hidden
/// temporaries nor any half of the outputs are left (issue #39: they were).
#[cfg(unix)]
#[test]
fn ctrl_c_while_writing_outputs_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(BIN)
        .current_dir(dir.path())
        .args([
            "generate",
            "--text",
            "a person walks",
            "--num-samples",
            "48",
            "--steps",
            "1",
            "--length",
            "60",
            "--out",
            "m.gif",
            "--out",
            "m.png",
            "--out",
            "m.bvh",
        ])
        .env_remove("SEMBOOST_MODEL_DIR")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + CASE_TIME_LIMIT;
    let staging = loop {
        let names = walk(dir.path());
        if names.iter().any(|n| n.contains(".partial-")) {
            break true;
        }
        if child.try_wait().unwrap().is_some() || Instant::now() > deadline {
            break false;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    assert!(
        staging,
        "generate finished or hung before it staged an output"
    );
    interrupt(&child);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    let left = walk(dir.path());
    assert!(left.is_empty(), "left behind: {left:?}");
}
