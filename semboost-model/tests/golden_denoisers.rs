//! Golden tests against the PyTorch reference fixtures in `testdata/reference/denoisers/`
//! (README there): every fixture folder present (camd, ncamd, mdm and any hidden ones with
//! other sizes/seeds) is loaded, every case is run (cond, uncond, guided from one 2B forward)
//! and compared with `outputs.safetensors`.

use std::path::{Path, PathBuf};

use semboost_model::reference::{read_outputs, Fixture};

/// Max-abs tolerance recommended by the fixture README (reference float32 spread is ≤ 3.3e-6;
/// guidance multiplies errors by ~4).
const TOLERANCE: f32 = 1e-4;

fn fixtures_root() -> PathBuf {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../testdata/reference/denoisers"
    ))
    .to_path_buf()
}

fn fixture_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(fixtures_root())
        .expect("reference fixtures folder exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("config.json").is_file())
        .collect();
    dirs.sort();
    dirs
}

fn check_fixture(dir: &Path) -> Vec<String> {
    let device = semboost_model::test_device();
    let fixture = Fixture::open(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let model = fixture
        .load_model(&device)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let expected = read_outputs(dir).expect("outputs.safetensors readable");
    let ours = fixture.run(&model, &device).expect("forward runs");
    let mut failures = Vec::new();
    assert_eq!(
        ours.len(),
        expected.len(),
        "{}: we produce {} outputs, the fixture has {}",
        dir.display(),
        ours.len(),
        expected.len()
    );
    for (name, tensor) in ours {
        let (shape, want) = expected
            .get(&name)
            .unwrap_or_else(|| panic!("{}: fixture lacks output {name}", dir.display()));
        assert_eq!(
            &tensor.dims().to_vec(),
            shape,
            "{}: {name} shape",
            dir.display()
        );
        let got = tensor.into_data().try_to_vec::<f32>().expect("f32 output");
        let err = got
            .iter()
            .zip(want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, |m, d| if d.is_nan() || d > m { d } else { m }); // NaN propagates
        eprintln!("{} {name}: max abs err {err:.3e}", dir.display());
        if err.is_nan() || err > TOLERANCE {
            failures.push(format!("{} {name}: max abs err {err:e}", dir.display()));
        }
    }
    failures
}

#[test]
fn every_reference_fixture_matches() {
    let dirs = fixture_dirs();
    for required in ["camd", "ncamd", "mdm"] {
        assert!(
            dirs.iter().any(|d| d.ends_with(required)),
            "fixture {required} missing under {}",
            fixtures_root().display()
        );
    }
    let failures: Vec<String> = dirs.iter().flat_map(|d| check_fixture(d)).collect();
    assert!(
        failures.is_empty(),
        "outputs off the reference:\n{}",
        failures.join("\n")
    );
}
