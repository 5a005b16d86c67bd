//! Loads a motion for `render`: joints `.npy` (T, 22, 3), features `.npy` (T, 263 | 269;
//! recovered to joints) or a `.bvh` (imported).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use glam::Vec3;
use semboost_motion::bvh::{import_bvh, read_bvh, ImportOptions};
use semboost_motion::dataset::parse_captions;
use semboost_motion::features::recover_joints;
use semboost_motion::features::Features;
use semboost_motion::io::motion_npy;
use semboost_motion::io::npy;
use semboost_motion::skeleton::JOINTS;

/// A loaded motion.
pub struct Motion {
    pub joints: Vec<[Vec3; JOINTS]>,
}

/// Loads `path` by extension and shape.
pub fn load_motion(path: &Path, bvh_options: &ImportOptions) -> anyhow::Result<Motion> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext == "bvh" {
        let bvh = read_bvh(path)?;
        let m = import_bvh(&bvh, bvh_options).map_err(|e| e.in_file(path))?;
        return Ok(Motion { joints: m.joints });
    }
    let array = npy::read_array(path)?;
    match array.shape.as_slice() {
        [_, j, 3] if *j == JOINTS => Ok(Motion {
            joints: motion_npy::joints_from_array(path, &array)?,
        }),
        [_, f] if *f == 263 || *f == 269 => {
            let features = Features {
                dim: *f,
                data: array.data,
            };
            features_motion(&features).with_context(|| format!("{}", path.display()))
        }
        shape => bail!(
            "{}: shape {shape:?} is neither joints (T, 22, 3) nor features (T, 263 | 269)",
            path.display()
        ),
    }
}

/// Joints recovered from features (269: turned to the heading the root slot stores).
pub fn features_motion(features: &Features) -> anyhow::Result<Motion> {
    Ok(Motion {
        joints: recover_joints(features)?,
    })
}

/// The first caption of a clip inside a HumanML3D-layout directory (`…/new_joints/ID.npy` →
/// `…/texts/ID.txt`), if there is one.
pub fn dataset_caption(path: &Path) -> Option<String> {
    let id = path.file_stem()?.to_str()?;
    let root = path.parent()?.parent()?;
    let text: PathBuf = root.join("texts").join(format!("{id}.txt"));
    let content = semboost_motion::io::read_text(&text).ok()?;
    parse_captions(&content)
        .ok()?
        .into_iter()
        .next()
        .map(|c| c.text)
}
