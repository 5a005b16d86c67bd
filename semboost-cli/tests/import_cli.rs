//! `semboost import` on the released-format files of `testdata/released` (issue #16): import →
//! `generate --checkpoint` → a finite motion and a BVH for camd, ncamd and mdm, `model-info`
//! on the imported config, and every refused input leaving nothing behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_semboost");

fn released(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../testdata/released")
        .join(name)
        .to_str()
        .unwrap()
        .to_string()
}

fn semboost(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run semboost")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "failed:\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn failed(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// `import semanticboost --mode MODE` with the fixture config and 269-wide statistics.
fn import_sb(mode: &str, weights: &str, clip: Option<&str>, out: &Path) -> Output {
    let (w, c, m, s) = (
        released(weights),
        released("sample_config.json"),
        released("Mean_smr.npy"),
        released("Std_smr.npy"),
    );
    let mut args = vec![
        "import",
        "semanticboost",
        "--mode",
        mode,
        "--weights",
        &w,
        "--config",
        &c,
        "--mean",
        &m,
        "--std",
        &s,
        "--out",
    ];
    let out = out.to_str().unwrap().to_string();
    args.push(&out);
    let clip = clip.map(released);
    if let Some(clip) = &clip {
        args.extend(["--clip", clip.as_str()]);
    }
    semboost(&args)
}

/// `import mdm` with the fixture statistics' std, `config` (absolute) and any `extra` flags.
fn import_mdm_with(
    weights: &str,
    config: &str,
    clip: &str,
    mean: &str,
    extra: &[&str],
    out: &Path,
) -> Output {
    let (w, cl, m, s) = (
        released(weights),
        released(clip),
        released(mean),
        released("Std.npy"),
    );
    let mut args = vec![
        "import",
        "mdm",
        "--weights",
        &w,
        "--config",
        config,
        "--clip",
        &cl,
        "--mean",
        &m,
        "--std",
        &s,
        "--out",
    ];
    args.push(out.to_str().unwrap());
    args.extend_from_slice(extra);
    semboost(&args)
}

fn import_mdm(weights: &str, clip: &str, mean: &str, out: &Path) -> Output {
    import_mdm_with(weights, &released("args_mdm.json"), clip, mean, &[], out)
}

/// Generates from `checkpoint` and checks the joints are finite and the BVH parses.
fn generate_from(checkpoint: &Path, frames: usize) -> Vec<[glam::Vec3; 22]> {
    let dir = checkpoint.parent().unwrap();
    let stem = checkpoint.file_name().unwrap().to_str().unwrap();
    let npy: PathBuf = dir.join(format!("{stem}.npy"));
    let bvh: PathBuf = dir.join(format!("{stem}.bvh"));
    let frames_arg = frames.to_string();
    ok(&semboost(&[
        "generate",
        "--checkpoint",
        checkpoint.to_str().unwrap(),
        "--text",
        "a person walks forward and waves.",
        "--steps",
        "4",
        "--length",
        &frames_arg,
        "--out",
        npy.to_str().unwrap(),
        "--out",
        bvh.to_str().unwrap(),
    ]));
    let joints = semboost_motion::io::motion_npy::read_joints(&npy).unwrap();
    assert_eq!(joints.len(), frames);
    assert!(joints.iter().flatten().all(|p| p.is_finite()));
    let parsed = semboost_motion::bvh::read_bvh(&bvh).unwrap();
    assert_eq!(parsed.frames(), frames);
    assert!(parsed.motion.iter().all(|v| v.is_finite()));
    joints
}

fn config_toml(dir: &Path) -> toml::Table {
    toml::from_str(&std::fs::read_to_string(dir.join("config.toml")).unwrap()).unwrap()
}

#[test]
fn camd_with_a_referenced_torchscript_clip_imports_and_generates() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("camd");
    let said = ok(&import_sb(
        "camd",
        "denoisers/camd_text64.pth",
        Some("clip/tiny_vit.pt"),
        &out,
    ));
    assert!(said.contains("CLIP referenced"), "{said}");
    let config = config_toml(&out);
    assert_eq!(config["model"]["arch"].as_str(), Some("camd"));
    assert_eq!(config["data"]["features"].as_integer(), Some(269));
    assert_eq!(config["source"]["mode"].as_str(), Some("camd"));
    assert_eq!(config["source"]["sha256"].as_str().map(str::len), Some(64));
    let weights = config["text"]["weights"].as_str().unwrap();
    assert!(Path::new(weights).is_absolute() && weights.ends_with("tiny_vit.pt"));
    generate_from(&out, 30);
    let info = ok(&semboost(&[
        "model-info",
        "--config",
        out.join("config.toml").to_str().unwrap(),
    ]));
    assert!(info.contains("camd") || info.contains("Camd"), "{info}");
}

/// Issue #19 on a 269-wide released model: a two-caption long motion (features and a BVH
/// from its own rotations) and a body-part edit of it that keeps the lower body's 269 columns.
#[test]
fn an_imported_269_model_makes_long_motions_and_edits() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("camd");
    ok(&import_sb(
        "camd",
        "denoisers/camd_text64.pth",
        Some("clip/tiny_vit.pt"),
        &model,
    ));
    let path = |name: &str| tmp.path().join(name).to_str().unwrap().to_string();
    let (long, bvh, edited) = (path("long.npy"), path("long.bvh"), path("edited.npy"));
    let checkpoint = model.to_str().unwrap();
    ok(&semboost(&[
        "generate",
        "--checkpoint",
        checkpoint,
        "--text",
        "a person walks.|a person turns left.",
        "--length",
        "80|80",
        "--steps",
        "2",
        "--features",
        "--out",
        &long,
        "--out",
        &bvh,
    ]));
    let features = semboost_motion::io::motion_npy::read_features(Path::new(&long)).unwrap();
    assert_eq!(
        (features.frames(), features.dim),
        (140, 269),
        "80 + 80 − a 20-frame handshake"
    );
    assert_eq!(
        semboost_motion::bvh::read_bvh(Path::new(&bvh))
            .unwrap()
            .frames(),
        140
    );
    ok(&semboost(&[
        "edit",
        "--checkpoint",
        checkpoint,
        "--input",
        &long,
        "--keep-joints",
        "lower-body",
        "--text",
        "a person waves.",
        "--steps",
        "2",
        "--features",
        "--out",
        &edited,
    ]));
    let after = semboost_motion::io::motion_npy::read_features(Path::new(&edited)).unwrap();
    let kept = semboost_motion::features::JointSet::lower_body()
        .feature_columns(269)
        .unwrap();
    let mut changed = false;
    for t in 0..after.frames() {
        for (c, keep) in kept.iter().enumerate() {
            let d = (after.row(t)[c] - features.row(t)[c]).abs();
            if *keep {
                assert!(d <= 1e-4, "kept column {c} of frame {t} moved by {d}");
            } else {
                changed |= d > 1e-3;
            }
        }
    }
    assert!(changed, "the upper body was not regenerated");
}

#[test]
fn ncamd_carrying_its_clip_needs_no_clip_file() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ncamd");
    let said = ok(&import_sb(
        "ncamd",
        "denoisers/ncamd_text64_with_clip.pth",
        None,
        &out,
    ));
    assert!(said.contains("clip_model"), "{said}");
    assert!(out.join("clip.safetensors").is_file());
    assert_eq!(config_toml(&out)["model"]["arch"].as_str(), Some("ncamd"));
    generate_from(&out, 25);
}

#[test]
fn mdm_with_a_state_dict_clip_copied_imports_and_generates() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("mdm");
    let said = ok(&import_mdm_with(
        "denoisers/mdm_text64.pt",
        &released("args_mdm.json"),
        "clip/tiny_state_dict.pt",
        "Mean.npy",
        &["--copy-clip"],
        &out,
    ));
    assert!(said.contains("CLIP copied"), "{said}");
    assert!(out.join("clip/tiny_state_dict.pt").is_file());
    let config = config_toml(&out);
    assert_eq!(config["model"]["arch"].as_str(), Some("mdm"));
    assert_eq!(config["model"]["ff_size"].as_integer(), Some(128));
    assert_eq!(config["data"]["features"].as_integer(), Some(263));
    // The checkpoint is self-contained: it still generates after the tree is moved.
    let moved = tmp.path().join("moved");
    std::fs::rename(&out, &moved).unwrap();
    generate_from(&moved, 40);
}

/// Runs a failing import and checks that it names `fragment` and leaves no output behind.
fn refused(out: Output, dir: &Path, fragments: &[&str]) {
    let err = failed(&out);
    for f in fragments {
        assert!(err.contains(f), "expected {f:?} in: {err}");
    }
    let left: Vec<_> = std::fs::read_dir(dir).unwrap().collect();
    assert!(left.is_empty(), "an import that failed left {left:?}");
}

#[test]
fn refused_imports_name_the_file_and_key_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = dir.join("ckpt");
    // Wrong mode for the weights: the names that do not fit are listed.
    refused(
        import_sb(
            "ncamd",
            "denoisers/camd_text64.pth",
            Some("clip/tiny_vit.pt"),
            &out,
        ),
        dir,
        &["camd_text64.pth"],
    );
    // A CLIP whose width is not the model's text width (the 512-wide fixture weights).
    refused(
        import_sb(
            "camd",
            "denoisers/camd_ema.pth",
            Some("clip/tiny_vit.pt"),
            &out,
        ),
        dir,
        &["tiny_vit.pt", "64", "512"],
    );
    // A missing CLIP file, and none inside the checkpoint.
    refused(
        import_sb(
            "camd",
            "denoisers/camd_text64.pth",
            Some("clip/nope.pt"),
            &out,
        ),
        dir,
        &["nope.pt", "not found"],
    );
    refused(
        import_sb("camd", "denoisers/camd_text64.pth", None, &out),
        dir,
        &["camd_text64.pth", "--clip"],
    );
    // Statistics of the other representation (263 for a 269 model).
    refused(
        import_mdm(
            "denoisers/mdm_text64.pt",
            "clip/tiny_vit.pt",
            "Mean_smr.npy",
            &out,
        ),
        dir,
        &["Mean_smr.npy", "263"],
    );
    // A pickle with no tensors.
    refused(
        import_sb("camd", "denoisers/empty.pt", Some("clip/tiny_vit.pt"), &out),
        dir,
        &["empty.pt", "no float tensors"],
    );
}

/// `mdm_text64.pt`'s tensors as a safetensors file (read by our PyTorch reader, written by the
/// safetensors crate), with `poison` applied to the first value of the first tensor.
fn mdm_weights_as_safetensors(path: &Path, poison: f32) {
    use safetensors::tensor::TensorView;
    let map =
        semboost_model::import::WeightMap::open(Path::new(&released("denoisers/mdm_text64.pt")))
            .unwrap();
    let mut bytes: Vec<(String, Vec<usize>, Vec<u8>)> = map
        .tensors
        .iter()
        .map(|(name, t)| {
            let raw = t.data.iter().flat_map(|v| v.to_le_bytes()).collect();
            (name.clone(), t.shape.clone(), raw)
        })
        .collect();
    bytes[0].2[..4].copy_from_slice(&poison.to_le_bytes());
    let views: Vec<(String, TensorView<'_>)> = bytes
        .iter()
        .map(|(name, shape, raw)| {
            let view = TensorView::new(safetensors::Dtype::F32, shape.clone(), raw).unwrap();
            (name.clone(), view)
        })
        .collect();
    std::fs::write(path, safetensors::serialize(views, None).unwrap()).unwrap();
}

#[test]
fn a_nan_weight_is_refused_at_import_not_at_generate() {
    let tmp = tempfile::tempdir().unwrap();
    let weights = tmp.path().join("weights");
    std::fs::create_dir(&weights).unwrap();
    let poisoned = weights.join("mdm_nan.safetensors");
    mdm_weights_as_safetensors(&poisoned, f32::NAN);
    let out_dir = tmp.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let run = |weights: &Path| {
        import_mdm_with(
            weights.to_str().unwrap(),
            &released("args_mdm.json"),
            "clip/tiny_state_dict.pt",
            "Mean.npy",
            &[],
            &out_dir.join("ckpt"),
        )
    };
    refused(
        run(&poisoned),
        &out_dir,
        &["mdm_nan.safetensors", "NaN or infinite"],
    );
    // The same file with a finite value there imports: the check is about the value.
    let clean = weights.join("mdm_ok.safetensors");
    mdm_weights_as_safetensors(&clean, 0.01);
    ok(&run(&clean));
}

#[test]
fn an_output_directory_is_replaced_only_when_it_holds_what_semboost_wrote() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ckpt");
    let import = |out: &Path| {
        import_mdm_with(
            "denoisers/mdm_text64.pt",
            &released("args_mdm.json"),
            "clip/tiny_state_dict.pt",
            "Mean.npy",
            &[],
            out,
        )
    };
    ok(&import(&out));
    assert!(
        out.join(".semboost-files").is_file(),
        "the manifest is written"
    );
    // Our own checkpoint is replaced by a second import.
    ok(&import(&out));
    // A user's file inside it: refused, named, and nothing changes.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let err = failed(&import(&out));
    assert!(
        err.contains("notes.txt") && err.contains("semboost did not write"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    // A folder that merely holds a config.toml (a project of the user's), with subfolders.
    let project = tmp.path().join("project");
    std::fs::create_dir_all(project.join("src")).unwrap();
    std::fs::write(project.join("config.toml"), "[package]\n").unwrap();
    std::fs::write(project.join("src/main.rs"), "fn main() {}\n").unwrap();
    let err = failed(&import(&project));
    assert!(err.contains("src/main.rs"), "{err}");
    assert_eq!(
        std::fs::read_to_string(project.join("config.toml")).unwrap(),
        "[package]\n"
    );
    // A regular file is refused, not moved aside.
    let file = tmp.path().join("file");
    std::fs::write(&file, "mine").unwrap();
    let err = failed(&import(&file));
    assert!(err.contains("is a file, expected a directory"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    let hidden: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "hidden files left: {hidden:?}");
}

#[test]
fn unsupported_config_values_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("args.json");
    let mut args: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(released("args_mdm.json")).unwrap()).unwrap();
    args["arch"] = "trans_dec".into();
    std::fs::write(&config, args.to_string()).unwrap();
    let out = tmp.path().join("ckpt");
    let err = failed(&import_mdm_with(
        "denoisers/mdm_text64.pt",
        config.to_str().unwrap(),
        "clip/tiny_vit.pt",
        "Mean.npy",
        &[],
        &out,
    ));
    assert!(
        err.contains("arch") && err.contains("trans_dec") && err.contains("args.json"),
        "{err}"
    );
    assert!(!out.exists());
}

/// Largest absolute difference between two safetensors files' float32 tensors of equal names.
fn max_abs_diff(ours: &Path, reference: &Path) -> (usize, f32) {
    let (a, b) = (
        std::fs::read(ours).unwrap(),
        std::fs::read(reference).unwrap(),
    );
    let (a, b) = (
        safetensors::SafeTensors::deserialize(&a).unwrap(),
        safetensors::SafeTensors::deserialize(&b).unwrap(),
    );
    let floats = |v: safetensors::tensor::TensorView<'_>| -> Vec<f32> {
        v.data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    let mut worst = 0.0f32;
    for (name, view) in a.tensors() {
        let want = floats(b.tensor(&name).unwrap());
        for (x, y) in floats(view).iter().zip(&want) {
            worst = worst.max((x - y).abs());
        }
    }
    (a.len(), worst)
}

#[test]
fn forward_with_released_weights_reproduces_the_reference_fixtures() {
    let tmp = tempfile::tempdir().unwrap();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../testdata/reference/denoisers");
    for (fixture, weights) in [
        ("mdm", "denoisers/mdm_ema.pt"),
        ("ncamd", "denoisers/ncamd_packed.pth"),
    ] {
        let dir = fixtures.join(fixture);
        let out = tmp.path().join(format!("{fixture}.safetensors"));
        ok(&semboost(&[
            "forward",
            "--fixture",
            dir.to_str().unwrap(),
            "--weights",
            &released(weights),
            "--out",
            out.to_str().unwrap(),
        ]));
        let (outputs, worst) = max_abs_diff(&out, &dir.join("outputs.safetensors"));
        assert!(outputs >= 6, "{weights}: {outputs} outputs");
        assert!(worst <= 1e-4, "{weights}: max abs err {worst}");
    }
}
