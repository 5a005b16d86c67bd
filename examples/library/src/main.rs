//! The README's "Using semboost as a library" example, as it is printed there: text → motion
//! with the shipped model, written as BVH — what `semboost generate --text "a person walks
//! forward" --out walk.bvh` writes, byte for byte — with the crates' public API only. CI builds
//! and runs it (`cargo run -p semboost-library-example`, in a scratch directory).

use std::ops::ControlFlow;
use std::path::PathBuf;

use semboost_diffusion::sampling::default_frames;
use semboost_diffusion::{LoadedModel, SamplingSettings};
use semboost_model::DeviceKind;
use semboost_render::{write_motion_files, MotionFile};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let device = semboost_model::device(DeviceKind::Cpu)?;
    let model = LoadedModel::shipped(&device)?; // the model the binary embeds
    let sampler = SamplingSettings::default().sampler_config(model.config.diffusion.steps);
    let frames = default_frames(model.max_frames()); // 6 s
    let text = "a person walks forward";
    let motion = model
        .generate(
            &[text],
            frames,
            &sampler,
            &mut |_| ControlFlow::Continue(()),
        )?
        .remove(0);
    let file = MotionFile::new(&motion.joints, &motion.features, &motion.text);
    write_motion_files(&[(PathBuf::from("walk.bvh"), file)], None)?;
    Ok(())
}
