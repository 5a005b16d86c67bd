//! `semboost joints`: features (T, F) or (B, T, F), F = 263 or 269 → joints (…, T, 22, 3).

use std::path::PathBuf;

use clap::Args;
use semboost_motion::io::convert::features_file_to_joints;

#[derive(Args, Debug)]
pub struct JointsArgs {
    /// Features, .npy (T, F) or (B, T, F); 263 or 269 is detected from F.
    #[arg(long)]
    pub features: PathBuf,
    /// Output joints, .npy (T, 22, 3) or (B, T, 22, 3).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the joint rotations stored in 269 features, .npy (…, T, 22, 4).
    #[arg(long)]
    pub rotations_out: Option<PathBuf>,
}

pub fn run(args: JointsArgs) -> anyhow::Result<()> {
    let shape = features_file_to_joints(&args.features, &args.out, args.rotations_out.as_deref())?;
    println!("wrote {} {:?}", args.out.display(), shape);
    Ok(())
}
