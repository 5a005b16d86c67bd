//! The compass mix carries what enhanced captions name (issue #37, "data that carries what
//! enhanced captions describe"): Semantic Enhancement run on its clips (as the dataset is built:
//! world-frame joints and rotations, the default parts) finds travel legs toward all eight compass
//! directions, two- and three-leg paths, every head direction the enhancer words, and the left
//! forearm's reachable statuses — front, left front, left, left back, hanging, raised — which the
//! everyday mix reaches only partly (scripts/status-coverage.py gives the whole table).

use std::collections::BTreeMap;

use semboost_enhance::{describe, EnhanceConfig, Part};
use semboost_synth::{generate_clip_in, Mix};

/// Clips looked at: enough for every status to appear several times.
const CLIPS: u64 = 240;

/// How many clips name each label of `part`, and how many have ≥ 2 distinct travel legs.
fn tally(mix: Mix) -> (BTreeMap<Part, BTreeMap<&'static str, usize>>, usize, usize) {
    let mut counts: BTreeMap<Part, BTreeMap<&'static str, usize>> = BTreeMap::new();
    let mut first_legs = BTreeMap::new();
    let mut multi_leg = 0;
    for index in 0..CLIPS {
        let clip = generate_clip_in(mix, 7, index);
        let described = describe(
            &clip.joints,
            Some(&clip.rotations),
            &EnhanceConfig::default(),
        )
        .expect("generated clips are valid");
        for part in [Part::Trajectory, Part::Head, Part::LeftForearm] {
            let Some(found) = described.part(part) else {
                continue;
            };
            let seen = counts.entry(part).or_default();
            let mut labels = found.sequence.clone();
            labels.sort();
            labels.dedup();
            for label in labels {
                *seen.entry(label).or_default() += 1;
            }
            if part == Part::Trajectory {
                let legs: Vec<_> = found
                    .sequence
                    .iter()
                    .filter(|l| **l != "stays in place")
                    .collect();
                if let Some(first) = legs.first() {
                    *first_legs.entry(**first).or_insert(0usize) += 1;
                }
                multi_leg += usize::from(legs.len() >= 2);
            }
        }
    }
    let compass_first_legs = first_legs.len();
    (counts, multi_leg, compass_first_legs)
}

#[test]
fn the_compass_mix_carries_every_status_the_captions_name() {
    let (counts, multi_leg, first_leg_directions) = tally(Mix::Compass { max_frames: 196 });
    assert_eq!(
        first_leg_directions,
        8,
        "first legs: {:?}",
        counts[&Part::Trajectory]
    );
    assert!(
        multi_leg as u64 * 5 >= CLIPS,
        "{multi_leg} of {CLIPS} clips travel two legs or more"
    );
    let head = &counts[&Part::Head];
    for label in [
        "forward",
        "leftward",
        "rightward",
        "forward upward",
        "forward downward",
    ] {
        assert!(
            head.get(label).copied().unwrap_or(0) >= 3,
            "head {label}: {head:?}"
        );
    }
    let forearm = &counts[&Part::LeftForearm];
    for label in [
        "body's beside",
        "front",
        "left front",
        "left",
        "left back",
        "left front up",
    ] {
        assert!(
            forearm.get(label).copied().unwrap_or(0) >= 3,
            "left forearm {label}: {forearm:?}"
        );
    }
    // The everyday mix, for comparison: its left forearm never points straight to the front.
    let (everyday, _, _) = tally(Mix::Everyday { max_frames: 196 });
    let everyday_front = everyday[&Part::LeftForearm]
        .get("front")
        .copied()
        .unwrap_or(0);
    assert!(
        everyday_front < forearm["front"],
        "front: everyday {everyday_front}, compass {}",
        forearm["front"]
    );
}
