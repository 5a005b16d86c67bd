//! The downloads of a finished job: joints as JSON (what the page's viewer draws), and the
//! `.npy` / `.bvh` / `.gif` files of `semboost-render`'s exporter — the same one
//! `semboost generate` writes with.

use semboost_diffusion::pipeline::GeneratedMotion;
use semboost_motion::skeleton::{FPS, KINEMATIC_CHAIN};
use semboost_render::{MotionFile, MotionFormat};
use serde_json::{json, Value};

/// `{fps, frames, text, chain, joints: [T][22][3]}`, metres rounded to 0.1 mm (the page needs
/// no more, and the answer is a third of the size).
pub fn joints_json(motion: &GeneratedMotion) -> Value {
    let round = |v: f32| (f64::from(v) * 1e4).round() / 1e4;
    let joints: Vec<Vec<[f64; 3]>> = motion
        .joints
        .iter()
        .map(|frame| {
            frame
                .iter()
                .map(|p| [round(p.x), round(p.y), round(p.z)])
                .collect()
        })
        .collect();
    json!({
        "fps": FPS,
        "frames": motion.joints.len(),
        "text": motion.text,
        "chain": KINEMATIC_CHAIN,
        "joints": joints,
    })
}

/// The files of a finished sample, by the name the API serves them under, and their format.
pub const DOWNLOADS: [(&str, MotionFormat); 3] = [
    ("joints.npy", MotionFormat::Npy),
    ("motion.bvh", MotionFormat::Bvh),
    ("motion.gif", MotionFormat::Gif),
];

/// The format a download name asks for.
pub fn download_format(file: &str) -> Option<MotionFormat> {
    DOWNLOADS
        .iter()
        .find(|(name, _)| *name == file)
        .map(|(_, format)| *format)
}

/// The bytes of `motion` as a `format` file: `semboost-render`'s one exporter, so a download is
/// byte for byte what `semboost generate --out` writes for the same motion.
pub fn export(motion: &GeneratedMotion, format: MotionFormat) -> Result<Vec<u8>, String> {
    let file = MotionFile::new(&motion.joints, &motion.features, &motion.text);
    semboost_render::encode(format, &file).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use semboost_motion::features::Features;
    use semboost_motion::io::npy::read_array_from_bytes;
    use semboost_motion::skeleton::JOINTS;

    fn still(frames: usize) -> GeneratedMotion {
        let pose: [Vec3; JOINTS] = std::array::from_fn(|j| Vec3::new(j as f32 * 0.01, 1.0, 0.0));
        GeneratedMotion {
            text: "stand".into(),
            features: Features::zeros(frames, 263),
            joints: vec![pose; frames],
        }
    }

    #[test]
    fn npy_reads_back_with_its_shape() {
        let bytes = export(&still(3), MotionFormat::Npy).unwrap();
        assert!(bytes.starts_with(b"\x93NUMPY"));
        let array = read_array_from_bytes(&bytes, "joints.npy").unwrap();
        assert_eq!(array.shape, [3, JOINTS, 3]);
        assert_eq!(array.data[3], 0.01);
    }

    #[test]
    fn json_has_a_pose_per_frame() {
        let value = joints_json(&still(4));
        assert_eq!(value["frames"], 4);
        assert_eq!(value["joints"][3].as_array().unwrap().len(), JOINTS);
        assert_eq!(value["chain"][0][1], 2);
    }
}
