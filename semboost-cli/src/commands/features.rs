//! `semboost features`: joints (T, 22, 3) → HumanML3D 263 features, or SemanticBoost 269
//! features with the joint rotations (T, 22, 4).

use std::path::PathBuf;

use clap::Args;
use semboost_motion::features::Representation;
use semboost_motion::io::convert::joints_file_to_features;

#[derive(Args, Debug)]
pub struct FeaturesArgs {
    /// Joint positions, .npy (T, 22, 3), Y up, metres, 20 fps.
    #[arg(long)]
    pub joints: PathBuf,
    /// Output features, .npy (T-1, 263 or 269).
    #[arg(long)]
    pub out: PathBuf,
    /// Joint rotations, .npy (T, 22, 4) [w, x, y, z], local, root in the world frame (for 269).
    #[arg(long)]
    pub rotations: Option<PathBuf>,
    /// Representation: 263 (HumanML3D) or 269 (needs --rotations). Default: 269 when
    /// --rotations is given, else 263.
    #[arg(long)]
    pub repr: Option<Representation>,
}

pub fn run(args: FeaturesArgs) -> anyhow::Result<()> {
    let repr = args.repr.unwrap_or(if args.rotations.is_some() {
        Representation::Rot269
    } else {
        Representation::Hml263
    });
    let shape = joints_file_to_features(&args.joints, args.rotations.as_deref(), repr, &args.out)?;
    println!("wrote {} ({} x {})", args.out.display(), shape[0], shape[1]);
    Ok(())
}
