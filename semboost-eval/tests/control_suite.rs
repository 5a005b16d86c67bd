//! `semboost eval-control`'s suite on the shipped demo model: the held-out suite file parses
//! and every case is reachable; on a few cases of this test's own, controlled motions meet their
//! targets and skate no more than 1.5× the same prompts without control, on the raw joints
//! (no cleanup, which would hide skating in both).

use std::path::Path;

use semboost_diffusion::{LoadedModel, Respacing, SamplerConfig, SamplerKind};
use semboost_eval::control_suite::{run_control_suite, ControlSuite};

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");
const SUITE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../configs/eval/control_suite.toml"
);

#[test]
fn the_held_out_suite_reads() {
    let suite = ControlSuite::read(Path::new(SUITE)).unwrap();
    assert!(suite.case.len() >= 10);
}

#[test]
fn controlled_motions_meet_targets_without_extra_skating() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("suite.toml");
    std::fs::write(
        &path,
        r#"
[[case]]
name = "diagonal"
prompt = "a person walks"
frames = 90
path = { kind = "line", start = [1.0, 1.0], heading_deg = -30.0, speed_mps = 1.0 }

[[case]]
name = "bend"
prompt = "a person walks forward"
frames = 100
path = { kind = "arc", start = [0.0, 0.0], heading_deg = 180.0, speed_mps = 1.1, radius_m = 3.0, turn_deg = -60.0 }

[[case]]
name = "two-points"
prompt = "someone walks"
frames = 80
waypoints = [[0, 0.0, 0.0], [79, -2.5, 2.0]]
"#,
    )
    .unwrap();
    let suite = ControlSuite::read(&path).unwrap();
    let mut model = LoadedModel::load(Path::new(DEMO), &semboost_model::test_device()).unwrap();
    model.cleanup = None;
    let sampler = SamplerConfig {
        kind: SamplerKind::Ddim,
        respacing: Respacing::Steps(20),
        guidance_scale: Some(2.5),
        ..SamplerConfig::default()
    };
    let report = run_control_suite(&model, &suite, 2, &sampler, &mut |_| {}).unwrap();
    eprintln!("{}", report.markdown());
    let c = report.controlled;
    assert!(c.mean_error_m <= 0.01, "mean error {} m", c.mean_error_m);
    assert_eq!(c.fail_share, 0.0);
    assert!(
        c.skating_ratio <= 1.5 * report.uncontrolled_skating_ratio,
        "skating {} vs {} uncontrolled",
        c.skating_ratio,
        report.uncontrolled_skating_ratio
    );
}

#[test]
fn bad_suites_name_the_case() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("suite.toml");
    let check = |text: &str, expect: &str| {
        std::fs::write(&path, text).unwrap();
        let err = ControlSuite::read(&path).unwrap_err().to_string();
        assert!(err.contains(expect), "{err}");
    };
    check(
        "[[case]]\nname = \"fast\"\nprompt = \"a person runs\"\nframes = 20\npath = { kind = \"line\", start = [0.0, 0.0], speed_mps = 30.0 }\n",
        "case \"fast\"",
    );
    check(
        "[[case]]\nname = \"late\"\nprompt = \"a person walks\"\nframes = 20\nwaypoints = [[40, 0.0, 0.0]]\n",
        "frame 40 is not a whole number in 0..20",
    );
    check(
        "[[case]]\nname = \"x\"\nprompt = \"p\"\nframes = 5\ncolour = 1\n",
        "unknown field",
    );
    check(
        "[[case]]\nname = \"huge\"\nprompt = \"p\"\nframes = 1000000000000\nwaypoints = [[0, 0.0, 0.0]]\n",
        "frames 1000000000000 is outside 1..=12000",
    );
    check(
        "[[case]]\nname = \"nan\"\nprompt = \"p\"\nframes = 5\nwaypoints = [[0, nan, 0.0]]\n",
        "NaN is not a finite number",
    );
}
