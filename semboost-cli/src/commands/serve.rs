//! `semboost serve [--port 7860] [--host 127.0.0.1] [--checkpoint NAME=DIR]...`: the web page
//! and JSON API of `semboost-serve` (issue #20), with the shipped model by default. This module
//! only parses flags and loads checkpoints as `generate` does.

use std::io::Write;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;
use semboost_diffusion::LoadedModel;
use semboost_serve::{AppState, NamedModel};

/// Name of the shipped model on the page and in the API.
const SHIPPED: &str = "shipped";

/// Serve a web page (and JSON API) to type a prompt, watch the motion in 3D and download it.
#[derive(Args, Debug)]
pub struct ServeArgs {
    /// TCP port (0 picks a free one; the URL printed names it).
    #[arg(long, default_value_t = 7860)]
    pub port: u16,
    /// Address to listen on (loopback unless you mean to expose it).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: IpAddr,
    /// A checkpoint to serve as NAME=DIR; repeat to compare several. `shipped` alone is the
    /// built-in model. Default: the built-in model only.
    #[arg(long, value_name = "NAME=DIR")]
    pub checkpoint: Vec<String>,
}

pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    let device = crate::backend::device()?;
    let mut models = Vec::new();
    for (name, dir) in checkpoints(&args.checkpoint)? {
        let model =
            LoadedModel::load(&dir, &device).with_context(|| format!("checkpoint {name}"))?;
        eprintln!("loaded {name} from {}", dir.display());
        models.push(NamedModel::new(name, model));
    }
    let state = AppState::new(models)?;
    let addr = SocketAddr::new(args.host, args.port);
    semboost_serve::run(addr, state, |bound| {
        if !bound.ip().is_loopback() {
            eprintln!(
                "warning: listening on {}: other machines can reach this server",
                bound.ip()
            );
        }
        // One line on stdout with the URL, flushed: scripts read the port from it.
        println!("serving on http://{bound}/ (Ctrl-C stops)");
        let _ = std::io::stdout().flush();
    })?;
    Ok(())
}

/// `NAME=DIR` flags (or `shipped`) as names and directories; the shipped model when none.
fn checkpoints(flags: &[String]) -> anyhow::Result<Vec<(String, PathBuf)>> {
    if flags.is_empty() {
        return Ok(vec![(
            SHIPPED.into(),
            semboost_diffusion::pipeline::default_checkpoint()?,
        )]);
    }
    flags
        .iter()
        .map(|flag| match flag.split_once('=') {
            Some((name, dir)) if !name.is_empty() && !dir.is_empty() => {
                Ok((name.to_string(), PathBuf::from(dir)))
            }
            None if flag == SHIPPED => Ok((
                SHIPPED.into(),
                semboost_diffusion::pipeline::default_checkpoint()?,
            )),
            _ => bail!("--checkpoint {flag:?}: expected NAME=DIR (or `{SHIPPED}`)"),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoint_flags_name_their_directories() {
        let flags = ["camd=models/camd".to_string(), "mdm=/x/mdm".to_string()];
        let parsed = checkpoints(&flags).unwrap();
        assert_eq!(parsed[0], ("camd".into(), PathBuf::from("models/camd")));
        assert_eq!(parsed[1].0, "mdm");
        assert!(checkpoints(&["nameless".to_string()]).is_err());
        assert!(checkpoints(&["=dir".to_string()]).is_err());
    }
}
