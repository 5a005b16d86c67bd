#!/usr/bin/env python3
"""Writes the committed seed inputs of the fuzz targets to fuzz/seeds/<target>/ (issue #18).

Small, hand-made inputs that reach the readers' branches the test files do not: every dtype and
byte order of `.npy`, legacy and zip `torch.save` pickles, a TorchScript archive, safetensors of
every float type, packed attention, containers, a WordPiece `tokenizer.json`. Needs numpy and
torch (only to regenerate the seeds; the fuzz runs do not). Run from the repository root:
`python3 fuzz/make_seeds.py`. scripts/fuzz.sh adds the test files of testdata/ and configs/.
"""
import io
import json
import os
import struct
import zipfile

import numpy as np
import torch

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "seeds")


def put(target, name, data):
    os.makedirs(os.path.join(ROOT, target), exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(ROOT, target, name), "wb") as f:
        f.write(data)


def npy_bytes(array, **kw):
    buf = io.BytesIO()
    np.lib.format.write_array(buf, array, **kw)
    return buf.getvalue()


def npy_seeds():
    rng = np.random.default_rng(18)
    put("npy", "joints_f4.npy", npy_bytes(rng.standard_normal((2, 22, 3)).astype("<f4")))
    put("npy", "rot_f8_be.npy", npy_bytes(rng.standard_normal((1, 22, 4)).astype(">f8")))
    put("npy", "features_v2.npy", npy_bytes(rng.standard_normal((3, 5)).astype("<f4"), version=(2, 0)))
    put("npy", "fortran.npy", npy_bytes(np.asfortranarray(np.ones((2, 3), "<f4"))))
    put("npy", "int.npy", npy_bytes(np.arange(4, dtype="<i8")))
    put("npy", "scalar.npy", npy_bytes(np.array(1.5, "<f4")))
    put("npy", "empty.npy", npy_bytes(np.zeros((0, 263), "<f4")))
    put("npy", "nan.npy", npy_bytes(np.array([1.0, np.nan], "<f4")))
    put("npy", "structured.npy", npy_bytes(np.zeros(2, dtype=[("a", "<f4"), ("b", "<i2")])))


def control_seeds():
    """Control targets (issue #40): sparse waypoints, a dense x/y/z path, joint targets with a
    free height."""
    waypoints = np.full((6, 2), np.nan, "<f4")
    waypoints[0], waypoints[5] = [0, 0], [0.5, 0.3]
    put("control", "waypoints.npy", npy_bytes(waypoints))
    line = np.stack([np.linspace(0, 1, 5), np.full(5, 0.9), np.zeros(5)], 1).astype("<f4")
    put("control", "dense3.npy", npy_bytes(line))
    joints = np.full((3, 22, 3), np.nan, "<f4")
    joints[0, 0], joints[2, 21], joints[1, 8] = [0, 0.95, 0], [-0.3, 1.5, 0.2], [0.1, np.nan, 0.2]
    put("control", "joints.npy", npy_bytes(joints))


def bvh_seeds(repo):
    # The Blender file of testdata/ with 3 of its 80 frames: the whole 22-joint hierarchy, so the
    # importer runs, in 5 kB.
    with open(os.path.join(repo, "testdata/bvh/blender_root_offset.bvh")) as f:
        lines = f.read().splitlines()
    m = lines.index("MOTION")
    put("bvh", "blender_3_frames.bvh", "\n".join(lines[:m] + ["MOTION", "Frames: 3"] + lines[m + 2:m + 5]) + "\n")
    put("bvh", "two_joints.bvh", """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 90 0 0 0 0 10 0 0
1 90 0 5 0 0 12 0 0
""")


def caption_seeds():
    put("caption", "texts.txt", "a man walks forward.#a/DET man/NOUN walk/VERB forward/ADV#0.0#0.0\n"
        "a person jumps twice#a/DET person/NOUN jump/VERB twice/ADV#1.5#3.25\n\n"
        "someone waves#someone/PRON wave/VERB#nan#nan\n")
    put("caption", "bad_time.txt", "x#x/X#zero#0\n")


def safetensors_bytes(tensors):
    """A safetensors file by hand (the format is an 8-byte length, a JSON header, the data)."""
    header, blobs, offset = {}, [], 0
    for name, (dtype, shape, raw) in tensors.items():
        header[name] = {"dtype": dtype, "shape": shape, "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    header["__metadata__"] = {"format": "pt"}
    text = json.dumps(header).encode()
    return struct.pack("<Q", len(text)) + text + b"".join(blobs)


def safetensors_seeds():
    f32 = np.arange(6, dtype="<f4").tobytes()
    put("safetensors", "f32.safetensors", safetensors_bytes({"w.weight": ("F32", [2, 3], f32)}))
    put("safetensors", "mixed.safetensors", safetensors_bytes({
        "ema.a.in_proj_weight": ("F32", [6, 1], f32),
        "ema.a.in_proj_bias": ("F16", [3], np.ones(3, "<f2").tobytes()),
        "ema.a.out_proj.weight": ("BF16", [1, 1], b"\x80\x3f"),
        "ema.d": ("F64", [1], np.ones(1, "<f8").tobytes()),
        "step": ("I64", [], np.zeros(1, "<i8").tobytes()),
    }))


class Tiny(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.lin = torch.nn.Linear(2, 3)
        self.attn = torch.nn.MultiheadAttention(4, 2)
        self.register_buffer("mask", torch.ones(2, 2, dtype=torch.float16))

    def forward(self, x):
        return self.lin(x)


def torch_bytes(obj, **kw):
    buf = io.BytesIO()
    torch.save(obj, buf, **kw)
    return buf.getvalue()


def pytorch_seeds():
    torch.manual_seed(18)
    model = Tiny()
    state = model.state_dict()
    put("pytorch", "state_dict.pt", torch_bytes(state))
    put("pytorch", "legacy.pt", torch_bytes(state, _use_new_zipfile_serialization=False))
    put("pytorch", "ema_container.pth", torch_bytes({"ema": state, "step": 3, "args": {"lr": 1e-4}}))
    put("pytorch", "half_strided.pt", torch_bytes({"t": torch.arange(12.0).reshape(3, 4).t().half(),
                                                   "b": torch.ones(2, dtype=torch.bfloat16)}))
    put("pytorch", "torchscript.pt", torchscript_bytes())


def torchscript_bytes():
    """A TorchScript archive as `torch.jit.save` lays it out (this torch has no `torch.jit.save`):
    `tiny/data.pkl` pickles `__torch__` objects (NEWOBJ + BUILD) whose tensors are
    `_rebuild_tensor_v2` calls on persistent storages `tiny/data/<key>`."""
    def uni(s):
        b = s.encode()
        return b"X" + struct.pack("<I", len(b)) + b

    def tensor(key, storage, numel, shape, stride):
        ints = lambda xs: b"(" + b"".join(b"K" + bytes([x]) for x in xs) + b"t"
        return (b"ctorch._utils\n_rebuild_tensor_v2\n(" + b"(" + uni("storage")
                + b"ctorch\n" + storage.encode() + b"\n" + uni(key) + uni("cpu") + b"K" + bytes([numel])
                + b"tQ" + b"K\x00" + ints(shape) + ints(stride) + b"\x89"
                + b"ccollections\nOrderedDict\n)R" + b"tR")

    def obj(cls, items):
        return (b"c__torch__\n" + cls.encode() + b"\n)\x81}(" + b"".join(uni(k) + v for k, v in items)
                + b"ub")

    lin = obj("Lin", [("weight", tensor("0", "FloatStorage", 6, [3, 2], [2, 1])),
                      ("bias", tensor("1", "FloatStorage", 3, [3], [1])),
                      ("training", b"\x88")])
    root = obj("Tiny", [("lin", lin), ("mask", tensor("2", "HalfStorage", 4, [2, 2], [1, 2]))])
    pkl = b"\x80\x02" + root + b"."
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("tiny/data.pkl", pkl)
        z.writestr("tiny/constants.pkl", b"\x80\x02).")
        z.writestr("tiny/code/__torch__.py", "class Tiny(Module):\n  pass\n")
        z.writestr("tiny/data/0", np.arange(6, dtype="<f4").tobytes())
        z.writestr("tiny/data/1", np.ones(3, "<f4").tobytes())
        z.writestr("tiny/data/2", np.ones(4, "<f2").tobytes())
        z.writestr("tiny/version", "3\n")
    return buf.getvalue()


def tokenizer_seeds():
    put("tokenizer_text", "captions.txt", "a person walks forward and waves.\nsomeone jumps.\n")
    put("tokenizer_text", "unicode.txt", "Ein Mann läuft &amp; springt — 走る 🕺 &#x1F57A; &lt;tag&gt;\n\t  \n")
    vocab = {t: i for i, t in enumerate(["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", "a", "person",
                                         "walk", "##s", "forward", "and", "wave", ".", "jump", "!"])}
    special = lambda i, t: {"id": i, "content": t, "single_word": False, "lstrip": False,
                            "rstrip": False, "normalized": False, "special": True}
    wordpiece = {
        "version": "1.0", "truncation": {"direction": "Right", "max_length": 128, "strategy": "LongestFirst", "stride": 0},
        "padding": {"strategy": {"Fixed": 128}, "direction": "Right", "pad_to_multiple_of": None,
                    "pad_id": 0, "pad_type_id": 0, "pad_token": "[PAD]"},
        "added_tokens": [special(vocab[t], t) for t in ["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]"]],
        "normalizer": {"type": "BertNormalizer", "clean_text": True, "handle_chinese_chars": True,
                       "strip_accents": None, "lowercase": True},
        "pre_tokenizer": {"type": "BertPreTokenizer"},
        "post_processor": {"type": "TemplateProcessing",
                           "single": [{"SpecialToken": {"id": "[CLS]", "type_id": 0}}, {"Sequence": {"id": "A", "type_id": 0}},
                                      {"SpecialToken": {"id": "[SEP]", "type_id": 0}}],
                           "pair": [{"Sequence": {"id": "A", "type_id": 0}}, {"Sequence": {"id": "B", "type_id": 1}}],
                           "special_tokens": {"[CLS]": {"id": "[CLS]", "ids": [2], "tokens": ["[CLS]"]},
                                              "[SEP]": {"id": "[SEP]", "ids": [3], "tokens": ["[SEP]"]}}},
        "decoder": {"type": "WordPiece", "prefix": "##", "cleanup": True},
        "model": {"type": "WordPiece", "unk_token": "[UNK]", "continuing_subword_prefix": "##",
                  "max_input_chars_per_word": 100, "vocab": vocab},
    }
    put("tokenizer_json", "wordpiece.json", json.dumps(wordpiece, indent=1))


if __name__ == "__main__":
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    npy_seeds()
    control_seeds()
    bvh_seeds(repo)
    caption_seeds()
    safetensors_seeds()
    pytorch_seeds()
    tokenizer_seeds()
