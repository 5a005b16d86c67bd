"""Writes testdata/t2m_evaluator/: the official T2M evaluator's files in their real formats, at
small sizes, with the outputs the reference computes from them (issue #16, item 5).

Run once; the tests only read what it wrote and never run Python:

    git clone https://github.com/EricGuo5513/text-to-motion /tmp/t2m-ref   # or any checkout
    /work/venv-torch25/bin/python benches/reference/make_t2m_evaluator_fixtures.py --reference /tmp/t2m-ref

The networks are the reference's own classes: the script imports `networks/modules.py`
(`MovementConvEncoder`, `TextEncoderBiGRUCo`, `MotionEncoderBiGRUCo`), `networks/evaluator_wrapper.py`
(`build_models`, which loads `finest.tar` with `torch.load` + strict `load_state_dict`, and
`EvaluatorModelWrapper.get_co_embeddings`, which computes the expected embeddings) and
`utils/word_vectorizer.py` (`WordVectorizer`, `POS_enumerator`) from the checkout. Only the
caption preparation of `data/dataset.py::Text2MotionDatasetV2.__getitem__` is copied here
(`prepare_caption`): importing that module needs spaCy.

What it writes, as the reference lays the files out (`checkpoints/t2m/...` and `glove/` at the
repository root):

* `checkpoints/t2m/text_mot_match/model/finest.tar`: `torch.save` of the dict
  `TextMotionMatchTrainer.save` writes: the state dicts `text_encoder`, `motion_encoder`,
  `movement_encoder`, the Adam state dicts `opt_text_encoder`, `opt_motion_encoder` (after one
  real step, so they hold tensors and param groups), `epoch` and `iter`. Seeded random weights
  under the real key names; sizes are small (word 8, text hidden 10, movement 16 → 12, motion
  hidden 14, co-embedding 8) except the pose width, 263 (HumanML3D's `dim_pose`: the evaluator
  reads the dataset's features), and the 15 POS tags.
* `finest_legacy.tar`: the same dict saved with `_use_new_zipfile_serialization=False` (the
  pre-1.6 format).
* `finest_text_encoder_only.tar`: `{"text_encoder": ..., "epoch": 1}`, a file lacking the other
  state dicts (for the error naming the missing key).
* `checkpoints/t2m/Comp_v6_KLD01/meta/{mean,std}.npy`: `np.save` of float32 (263,) statistics.
* `glove/our_vab_words.pkl`, `glove/our_vab_idx.pkl`: copied byte for byte from the reference
  repository's `glove/` (the real 4199-word vocabulary, pickle protocol 3, as the evaluator ships).
* `glove/our_vab_data.npy`: seeded random float32 (4199, 8) vectors (the real file is 300-wide).
* `cases/motions.npy` (3, 40, 263) raw features, `cases/cases.json`: captions (`word/POS`
  tokens as HumanML3D `texts/*.txt` lines carry them), motion lengths, the prepared caption
  inputs (`sent_len`, POS indices) and the reference's text and motion embeddings, both in input
  order and in the wrapper's descending-length order (`align_idx`).
"""

import argparse
import json
import os
import pickle
import shutil
import sys
from argparse import Namespace

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "..", "testdata", "t2m_evaluator")

SEED = 16
DIM_POSE = 263
SIZES = dict(
    dim_word=8,
    dim_text_hidden=10,
    dim_movement_enc_hidden=16,
    dim_movement_latent=12,
    dim_motion_hidden=14,
    dim_coemb_hidden=8,
)
MAX_TEXT_LEN = 20
UNIT_LENGTH = 4
M_LENS = [32, 40, 24]
MAX_FRAMES = 40

# HumanML3D-style `word/POS` tokens: VIP words (walk, left, hand, slowly), a tag outside the
# enumerator (PROPN, CCONJ), a word outside the vocabulary (zyzzyva), and one caption longer
# than max_text_len (cropped to 20 tokens).
CAPTIONS = [
    ("a man walks forward slowly.", "a/DET man/NOUN walk/VERB forward/ADV slowly/ADV"),
    (
        "the person raises the left hand and waves it, then zyzzyva.",
        "the/DET person/NOUN raise/VERB the/DET left/ADJ hand/NOUN and/CCONJ wave/VERB "
        "it/PRON then/ADV zyzzyva/PROPN",
    ),
    (
        "a person jumps up and down on the spot, turns around, kicks with the right foot "
        "and sits on the chair.",
        "a/DET person/NOUN jump/VERB up/ADP and/CCONJ down/ADP on/ADP the/DET spot/NOUN "
        "turn/VERB around/ADV kick/VERB with/ADP the/DET right/ADJ foot/NOUN and/CCONJ "
        "sit/VERB on/ADP the/DET chair/NOUN",
    ),
]


def prepare_caption(tokens, w_vectorizer, max_text_len):
    """`Text2MotionDatasetV2.__getitem__`'s caption part (data/dataset.py), copied verbatim."""
    if len(tokens) < max_text_len:
        # pad with "unk"
        tokens = ["sos/OTHER"] + tokens + ["eos/OTHER"]
        sent_len = len(tokens)
        tokens = tokens + ["unk/OTHER"] * (max_text_len + 2 - sent_len)
    else:
        # crop
        tokens = tokens[:max_text_len]
        tokens = ["sos/OTHER"] + tokens + ["eos/OTHER"]
        sent_len = len(tokens)
    pos_one_hots = []
    word_embeddings = []
    for token in tokens:
        word_emb, pos_oh = w_vectorizer[token]
        pos_one_hots.append(pos_oh[None, :])
        word_embeddings.append(word_emb[None, :])
    pos_one_hots = np.concatenate(pos_one_hots, axis=0)
    word_embeddings = np.concatenate(word_embeddings, axis=0)
    return word_embeddings, pos_one_hots, sent_len


def randomize(module, generator):
    """Seeded normal weights for every parameter (std 0.3 keeps the GRUs away from saturation)."""
    with torch.no_grad():
        for p in module.parameters():
            p.copy_(torch.randn(p.shape, generator=generator) * 0.3)


def one_adam_step(modules, lr=1e-4):
    """An Adam state dict with real entries, as the trainer's `opt_*` keys hold."""
    params = [p for m in modules for p in m.parameters()]
    opt = torch.optim.Adam(params, lr=lr)
    loss = sum((p ** 2).sum() for p in params)
    loss.backward()
    opt.step()
    opt.zero_grad()
    return opt.state_dict()


def write_checkpoint(out, mods):
    from networks.modules import MotionEncoderBiGRUCo, MovementConvEncoder, TextEncoderBiGRUCo

    g = torch.Generator().manual_seed(SEED)
    movement = MovementConvEncoder(DIM_POSE - 4, SIZES["dim_movement_enc_hidden"], SIZES["dim_movement_latent"])
    text = TextEncoderBiGRUCo(SIZES["dim_word"], mods["pos"], SIZES["dim_text_hidden"], SIZES["dim_coemb_hidden"], "cpu")
    motion = MotionEncoderBiGRUCo(SIZES["dim_movement_latent"], SIZES["dim_motion_hidden"], SIZES["dim_coemb_hidden"], "cpu")
    for m in (movement, text, motion):
        randomize(m, g)
    # Snapshot the weights before the optimizer step moves them: the step only fills `opt_*`.
    weights = {k: {n: t.clone() for n, t in m.state_dict().items()} for k, m in
               (("text_encoder", text), ("motion_encoder", motion), ("movement_encoder", movement))}
    state = {
        "text_encoder": weights["text_encoder"],
        "motion_encoder": weights["motion_encoder"],
        "movement_encoder": weights["movement_encoder"],
        "opt_text_encoder": one_adam_step([text]),
        "opt_motion_encoder": one_adam_step([motion]),
        "epoch": 7,
        "iter": 1234,
    }
    model_dir = os.path.join(out, "checkpoints", "t2m", "text_mot_match", "model")
    os.makedirs(model_dir, exist_ok=True)
    torch.save(state, os.path.join(model_dir, "finest.tar"))
    torch.save(state, os.path.join(out, "finest_legacy.tar"), _use_new_zipfile_serialization=False)
    # A checkpoint of another trainer: only a text encoder (the evaluator's other keys absent).
    torch.save({"text_encoder": weights["text_encoder"], "epoch": 1},
               os.path.join(out, "finest_text_encoder_only.tar"))


def write_meta(out, rng):
    meta = os.path.join(out, "checkpoints", "t2m", "Comp_v6_KLD01", "meta")
    os.makedirs(meta, exist_ok=True)
    mean = rng.normal(0.0, 0.5, DIM_POSE).astype(np.float32)
    std = rng.uniform(0.5, 2.0, DIM_POSE).astype(np.float32)
    np.save(os.path.join(meta, "mean.npy"), mean)
    np.save(os.path.join(meta, "std.npy"), std)
    return mean, std


def write_glove(out, reference, rng):
    glove = os.path.join(out, "glove")
    os.makedirs(glove, exist_ok=True)
    for name in ("our_vab_words.pkl", "our_vab_idx.pkl"):
        shutil.copyfile(os.path.join(reference, "glove", name), os.path.join(glove, name))
    with open(os.path.join(glove, "our_vab_words.pkl"), "rb") as f:
        words = pickle.load(f)
    vectors = rng.normal(0.0, 1.0, (len(words), SIZES["dim_word"])).astype(np.float32)
    np.save(os.path.join(glove, "our_vab_data.npy"), vectors)
    return glove


def load_wrapper(out):
    """The reference's `EvaluatorModelWrapper` at the fixture's sizes: `build_models` reads
    finest.tar as the reference does; `__init__` would force the real sizes, so it is skipped."""
    from networks.evaluator_wrapper import EvaluatorModelWrapper, build_models
    from utils.word_vectorizer import POS_enumerator

    opt = Namespace(
        dim_pose=DIM_POSE,
        dim_pos_ohot=len(POS_enumerator),
        device=torch.device("cpu"),
        checkpoints_dir=os.path.join(out, "checkpoints"),
        dataset_name="t2m",
        unit_length=UNIT_LENGTH,
        max_text_len=MAX_TEXT_LEN,
        **SIZES,
    )
    wrapper = EvaluatorModelWrapper.__new__(EvaluatorModelWrapper)
    wrapper.text_encoder, wrapper.motion_encoder, wrapper.movement_encoder = build_models(opt)
    wrapper.opt = opt
    wrapper.device = opt.device
    for m in (wrapper.text_encoder, wrapper.motion_encoder, wrapper.movement_encoder):
        m.eval()
    return wrapper


def write_cases(out, glove, mean, std, rng):
    from utils.word_vectorizer import POS_enumerator, WordVectorizer

    w_vectorizer = WordVectorizer(glove, "our_vab")
    wrapper = load_wrapper(out)
    prepared = [prepare_caption(tokens.split(" "), w_vectorizer, MAX_TEXT_LEN) for _, tokens in CAPTIONS]
    raw = rng.normal(0.0, 1.0, (len(M_LENS), MAX_FRAMES, DIM_POSE)).astype(np.float32)
    for i, n in enumerate(M_LENS):
        raw[i, n:] = 0.0
    motions = np.zeros_like(raw)
    for i, n in enumerate(M_LENS):
        # Z normalisation of the valid frames, zero padding after them (`Text2MotionDatasetV2`).
        motions[i, :n] = (raw[i, :n] - mean) / std

    # The reference's collate_fn sorts a batch by sent_len (pack_padded_sequence needs it);
    # sorting captions and motions together keeps each pair together.
    by_sent = sorted(range(len(CAPTIONS)), key=lambda i: prepared[i][2], reverse=True)
    word_embs = torch.tensor(np.stack([prepared[i][0] for i in by_sent]))
    pos_ohot = torch.tensor(np.stack([prepared[i][1] for i in by_sent]))
    cap_lens = torch.tensor([prepared[i][2] for i in by_sent])
    m_lens = torch.tensor([M_LENS[i] for i in by_sent])
    text_emb, motion_emb = wrapper.get_co_embeddings(
        word_embs, pos_ohot, cap_lens, torch.tensor(motions[by_sent]), m_lens)
    align_idx = np.argsort(m_lens.tolist())[::-1].copy()
    # Back to input order: sorted row r is batch row align_idx[r], which is input by_sent[...].
    text_in = np.zeros((len(CAPTIONS), SIZES["dim_coemb_hidden"]), np.float32)
    motion_in = np.zeros_like(text_in)
    for r, b in enumerate(align_idx):
        text_in[by_sent[b]] = text_emb[r].numpy()
        motion_in[by_sent[b]] = motion_emb[r].numpy()

    os.makedirs(os.path.join(out, "cases"), exist_ok=True)
    np.save(os.path.join(out, "cases", "motions.npy"), raw)
    inverse = {v: k for k, v in POS_enumerator.items()}
    cases = {
        "made_by": "benches/reference/make_t2m_evaluator_fixtures.py",
        "sizes": dict(SIZES, dim_pose=DIM_POSE, dim_pos_ohot=len(POS_enumerator)),
        "max_text_len": MAX_TEXT_LEN,
        "captions": [
            {
                "text": text,
                "tokens": tokens.split(" "),
                "sent_len": int(p[2]),
                "pos": [inverse[int(k)] for k in p[1].argmax(axis=1)],
                "word_embs": p[0].astype(np.float32).tolist(),
            }
            for (text, tokens), p in zip(CAPTIONS, prepared)
        ],
        "m_lens": M_LENS,
        "text_embeddings": text_in.tolist(),
        "motion_embeddings": motion_in.tolist(),
        "wrapper_batch_order": by_sent,
        "wrapper_align_idx": align_idx.tolist(),
        "wrapper_text_embeddings": text_emb.numpy().tolist(),
        "wrapper_motion_embeddings": motion_emb.numpy().tolist(),
    }
    with open(os.path.join(out, "cases", "cases.json"), "w") as f:
        json.dump(cases, f, indent=1)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--reference", required=True, help="a checkout of EricGuo5513/text-to-motion")
    parser.add_argument("--out", default=OUT)
    args = parser.parse_args()
    sys.path.insert(0, os.path.abspath(args.reference))
    from utils.word_vectorizer import POS_enumerator

    torch.manual_seed(SEED)
    rng = np.random.default_rng(SEED)
    out = os.path.abspath(args.out)
    write_checkpoint(out, {"pos": len(POS_enumerator)})
    mean, std = write_meta(out, rng)
    glove = write_glove(out, args.reference, rng)
    write_cases(out, glove, mean, std, rng)
    print("wrote", out)


if __name__ == "__main__":
    main()
