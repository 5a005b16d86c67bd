"""Writes the small released-format files under testdata/released/ (issue #16).

Run once (Python with torch and OpenAI's CLIP code from PyPI: `pip install torch clip-anytorch`);
the tests only read what it wrote and never run Python.

What it writes, each in the exact on-disk form the real release uses:

* `clip/tiny_vit.pt`: a TorchScript archive written by `torch.jit` from OpenAI's model code (`clip.model.CLIP`, `convert_weights`: fp16 linear/conv/attention weights and
  projections, fp32 LayerNorms) and traced as `ViT-B-32.pt` is (`torch.jit.trace_module` of
  `forward`, `encode_text`, `encode_image`; written by torch 2.5, the last release whose
  `torch.jit` still exports `trace`/`load` — the script puts them back for newer ones). Text width 64 (not 512: sizes must come from
  the weights), 2 layers, heads = width // 64 = 1, embed dim 64 (= width, as a
  SemanticBoost model's text rows need), context 77, vocabulary 49408.
  The token embedding is stored in fp16 too and is zero except for the rows of the tokens the
  test captions use (random there), so the file stays small in git.
* `clip/tiny_state_dict.pt`: the same weights as `torch.save(model.state_dict())` (zip pickle).
* `clip/expected.safetensors`: what `clip.load(path, device="cpu", jit=False)` computes for the
  captions in `clip/captions.json`: `sentence` (B, 64) = `ln_final(x)[EOT] @ text_projection`,
  `words` (B, 77, 64) = `ln_final(x)` (SemanticBoost's `clip_text_embedding` rows), and `tokens`.
* `denoisers/*.pth|*.pt`: the fixture weights of testdata/reference/denoisers/* (the repos' real
  key names) in every container and attention layout the releases use:
  - `camd_ema.pth`: `torch.save({"ema": state_dict})` with both sinusoid tables and a
    `clip_model.*` tensor (as SemanticBoost's `weights/refined_decoder_norm.pth`);
  - `ncamd_packed.pth`: `{"ema": ...}` with every attention as packed `in_proj_weight` +
    `out_proj` (the layout `load_model_wo_clip` splits);
  - `mdm_bare.pt`: the state dict itself with both tables (older MDM releases);
  - `mdm_ema.pt`: `{"model": raw, "model_avg": ema}` (MDM trained with `--use_ema`), where
    `model` holds different (perturbed) weights so that picking the wrong entry is detected.
* `sample_config_camd.json`, `sample_config_ncamd.json`, `args_mdm.json`: the official config files
  (SemanticBoost `mdm/sample_config.json`, MDM `args.json` keys) with the fixtures' sizes.
* `smr/{features,joints,rotation_matrices}.npy`: SemanticBoost's own `recover_smr.py` on random 269 features (joints
  and the 6D block's rotation matrices), for the 269 recovery's golden test.
* `empty.pt`, `mdm_legacy.pt`: a `torch.save` pickle holding no tensors, and the MDM fixture
  in PyTorch's legacy (pre-1.6, non-zip) format.
"""

import json
import math
import os
import pickle
import sys

import numpy as np
import torch
from safetensors.torch import load_file, save_file

# torch 2.16 stopped exporting TorchScript's entry points (the code is still there); OpenAI's
# `clip.load` calls `torch.jit.load`, so put them back where older releases had them.
if not hasattr(torch.jit, "script"):
    torch.jit.script = torch.jit._script.script
if not hasattr(torch.jit, "load"):
    torch.jit.load = torch.jit._serialization.load

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
OUT = os.path.join(ROOT, "testdata", "released")
FIXTURES = os.path.join(ROOT, "testdata", "reference", "denoisers")

CAPTIONS = [
    "a person walks forward and waves.",
    "someone jumps.",
    "",
]


def pe_table(d, rows=5000):
    """The repos' PositionalEncoding buffer (5000, 1, D), sin/cos interleaved."""
    pe = torch.zeros(rows, d)
    position = torch.arange(0, rows, dtype=torch.float).unsqueeze(1)
    div_term = torch.exp(torch.arange(0, d, 2).float() * (-math.log(10000.0) / d))
    pe[:, 0::2] = torch.sin(position * div_term)
    pe[:, 1::2] = torch.cos(position * div_term)
    return pe.unsqueeze(0).transpose(0, 1).contiguous()


def write_clip():
    import clip
    import clip.model
    from clip.model import CLIP, convert_weights


    torch.manual_seed(16)
    width = 64
    model = CLIP(
        embed_dim=64,
        image_resolution=32,
        vision_layers=1,
        vision_width=64,
        vision_patch_size=16,
        context_length=77,
        vocab_size=49408,
        transformer_width=width,
        transformer_heads=width // 64,
        transformer_layers=2,
    )
    tokens = clip.tokenize(CAPTIONS)
    used = torch.unique(tokens)
    with torch.no_grad():
        # initialize_parameters leaves LayerNorms at exactly 1/0: perturb everything.
        for p in model.parameters():
            p.add_(torch.randn_like(p) * 0.02)
        keep = torch.zeros(model.token_embedding.weight.shape[0], dtype=torch.bool)
        keep[used] = True
        model.token_embedding.weight[~keep] = 0.0
    convert_weights(model)
    model.token_embedding.half()
    model.eval()
    os.makedirs(os.path.join(OUT, "clip"), exist_ok=True)
    jit_path = os.path.join(OUT, "clip", "tiny_vit.pt")
    # OpenAI's archives are traced modules (`clip.load(jit=True)` patches the device nodes of
    # their `forward`, `encode_image` and `encode_text` graphs): trace the same three methods.
    # (`torch.jit.script` cannot compile clip.model's LayerNorm subclass or CLIP.forward.)
    image = torch.randn(1, 3, 32, 32).half()
    traced = torch.jit.trace_module(
        model,
        {"forward": (image, tokens), "encode_text": tokens, "encode_image": image},
    )
    traced.save(jit_path)
    sd_path = os.path.join(OUT, "clip", "tiny_state_dict.pt")
    torch.save(model.state_dict(), sd_path)

    # The reference: OpenAI's own loader on the archive, in f32 on the CPU.
    ref, _ = clip.load(jit_path, device="cpu", jit=False)
    ref.eval()
    with torch.no_grad():
        x = ref.token_embedding(tokens).type(ref.dtype) + ref.positional_embedding.type(ref.dtype)
        x = ref.transformer(x.permute(1, 0, 2)).permute(1, 0, 2)
        words = ref.ln_final(x).type(ref.dtype)
        sentence = words[torch.arange(words.shape[0]), tokens.argmax(dim=-1)] @ ref.text_projection
        assert torch.allclose(sentence, ref.encode_text(tokens), atol=1e-6)
    save_file(
        {
            "tokens": tokens.to(torch.int64).contiguous(),
            "sentence": sentence.float().contiguous(),
            "words": words.float().contiguous(),
        },
        os.path.join(OUT, "clip", "expected.safetensors"),
    )
    with open(os.path.join(OUT, "clip", "captions.json"), "w") as f:
        json.dump(CAPTIONS, f, indent=1)
    print("clip:", os.path.getsize(jit_path), "bytes (archive)", os.path.getsize(sd_path), "(state dict)")


def fixture_weights(name):
    return load_file(os.path.join(FIXTURES, name, "weights.safetensors"))


def with_tables(sd, d):
    sd = dict(sd)
    sd["sequence_pos_encoder.pe"] = pe_table(d)
    sd["embed_timestep.sequence_pos_encoder.pe"] = pe_table(d)
    return sd


def pack_attention(sd):
    """wq/wk/wv/wo -> nn.MultiheadAttention's in_proj_weight (q|k|v rows) and out_proj."""
    out = {}
    stems = sorted({k[: -len("wq.weight")] for k in sd if k.endswith("wq.weight")})
    for stem in stems:
        out[stem + "in_proj_weight"] = torch.cat([sd[stem + n + ".weight"] for n in ("wq", "wk", "wv")], 0)
        if stem + "wq.bias" in sd:
            out[stem + "in_proj_bias"] = torch.cat([sd[stem + n + ".bias"] for n in ("wq", "wk", "wv")], 0)
        out[stem + "out_proj.weight"] = sd[stem + "wo.weight"]
        if stem + "wo.bias" in sd:
            out[stem + "out_proj.bias"] = sd[stem + "wo.bias"]
    for k, v in sd.items():
        if not any(k.startswith(s) and k[len(s):].split(".")[0] in ("wq", "wk", "wv", "wo") for s in stems):
            out[k] = v
    return out


def write_denoisers():
    d = 32
    os.makedirs(os.path.join(OUT, "denoisers"), exist_ok=True)
    camd = with_tables(fixture_weights("camd"), d)
    camd["clip_model.positional_embedding"] = torch.randn(77, 512)
    torch.save({"ema": camd}, os.path.join(OUT, "denoisers", "camd_ema.pth"))
    ncamd = pack_attention(fixture_weights("ncamd"))
    torch.save({"ema": ncamd}, os.path.join(OUT, "denoisers", "ncamd_packed.pth"))
    mdm = with_tables(fixture_weights("mdm"), d)
    torch.save(mdm, os.path.join(OUT, "denoisers", "mdm_bare.pt"))
    raw = {k: v + 0.5 if v.dtype.is_floating_point and "pe" not in k else v for k, v in mdm.items()}
    torch.save({"model": raw, "model_avg": mdm}, os.path.join(OUT, "denoisers", "mdm_ema.pt"))
    torch.save(
        fixture_weights("mdm"),
        os.path.join(OUT, "denoisers", "mdm_legacy.pt"),
        _use_new_zipfile_serialization=False,
    )
    torch.save({"epoch": 3, "note": "no weights here"}, os.path.join(OUT, "denoisers", "empty.pt"))


def text64(sd):
    """The same model for a 64-wide text encoder: embed_text keeps its first 64 input columns."""
    sd = dict(sd)
    sd["embed_text.weight"] = sd["embed_text.weight"][:, :64].contiguous()
    return sd


def write_import_checkpoints():
    """Checkpoints whose text width is the tiny CLIP's (64), for import -> generate."""
    clip_sd = torch.jit.load(os.path.join(OUT, "clip", "tiny_vit.pt"), map_location="cpu").state_dict()
    camd = text64(fixture_weights("camd"))
    torch.save({"ema": camd}, os.path.join(OUT, "denoisers", "camd_text64.pth"))
    # SemanticBoost's MDM holds its CLIP as `clip_model` (fp16 after convert_weights): a
    # release may carry it.
    ncamd = text64(fixture_weights("ncamd"))
    ncamd.update({"clip_model." + k: v for k, v in clip_sd.items()})
    torch.save({"ema": ncamd}, os.path.join(OUT, "denoisers", "ncamd_text64_with_clip.pth"))
    mdm = text64(fixture_weights("mdm"))
    torch.save({"model": mdm, "model_avg": mdm}, os.path.join(OUT, "denoisers", "mdm_text64.pt"))


def write_smr_recovery(repo):
    """`mdm/dataset/recover_smr.py` of a SemanticBoost checkout on random 269 features: the
    joints `recover_from_ric` gives and the rotation matrices `recover_pose_from_smr` builds
    from the 6D block (`SMPLX/rotation_conversions.rotation_6d_to_matrix`)."""
    sys.path.insert(0, repo)
    from mdm.dataset.recover_smr import recover_from_ric
    from SMPLX.rotation_conversions import rotation_6d_to_matrix

    g = torch.Generator().manual_seed(269)
    frames = 24
    data = torch.randn(frames, 269, generator=g) * 0.3
    data[:, 0] *= 0.1  # root angular velocity (rad/frame)
    data[:, 3] += 0.9  # root height
    joints = recover_from_ric(data.clone(), 22)
    pose = data[:, 4 + 21 * 3 : 10 + 21 * 9].reshape(frames, 22, 6)
    matrices = rotation_6d_to_matrix(pose)
    os.makedirs(os.path.join(OUT, "smr"), exist_ok=True)
    for name, value in (("features", data), ("joints", joints), ("rotation_matrices", matrices)):
        np.save(os.path.join(OUT, "smr", f"{name}.npy"), value.numpy().astype(np.float32))


def write_configs():
    base = {
        "local": False, "num_frames": 196, "ema": True, "rep": "smr",
        "dataset_path": "paths/local_amass.json", "dataset": "humanml",
        "model_path": "weights/refined_decoder_norm.pth", "control_signal": None,
        "noise_schedule": "cosine", "diffusion_steps": 1000, "sigma_small": True,
        "layers": 2, "heads": 4, "ff_size": 128, "latent_dim": 32, "cond_mask_prob": 0.1,
        "unconstrained": False, "arch": "llama_decoder_static", "encode_full": 2, "txt_tokens": 1,
        "guidance_param": 2.5, "conv_bias": False, "conv_norm": "rmsnorm", "conv_activate": "silu",
        "trans_activate": "swiglu",
    }
    with open(os.path.join(OUT, "sample_config.json"), "w") as f:
        json.dump(base, f, indent=2)
    # MDM's args.json keys (humanml_trans_enc_512); `ff_size` / `heads` are not MDM keys
    # (its get_model_args fixes 1024 / 4): the fixture's 128 is given under SemanticBoost's names.
    mdm = {
        "arch": "trans_enc", "batch_size": 64, "cond_mask_prob": 0.1, "cuda": True, "data_dir": "",
        "dataset": "humanml", "device": 0, "diffusion_steps": 1000, "emb_trans_dec": False,
        "eval_batch_size": 32, "eval_during_training": False, "eval_num_samples": 1000,
        "eval_rep_times": 3, "eval_split": "test", "lambda_fc": 0.0, "lambda_rcxyz": 0.0,
        "lambda_vel": 0.0, "latent_dim": 32, "layers": 2, "log_interval": 1000, "lr": 0.0001,
        "lr_anneal_steps": 0, "noise_schedule": "cosine", "num_frames": 60, "num_steps": 600000,
        "overwrite": False, "resume_checkpoint": "", "save_dir": "save/humanml_trans_enc_512",
        "save_interval": 50000, "seed": 10, "sigma_small": True, "train_platform_type": "NoPlatform",
        "unconstrained": False, "weight_decay": 0.0, "text_encoder_type": "clip", "mask_frames": False,
        "pos_embed_max_len": 5000, "ff_size": 128,
    }
    with open(os.path.join(OUT, "args_mdm.json"), "w") as f:
        json.dump(mdm, f, indent=4)
    rng = np.random.default_rng(16)
    for width, suffix in ((269, "_smr"), (263, "")):
        np.save(os.path.join(OUT, f"Mean{suffix}.npy"), rng.normal(0, 0.1, width).astype(np.float32))
        np.save(os.path.join(OUT, f"Std{suffix}.npy"), rng.uniform(0.5, 1.5, width).astype(np.float32))


if __name__ == "__main__":
    # `python make_released_fixtures.py [PARTS...] [--semanticboost DIR]`: DIR is a checkout of
    # blackgold3/SemanticBoost (commit 37c8269), needed for the `smr` part only.
    args = sys.argv[1:]
    repo = None
    if "--semanticboost" in args:
        i = args.index("--semanticboost")
        repo = args[i + 1]
        del args[i : i + 2]
    parts = args or ["clip", "denoisers", "import", "configs"] + (["smr"] if repo else [])
    if "clip" in parts:
        write_clip()
    if "denoisers" in parts:
        write_denoisers()
    if "import" in parts:
        write_import_checkpoints()
    if "configs" in parts:
        write_configs()
    if "smr" in parts:
        write_smr_recovery(repo)
