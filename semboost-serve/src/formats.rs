//! The downloads this crate makes itself: joints as JSON (what the page's viewer draws), joints
//! as `.npy` `(T, 22, 3)` float32 and BVH (from the features: 269-wide models carry their own
//! joint rotations, 263 gets a fit to the joints, as `semboost generate` does).

use std::io::Cursor;

use npyz::WriterBuilder;

use semboost_diffusion::generate::GeneratedMotion;
use semboost_enhance::bvh::{bvh_from_features, write_bvh, ExportUnits};
use semboost_enhance::io::npy::joints_to_flat;
use semboost_enhance::skeleton::{FPS, JOINTS, KINEMATIC_CHAIN};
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

/// Joints `(T, 22, 3)` as a little-endian float32 `.npy` file.
pub fn joints_npy(motion: &GeneratedMotion) -> Result<Vec<u8>, String> {
    let shape = [motion.joints.len() as u64, JOINTS as u64, 3];
    let mut out = Cursor::new(Vec::new());
    let mut writer = npyz::WriteOptions::<f32>::new()
        .dtype(npyz::DType::Plain(
            "<f4".parse().map_err(|e| format!("{e:?}"))?,
        ))
        .shape(&shape)
        .writer(&mut out)
        .begin_nd()
        .map_err(|e| e.to_string())?;
    writer
        .extend(joints_to_flat(&motion.joints))
        .map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

/// The motion as BVH text (centimetres, the unit Blender and most viewers expect).
pub fn bvh(motion: &GeneratedMotion) -> Result<Vec<u8>, String> {
    let bvh = bvh_from_features(&motion.features, FPS, ExportUnits::Centimetres)
        .map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    write_bvh(&mut out, &bvh).map_err(|e| e.to_string())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use semboost_enhance::io::npy::{read_array_from_bytes, Features};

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
        let bytes = joints_npy(&still(3)).unwrap();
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
