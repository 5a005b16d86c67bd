//! `semboost bvh export|import`: BVH files on the 22-joint HumanML3D skeleton (centimetres by
//! default, 20 fps, ZXY rotation channels) and import of rigs with the same topology.

use semboost_motion::io::motion_npy;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Subcommand, ValueEnum};
use glam::Vec3;
use semboost_motion::bvh::{
    bvh_from_features, bvh_from_joints_with, bvh_from_rotations, import_bvh, read_bvh,
    write_bvh_file, ExportUnits, Girdles, ImportOptions, NameMap,
};
use semboost_motion::features::recover_joints;
use semboost_motion::io::{check_outputs, OutputGroup, OutputSpec};
use semboost_motion::skeleton::{FPS, TARGET_OFFSETS};

#[derive(Args, Debug)]
pub struct BvhArgs {
    #[command(subcommand)]
    pub command: BvhCommand,
}

#[derive(Subcommand, Debug)]
pub enum BvhCommand {
    /// Joints or features (.npy) → BVH.
    Export(ExportArgs),
    /// BVH → joints (T, 22, 3) and rotations (T, 22, 4) .npy at 20 fps, metres.
    Import(ImportArgs),
}

#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Units {
    Cm,
    M,
}

/// How rotations fitted to joint positions move the girdles (pelvis, spine3).
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum GirdleArg {
    /// One rotation per joint, the 22-joint skeleton (least-squares where a girdle deforms).
    Rigid,
    /// An extra joint per girdle bone (28 joints): every joint lands where it was.
    PerBone,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// Joint positions .npy (T, 22, 3), metres.
    #[arg(
        long,
        conflicts_with = "features",
        required_unless_present = "features"
    )]
    pub joints: Option<PathBuf>,
    /// Features .npy (T, 263 | 269): 269 carries the rotations, 263 is fitted by IK.
    #[arg(long)]
    pub features: Option<PathBuf>,
    /// Joint rotations .npy (T, 22, 4) for --joints (local, root in world; e.g. new_joint_rots/).
    /// Without it rotations are fitted to the positions by IK.
    #[arg(long, requires = "joints")]
    pub rotations: Option<PathBuf>,
    #[arg(long)]
    pub out: PathBuf,
    /// Length unit written to the file.
    #[arg(long, value_enum, default_value_t = Units::Cm)]
    pub units: Units,
    /// With rotations fitted to positions: one rotation per girdle joint (22 joints) or a
    /// rotation per girdle bone (28 joints, exact; docs/bvh.md).
    #[arg(long, value_enum, default_value_t = GirdleArg::Rigid)]
    pub girdles: GirdleArg,
}

#[derive(Args, Debug)]
pub struct ImportArgs {
    pub input: PathBuf,
    /// Joints .npy (T, 22, 3) to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Rotations .npy (T, 22, 4) to write (default: OUT with `_rotations.npy`).
    #[arg(long)]
    pub rotations: Option<PathBuf>,
    /// Name map file, `humanml3d_joint = BVH_joint` per line, for rigs the built-in table misses.
    #[arg(long)]
    pub name_map: Option<PathBuf>,
    /// Metres per file unit (default: detected from the leg length among m, cm, mm, inch).
    #[arg(long)]
    pub scale: Option<f32>,
}

pub fn run(args: BvhArgs) -> anyhow::Result<()> {
    match args.command {
        BvhCommand::Export(a) => export(a),
        BvhCommand::Import(a) => import(a),
    }
}

fn export(args: ExportArgs) -> anyhow::Result<()> {
    let inputs: Vec<&Path> = [&args.joints, &args.features, &args.rotations]
        .into_iter()
        .flatten()
        .map(PathBuf::as_path)
        .collect();
    check_outputs(&[OutputSpec::new(&args.out, "--out", &["bvh"])], &inputs)?;
    if args.rotations.is_some() && args.girdles != GirdleArg::Rigid {
        eprintln!("warning: --girdles applies to rotations fitted to positions; --rotations are written as given: ignored");
    }
    let units = match args.units {
        Units::Cm => ExportUnits::Centimetres,
        Units::M => ExportUnits::Metres,
    };
    let girdles = match args.girdles {
        GirdleArg::Rigid => Girdles::Rigid,
        GirdleArg::PerBone => Girdles::PerBone,
    };
    let bvh = match (&args.joints, &args.features) {
        (Some(path), _) => {
            let joints = motion_npy::read_joints(path)?;
            match &args.rotations {
                Some(rot_path) => {
                    let rotations = motion_npy::read_rotations(rot_path)?;
                    if rotations.len() != joints.len() {
                        bail!(
                            "{}: {} frames but {} has {}",
                            rot_path.display(),
                            rotations.len(),
                            path.display(),
                            joints.len()
                        );
                    }
                    let root: Vec<Vec3> = joints.iter().map(|f| f[0]).collect();
                    bvh_from_rotations(&rotations, &root, &TARGET_OFFSETS, FPS, units)
                }
                None => bvh_from_joints_with(&joints, FPS, units, girdles),
            }
        }
        (None, Some(path)) => {
            let features = motion_npy::read_features(path)?;
            let context = || format!("{}", path.display());
            match girdles {
                // 269: the features' own rotations; 263: a fit to the recovered joints.
                Girdles::Rigid => bvh_from_features(&features, FPS, units).with_context(context)?,
                // An explicit per-bone fit asks for rotations fitted to the joints either way.
                Girdles::PerBone => {
                    let joints = recover_joints(&features).with_context(context)?;
                    bvh_from_joints_with(&joints, FPS, units, girdles)
                }
            }
        }
        (None, None) => bail!("give --joints IN.npy or --features IN.npy"),
    };
    write_bvh_file(&args.out, &bvh)?;
    let unit = if units == ExportUnits::Centimetres {
        "cm"
    } else {
        "m"
    };
    println!(
        "wrote {} ({} frames, {} joints, {unit}, {FPS} fps, ZXY rotations)",
        args.out.display(),
        bvh.frames(),
        bvh.joints.len()
    );
    Ok(())
}

fn default_rotations_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or_else(|| "motion".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}_rotations.npy"))
}

fn import(args: ImportArgs) -> anyhow::Result<()> {
    let names = match &args.name_map {
        Some(path) => {
            let text = semboost_motion::io::read_text(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            NameMap::parse(&text).map_err(|e| e.in_file(path))?
        }
        None => NameMap::default(),
    };
    let options = ImportOptions {
        names,
        scale: args.scale,
        fps: FPS,
    };
    let rot_path = args
        .rotations
        .clone()
        .unwrap_or_else(|| default_rotations_path(&args.out));
    let outputs = [
        OutputSpec::new(&args.out, "--out", &["npy"]),
        OutputSpec::new(&rot_path, "--rotations", &["npy"]),
    ];
    let mut inputs = vec![args.input.as_path()];
    inputs.extend(args.name_map.as_deref());
    check_outputs(&outputs, &inputs)?;
    let bvh = read_bvh(&args.input)?;
    let motion = import_bvh(&bvh, &options).map_err(|e| e.in_file(&args.input))?;
    let mut outputs = OutputGroup::new();
    outputs.stage(&args.out, |tmp| {
        motion_npy::write_joints(tmp, &motion.joints)
    })?;
    outputs.stage(&rot_path, |tmp| {
        motion_npy::write_rotations(tmp, &motion.rotations)
    })?;
    outputs.commit()?;
    println!(
        "wrote {} and {} ({} frames at 20 fps from {} at {:.2} fps, {} m per file unit)",
        args.out.display(),
        rot_path.display(),
        motion.joints.len(),
        motion.source_frames,
        motion.source_fps,
        motion.scale
    );
    Ok(())
}
