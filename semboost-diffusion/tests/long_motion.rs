//! DoubleTake long motions on the shipped demo model (`models/demo`, 6 s window): each segment
//! does what its caption says, the seams are smooth, a seed reproduces the motion, bad layouts
//! are refused before any work.

mod common;
#[path = "common/motion_measure.rs"]
mod measure;

use std::ops::ControlFlow;
use std::sync::OnceLock;

use common::demo::{ddim as sampler, model};
use measure::{max_joint_step, quantile, travel_and_yaw};
use semboost_diffusion::long_motion::LongMotion;
use semboost_diffusion::{DiffusionError, DoubleTake};

/// The story of the issue: walk, turn, walk back (what the demo model can do; it cannot turn
/// around). Lengths as SemanticBoost's demo (`--length "120|100|120"`).
const STORY: [(&str, usize); 3] = [
    ("a person walks forward", 120),
    ("a person turns left", 100),
    ("a person walks backward", 120),
];
/// Frames either side of a seam the smoothness check looks at (issue #19).
const SEAM_RADIUS: usize = 5;
/// Largest joint speed near a seam relative to the 99th percentile inside the segments.
const SEAM_SPEED_RATIO: f32 = 1.5;
/// Largest change of the root's per-frame step between consecutive frames at a seam (m).
const ROOT_JUMP_M: f32 = 0.05;

fn generate(segments: &[(&str, usize)], steps: usize, seed: u64) -> LongMotion {
    model()
        .generate_long(
            segments,
            DoubleTake::default(),
            &sampler(steps, seed),
            &mut |_| ControlFlow::Continue(()),
        )
        .expect("long motion")
}

/// The story at `generate`'s defaults (50 DDIM steps, guidance 2.5, seed 0), made once.
fn story() -> &'static LongMotion {
    static STORY_MOTION: OnceLock<LongMotion> = OnceLock::new();
    STORY_MOTION.get_or_init(|| generate(&STORY, 50, 0))
}

#[test]
fn one_continuous_motion_laid_out_as_the_reference() {
    let long = story();
    assert_eq!(long.motion.joints.len(), 300, "120 + 100 + 120 − 2·20");
    assert_eq!(long.motion.features.frames(), 300);
    let spans: Vec<(usize, usize)> = long.segments.iter().map(|s| (s.start, s.end)).collect();
    assert_eq!(spans, vec![(0, 120), (100, 200), (180, 300)]);
    assert_eq!(long.seams, vec![100..120, 180..200]);
    assert_eq!(long.second_take_kept.len(), 2, "one verdict per seam");
    assert!(long.motion.features.data.iter().all(|v| v.is_finite()));
}

#[test]
fn each_segment_does_what_its_caption_says() {
    let long = story();
    let j = &long.motion.joints;
    let own = |k: usize| {
        let s = &long.segments[k];
        &j[s.start..s.end]
    };
    let (walk, walk_yaw) = travel_and_yaw(own(0));
    let (turn_travel, turn) = travel_and_yaw(own(1));
    let (back, _) = travel_and_yaw(own(2));
    eprintln!(
        "walk {walk:.2} m (yaw {walk_yaw:.0}°), turn {turn:.0}° ({turn_travel:.2} m), back {back:.2} m"
    );
    assert!(walk > 1.0, "walk segment travelled {walk:.2} m forward");
    assert!(turn > 45.0, "turn segment turned {turn:.0}° (left is +)");
    assert!(back < -0.3, "backward segment travelled {back:.2} m");
}

#[test]
fn seams_are_smooth() {
    let long = story();
    let j = &long.motion.joints;
    let b = long.double_take.blend;
    let near_seam = |t: usize| {
        long.seams
            .iter()
            .any(|s| t + SEAM_RADIUS + b >= s.start && t < s.end + SEAM_RADIUS + b)
    };
    let inside: Vec<f32> = (0..j.len() - 1)
        .filter(|t| !near_seam(*t))
        .flat_map(|t| (0..j[0].len()).map(move |k| (j[t + 1][k] - j[t][k]).length()))
        .collect();
    let p99 = quantile(inside, 0.99);
    for seam in &long.seams {
        // Both ends of the handshake: where the first take joins the two segments and where
        // the second take's blends meet the kept motion.
        for t in seam.start - SEAM_RADIUS..seam.end + SEAM_RADIUS {
            let speed = max_joint_step(j, t);
            // A jump is a root step unlike the one before it; the step itself is up to 7 cm
            // inside the demo model's walk (1.3 m/s), so "≤ 5 cm per frame" is read as the
            // change of the step.
            let root = ((j[t + 1][0] - j[t][0]) - (j[t][0] - j[t - 1][0])).length();
            assert!(
                speed <= SEAM_SPEED_RATIO * p99,
                "frame {t} near seam {seam:?}: joint speed {speed:.4} m/frame > {SEAM_SPEED_RATIO} × p99 {p99:.4}"
            );
            assert!(root <= ROOT_JUMP_M, "root jumps {root:.3} m at frame {t}");
        }
    }
    let worst = long
        .seams
        .iter()
        .flat_map(|s| s.start - SEAM_RADIUS..s.end + SEAM_RADIUS)
        .map(|t| max_joint_step(j, t))
        .fold(0.0, f32::max);
    eprintln!(
        "seam max joint speed {worst:.4} m/frame, p99 inside {p99:.4}; second take kept {:?}",
        long.second_take_kept
    );
}

#[test]
fn a_seed_reproduces_the_motion() {
    let short = [("a person walks forward", 80), ("a person turns right", 80)];
    let a = generate(&short, 8, 3);
    let b = generate(&short, 8, 3);
    let c = generate(&short, 8, 4);
    assert_eq!(a.motion.features, b.motion.features);
    assert_ne!(a.motion.features, c.motion.features);
    assert_eq!(a.motion.joints.len(), 140);
}

#[test]
fn bad_layouts_are_refused_before_sampling() {
    let model = model();
    let run = |segments: &[(&str, usize)], dt: DoubleTake| {
        let mut called = false;
        let r = model.generate_long(segments, dt, &sampler(5, 0), &mut |_| {
            called = true;
            ControlFlow::Continue(())
        });
        assert!(!called, "sampling started for {segments:?}");
        r.err().map(|e| e.to_string()).unwrap_or_default()
    };
    let dt = DoubleTake::default();
    assert!(run(&[("a", 120), ("b", 0)], dt).contains("segment 2 has 0 frames"));
    assert!(run(&[("a", 120), ("b", 121)], dt).contains("at most the model's window"));
    assert!(run(&[("a", 120), ("b", 60)], dt).contains("70..=120"));
    let many = vec![("a person walks", 120); 101];
    assert!(run(&many, dt).contains("segments"));
    let wide = DoubleTake {
        handshake: 50,
        blend: 10,
    };
    assert!(run(&[("a", 120), ("b", 120)], wide).contains("longer than the model's window"));
    assert!(matches!(
        model.generate_long(&[("", 100), ("b", 100)], dt, &sampler(5, 0), &mut |_| {
            ControlFlow::Continue(())
        }),
        Err(DiffusionError::Data(_))
    ));
}
