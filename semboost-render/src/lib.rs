//! # semboost-render
//!
//! Pictures and files of a motion, for every door alike (the CLI, `semboost serve`, a library
//! user): stick-figure rendering (issue #4) — an animated GIF with a ground grid, the root's
//! trail and the caption as a title, and a keyframe strip PNG in the style of the paper's
//! figures — and the one [exporter](export) that turns a motion into `.npy` / `.bvh` / `.gif` /
//! `.png` bytes.
//!
//! One fixed orthographic camera per clip (elevated, three-quarter view) fitted to every frame,
//! so travel shows as movement across the picture. Left limbs are blue, right limbs red.

mod animation;
pub mod canvas;
mod error;
pub mod export;
mod options;
mod scene;
mod strip;

use std::path::Path;

use semboost_motion::io::atomic_write;

pub use animation::{gif_bytes, render_gif};
pub use error::RenderError;
pub use export::{
    check_motion_outputs, encode, numbered_output, write_motion_files, MotionFile, MotionFormat,
    MOTION_EXTENSIONS,
};
pub use options::{check_panels, RenderOptions, MAX_SIZE, MIN_SIZE};
pub use strip::{keyframes, png_bytes, render_strip, strip_canvas};

/// Writes `bytes` to `path` atomically (a temp sibling renamed over it).
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    atomic_write(path, |w| std::io::Write::write_all(w, bytes)).map_err(|source| {
        RenderError::Write {
            path: path.to_path_buf(),
            source,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::canvas::color;
    use semboost_synth::generate_clip;

    fn options() -> RenderOptions {
        RenderOptions {
            size: 160,
            fps: 20.0,
            caption: Some("a person walks forward, then turns left and waves.".into()),
        }
    }

    #[test]
    fn gif_decodes_with_one_frame_per_motion_frame() {
        let clip = generate_clip(1, 2);
        let joints = &clip.joints[..30];
        let bytes = gif_bytes(joints, &options()).unwrap();
        let mut decoder = gif::DecodeOptions::new()
            .read_info(bytes.as_slice())
            .unwrap();
        assert_eq!((decoder.width(), decoder.height()), (160, 160));
        let mut frames = 0;
        while let Some(frame) = decoder.read_next_frame().unwrap() {
            assert_eq!(frame.delay, 5);
            frames += 1;
        }
        assert_eq!(frames, 30);
    }

    #[test]
    fn strip_png_has_one_panel_per_keyframe() {
        let clip = generate_clip(1, 3);
        let canvas = strip_canvas(&clip.joints, &options(), 4).unwrap();
        let side = 160 * 2 / 3;
        assert_eq!(canvas.width, side * 4);
        let png = png_bytes(&canvas).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        // Every panel shows a figure.
        for p in 0..4 {
            let figure = (0..canvas.height).any(|y| {
                (p * side..(p + 1) * side)
                    .any(|x| canvas.pixels[(y * canvas.width + x) as usize] == color::LEFT)
            });
            assert!(figure, "panel {p}");
        }
    }

    #[test]
    fn keyframes_are_spread_and_include_the_ends() {
        assert_eq!(keyframes(100, 5), vec![0, 25, 50, 74, 99]);
        assert_eq!(keyframes(3, 8), vec![0, 1, 2]);
        assert_eq!(keyframes(10, 1), vec![5]);
    }

    #[test]
    fn bad_options_and_motions_are_errors() {
        let clip = generate_clip(1, 1);
        let mut o = options();
        o.size = 10;
        semboost_motion::assert_err!(gif_bytes(&clip.joints, &o), Err(e) if e.to_string().contains("--size must be between 96 and 2048 pixels, got 1"));
        semboost_motion::assert_err!(gif_bytes(&[], &options()), Err(e) if e.to_string().contains("the motion has no frames"));
        let mut nan = clip.joints.clone();
        nan[3][4].x = f32::NAN;
        semboost_motion::assert_err!(gif_bytes(&nan, &options()), Err(e) if e.to_string().contains("non-finite joint position at frame 3"));
    }
}
