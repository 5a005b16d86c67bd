"""Paper-size stand-ins for the released files, for the import benchmark (issue #16).

Nothing here is committed: it writes under `runs/paper_release/` (git-ignored) what a user of the
real release has, at the real sizes, with random weights:

* `ViT-B-32.pt`: OpenAI's CLIP ViT-B/32 architecture (`clip.model.CLIP`, the sizes
  `build_model` infers from the real file: embed 512, image 224, 12 vision layers of width 768,
  patch 32, context 77, vocabulary 49408, text width 512, 8 heads, 12 layers), `convert_weights`
  (fp16) and traced with `torch.jit.trace_module`, as the real archive is.
* `refined_decoder_norm.pth`: SemanticBoost's `mdm.model.mdm.MDM` in mode `camd` at the sizes of
  `mdm/sample_config.json` (D 512, 8 layers, 4 heads, ff 1024), built by the repo's own code
  (its `clip.load` stubbed to return the CLIP above instead of downloading), saved as
  `torch.save({"ema": model.state_dict()})` — `clip_model.*` included, as the repo's
  `state_dict()` has it.
* `Mean_smr.npy`, `Std_smr.npy`, `sample_config.json`.

Usage: python make_paper_size_release.py --semanticboost DIR  (a checkout of
blackgold3/SemanticBoost; torch with `torch.jit.trace_module`, e.g. 2.5).
"""

import json
import os
import sys

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "..", "runs", "paper_release")


def vit_b_32():
    from clip.model import CLIP, convert_weights

    model = CLIP(512, 224, 12, 768, 32, 77, 49408, 512, 8, 12)
    convert_weights(model)
    return model.eval()


def main():
    repo = sys.argv[sys.argv.index("--semanticboost") + 1]
    os.makedirs(OUT, exist_ok=True)
    torch.manual_seed(0)
    clip_path = os.path.join(OUT, "ViT-B-32.pt")
    if not os.path.exists(clip_path):
        write_clip(clip_path)
    build_semanticboost(repo)


def write_clip(path):
    clip_model = vit_b_32()
    tokens = torch.zeros(1, 77, dtype=torch.long)
    tokens[0, :3] = torch.tensor([49406, 320, 49407])
    image = torch.randn(1, 3, 224, 224).half()
    traced = torch.jit.trace_module(
        clip_model, {"forward": (image, tokens), "encode_text": tokens, "encode_image": image}
    )
    traced.save(path)


def build_semanticboost(repo):
    """The repo's MDM in mode camd; `activation` is what create_model_and_diffusion passes as
    `trans_activate` (swiglu)."""
    sys.path.insert(0, repo)
    import mdm.model.clip as sb_clip
    from mdm.model.mdm import MDM

    sb_clip.load = lambda *args, **kwargs: (vit_b_32(), None)
    with open(os.path.join(repo, "mdm", "sample_config.json")) as f:
        config = json.load(f)
    model = MDM(
        njoints=269, nfeats=1, latent_dim=512, ff_size=1024, num_layers=8, num_heads=4,
        dropout=0.1, activation="swiglu", dataset="humanml", clip_dim=512,
        arch="llama_decoder_static", clip_version="ViT-B/32", local=False, encode_full=2,
        txt_tokens=1, num_frames=196, json_dict={"clip": None}, conv_bias=False,
        conv_norm="rmsnorm", conv_activate="silu", trans_activate="swiglu", quantization=False,
        cond_mode="text", cond_mask_prob=0.1, data_rep="hml_vec", dataset_path=None,
    )
    torch.save({"ema": model.state_dict()}, os.path.join(OUT, "refined_decoder_norm.pth"))
    with open(os.path.join(OUT, "sample_config.json"), "w") as f:
        json.dump(config, f, indent=2)
    rng = np.random.default_rng(0)
    np.save(os.path.join(OUT, "Mean_smr.npy"), rng.normal(0, 0.1, 269).astype(np.float32))
    np.save(os.path.join(OUT, "Std_smr.npy"), rng.uniform(0.5, 1.5, 269).astype(np.float32))
    print("wrote", OUT)


if __name__ == "__main__":
    main()
