//! `semboost forward --fixture DIR --out OUT.safetensors`: runs a denoiser reference fixture
//! (`config.json`, `weights.safetensors`, `inputs.safetensors`; format of
//! `testdata/reference/denoisers`) and writes every output (cond, uncond, guided per case)
//! under the fixture's output names, atomically. A debugging aid for golden checks, and the
//! check that a released checkpoint file reads as the reference does: `--weights` replaces
//! `weights.safetensors` with any supported checkpoint (`.safetensors`, `.pth`/`.pt`/`.tar`;
//! containers `ema`, `model_avg`/`model` or a bare state dict; split or packed attention).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use safetensors::{Dtype, View};
use semboost_model::reference::Fixture;

/// Arguments of `semboost forward`.
#[derive(Args, Debug)]
pub struct ForwardArgs {
    /// Fixture folder with config.json, weights.safetensors and inputs.safetensors.
    #[arg(long)]
    pub fixture: PathBuf,
    /// Checkpoint to load instead of the folder's weights.safetensors (.safetensors, .pth,
    /// .pt or .tar; SemanticBoost `ema`, MDM `model_avg`/`model` or a bare state dict).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Output safetensors file (x0_cond*, x0_uncond*, x0_guided*).
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One float32 tensor ready for serialisation.
struct F32Tensor {
    shape: Vec<usize>,
    bytes: Vec<u8>,
}

impl View for &F32Tensor {
    fn dtype(&self) -> Dtype {
        Dtype::F32
    }
    fn shape(&self) -> &[usize] {
        &self.shape
    }
    fn data(&self) -> std::borrow::Cow<'_, [u8]> {
        std::borrow::Cow::Borrowed(&self.bytes)
    }
    fn data_len(&self) -> usize {
        self.bytes.len()
    }
}

/// Runs the command.
pub fn run(args: ForwardArgs) -> anyhow::Result<()> {
    let inputs = [
        args.fixture.join("weights.safetensors"),
        args.fixture.join("inputs.safetensors"),
    ];
    let mut inputs: Vec<&std::path::Path> = inputs.iter().map(PathBuf::as_path).collect();
    inputs.extend(args.weights.as_deref());
    semboost_motion::io::check_outputs(
        &[semboost_motion::io::OutputSpec::new(
            &args.out,
            "--out",
            &["safetensors"],
        )],
        &inputs,
    )?;
    let device = crate::backend::device()?;
    let fixture = Fixture::open(&args.fixture)?;
    let model = match &args.weights {
        Some(weights) => fixture.load_model_from(weights, &device)?,
        None => fixture.load_model(&device)?,
    };
    let outputs = fixture.run(&model, &device)?;
    let mut tensors = Vec::with_capacity(outputs.len());
    for (name, tensor) in outputs {
        let shape = tensor.dims().to_vec();
        let values = tensor
            .into_data()
            .try_to_vec::<f32>()
            .map_err(|e| anyhow::anyhow!("output {name}: {e:?}"))?;
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        tensors.push((name, F32Tensor { shape, bytes }));
    }
    let bytes = safetensors::serialize(tensors.iter().map(|(n, t)| (n.as_str(), t)), None)
        .context("serialising outputs")?;
    semboost_motion::io::atomic_write_bytes(&args.out, &bytes)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let names: Vec<&str> = tensors.iter().map(|(n, _)| n.as_str()).collect();
    if args.json {
        let summary = serde_json::json!({
            "fixture": args.fixture, "arch": fixture.arch, "out": args.out, "outputs": names,
        });
        println!("{summary}");
    } else {
        println!(
            "{}: {} ({}) -> {} [{}]",
            args.fixture.display(),
            fixture.arch,
            names.len(),
            args.out.display(),
            names.join(", ")
        );
    }
    Ok(())
}
