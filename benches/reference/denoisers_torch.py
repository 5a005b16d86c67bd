#!/usr/bin/env python3
"""PyTorch measuring stick for `semboost bench`: the same CAMD and MDM networks at the paper's
size, timed on the CPU with the same thread count (issue #9).

The architectures follow the reference fixtures in testdata/reference/denoisers (config.json and
README "Forward contracts"): SemanticBoost's `camd` (llama_decoder_static: DEFE conv encoder + 2D
fusion layer, RMSNorm, SwiGLU, additive sinusoid, 8 pre-norm layers with cross-attention to 77 word
tokens) and MDM's `trans_enc` (8 post-norm `nn.TransformerEncoderLayer`s, GELU). Attention is
written the way SemanticBoost's llama code writes it (matmul, softmax, matmul); `--sdpa` switches
to `F.scaled_dot_product_attention` for comparison. Weights are random: only time is measured.

Prints one JSON object in the format of `semboost bench --json`:
    {"backend": "torch-cpu", "threads": N, "results": [{"name", "ms", "gflops"}, ...]}
with ms = median over the repetitions and gflops from the same analytic FLOP count as
`semboost_model::params::forward_flops` (2 x multiply-adds of every matmul/conv).

    python3 benches/reference/denoisers_torch.py --threads 2
"""

import argparse
import json
import math
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

BATCH = 2  # one classifier-free-guidance pair
FRAMES = 196
WORDS = 77
TEXT_DIM = 512
CAMD_FEATS = 269
MDM_FEATS = 263
D = 512
LAYERS = 8
HEADS = 4
FF = 1024


def swiglu_hidden(ff):
    return 256 * math.ceil(int(2 * ff / 3) / 256)


def sinusoid(rows, d):
    pe = torch.zeros(rows, d)
    pos = torch.arange(rows, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, d, 2).float() * (-math.log(10000.0) / d))
    pe[:, 0::2] = torch.sin(pos * div)
    pe[:, 1::2] = torch.cos(pos * div)
    return pe


class RMSNorm(nn.Module):
    def __init__(self, d, eps):
        super().__init__()
        self.eps = eps
        self.weight = nn.Parameter(torch.ones(d))

    def forward(self, x):
        return x * torch.rsqrt(x.pow(2).mean(-1, keepdim=True) + self.eps) * self.weight


class Attention(nn.Module):
    def __init__(self, d, heads, sdpa):
        super().__init__()
        self.h, self.hd, self.sdpa = heads, d // heads, sdpa
        self.wq = nn.Linear(d, d, bias=False)
        self.wk = nn.Linear(d, d, bias=False)
        self.wv = nn.Linear(d, d, bias=False)
        self.wo = nn.Linear(d, d, bias=False)

    def forward(self, x, mem):
        b, s, _ = x.shape
        k_len = mem.shape[1]
        q = self.wq(x).view(b, s, self.h, self.hd).transpose(1, 2)
        k = self.wk(mem).view(b, k_len, self.h, self.hd).transpose(1, 2)
        v = self.wv(mem).view(b, k_len, self.h, self.hd).transpose(1, 2)
        if self.sdpa:
            out = F.scaled_dot_product_attention(q, k, v)
        else:
            scores = torch.matmul(q, k.transpose(2, 3)) / math.sqrt(self.hd)
            out = torch.matmul(F.softmax(scores.float(), dim=-1).type_as(q), v)
        return self.wo(out.transpose(1, 2).reshape(b, s, -1))


class SwiGLU(nn.Module):
    def __init__(self, d, ff):
        super().__init__()
        h = swiglu_hidden(ff)
        self.w1 = nn.Linear(d, h, bias=False)
        self.w2 = nn.Linear(h, d, bias=False)
        self.w3 = nn.Linear(d, h, bias=False)

    def forward(self, x):
        return self.w2(F.silu(self.w1(x)) * self.w3(x))


class RefinedLayer(nn.Module):
    """llama pre-norm layer: z += SA(n1 z); z += CA(n3 z, W); z += FFN(n2 z)."""

    def __init__(self, d, heads, ff, cross, sdpa):
        super().__init__()
        self.self_attn = Attention(d, heads, sdpa)
        self.cross_attn = Attention(d, heads, sdpa) if cross else None
        self.norm1, self.norm2 = RMSNorm(d, 1e-5), RMSNorm(d, 1e-5)
        self.norm3 = RMSNorm(d, 1e-5) if cross else None
        self.ffn = SwiGLU(d, ff)

    def forward(self, z, mem=None):
        a = self.norm1(z)
        z = z + self.self_attn(a, a)
        if self.cross_attn is not None:
            z = z + self.cross_attn(self.norm3(z), mem)
        return z + self.ffn(self.norm2(z))


class ResConvBlock(nn.Module):
    def __init__(self, d):
        super().__init__()
        self.conv1 = nn.Conv1d(d, d, 3, 1, 1, bias=False)
        self.conv2 = nn.Conv1d(d, d, 1, 1, 0, bias=False)
        self.norm1, self.norm2 = RMSNorm(d, 1e-6), RMSNorm(d, 1e-6)

    def forward(self, h):
        u = F.silu(self.norm1(self.conv1(h).transpose(1, 2)).transpose(1, 2))
        u = F.silu(self.norm2(self.conv2(u).transpose(1, 2)).transpose(1, 2))
        return u + h


class CamdSize:
    """CAMD's sizes: the paper's by default; `DEMO` is the shipped model's (models/demo/config.toml)."""

    def __init__(self, d=D, layers=LAYERS, heads=HEADS, ff=FF, feats=CAMD_FEATS, conv_blocks=6,
                 text_dim=TEXT_DIM):
        self.d, self.layers, self.heads, self.ff = d, layers, heads, ff
        self.feats, self.conv_blocks, self.text_dim = feats, conv_blocks, text_dim


class Camd(nn.Module):
    """SemanticBoost `camd` (fixture camd/config.json), at the paper's size (D=512, 8 layers) unless
    `size` says otherwise."""

    def __init__(self, sdpa, size=None):
        super().__init__()
        z = size or CamdSize()
        d = z.d
        self.d = d
        self.pose_embedding = nn.Linear(z.feats, d)
        layers = [nn.Conv1d(z.feats, d, 3, 2, 1, bias=False), nn.SiLU()]
        for _ in range(z.conv_blocks):
            layers += [nn.Conv1d(d, d, 3, 2, 1, bias=False), nn.SiLU(), ResConvBlock(d)]
        self.code_full = nn.Sequential(*layers)
        self.fusion = RefinedLayer(2 * d, z.heads, z.ff, False, sdpa)
        self.compress = nn.Linear(2 * d, d)
        self.time_in, self.time_out = nn.Linear(d, d), nn.Linear(d, d)
        self.embed_text = nn.Linear(z.text_dim, d)
        self.layers = nn.ModuleList(RefinedLayer(d, z.heads, z.ff, True, sdpa) for _ in range(z.layers))
        self.pose_final = nn.Linear(d, z.feats)
        self.register_buffer("pe", sinusoid(5000, d))

    def forward(self, x, t, sentence, words, uncond):
        b, n, _ = x.shape
        frames = self.pose_embedding(x)
        g = self.code_full(x.transpose(1, 2)).amax(2)
        h = torch.cat([frames, g[:, None].expand(b, n, self.d)], 2)
        frames = self.compress(self.fusion(h))
        e_t = self.time_out(F.silu(self.time_in(self.pe[t])))
        c = self.embed_text(torch.cat([sentence[:, None], words], 1))
        c = c * (1.0 - uncond.float())[:, None, None]
        k = c + e_t[:, None]
        z = torch.cat([k[:, :1], frames], 1) + self.pe[: n + 1]
        mem = k[:, 1:]
        for layer in self.layers:
            z = layer(z, mem)
        return self.pose_final(z[:, 1:])


class LearnedText(nn.Module):
    """semboost's learned caption encoder (semboost_model::text::learned): token + learned
    position embeddings, pre-norm layers (LayerNorm, self-attention masked at padding, GELU
    feed-forward), a final LayerNorm; the sentence is the mean of the valid words."""

    def __init__(self, vocab, d, heads, layers, ff, tokens):
        super().__init__()
        self.token_embedding = nn.Embedding(vocab, d)
        self.position_embedding = nn.Embedding(tokens, d)
        self.layers = nn.ModuleList(TextLayer(d, heads, ff) for _ in range(layers))
        self.final_norm = nn.LayerNorm(d)

    def forward(self, ids, mask):
        positions = torch.arange(ids.shape[1])[None].expand_as(ids)
        x = self.token_embedding(ids) + self.position_embedding(positions)
        for layer in self.layers:
            x = layer(x, mask)
        words = self.final_norm(x)
        weights = mask.float()[:, :, None]
        return (words * weights).sum(1) / weights.sum(1).clamp(min=1.0), words


class TextLayer(nn.Module):
    def __init__(self, d, heads, ff):
        super().__init__()
        self.attention_norm, self.feed_forward_norm = nn.LayerNorm(d), nn.LayerNorm(d)
        self.attention = nn.MultiheadAttention(d, heads, batch_first=True)
        self.feed_forward_in, self.feed_forward_out = nn.Linear(d, ff), nn.Linear(ff, d)

    def forward(self, x, mask):
        a = self.attention_norm(x)
        x = x + self.attention(a, a, a, key_padding_mask=~mask, need_weights=False)[0]
        return x + self.feed_forward_out(F.gelu(self.feed_forward_in(self.feed_forward_norm(x))))


class Mdm(nn.Module):
    """MDM `trans_enc` (post-norm nn.TransformerEncoderLayer, GELU), sequence-first like mdm.py."""

    def __init__(self):
        super().__init__()
        self.pose_embedding = nn.Linear(MDM_FEATS, D)
        self.time_in, self.time_out = nn.Linear(D, D), nn.Linear(D, D)
        self.embed_text = nn.Linear(TEXT_DIM, D)
        layer = nn.TransformerEncoderLayer(D, HEADS, FF, 0.1, activation="gelu")
        self.encoder = nn.TransformerEncoder(layer, LAYERS, enable_nested_tensor=False)
        self.pose_final = nn.Linear(D, MDM_FEATS)
        self.register_buffer("pe", sinusoid(5000, D))

    def forward(self, x, t, sentence, words, uncond):
        b, n, _ = x.shape
        e_t = self.time_out(F.silu(self.time_in(self.pe[t])))
        c = self.embed_text(sentence * (1.0 - uncond.float())[:, None])
        z = torch.cat([(c + e_t)[None], self.pose_embedding(x).transpose(0, 1)], 0)
        z = self.encoder(z + self.pe[: n + 1, None])
        return self.pose_final(z[1:]).transpose(0, 1)


def layer_flops(w, s, k, hidden):
    """Same count as semboost_model::params::refined_layer_flops (SwiGLU)."""
    f = 2 * s * w * w * 4 + 2 * 2 * s * s * w
    if k is not None:
        f += 2 * s * w * w * 2 + 2 * k * w * w * 2 + 2 * 2 * s * k * w
    return f + 2 * s * w * hidden * 3


def camd_flops(frames=FRAMES, words=WORDS):
    d, f, n, hidden = D, CAMD_FEATS, FRAMES, swiglu_hidden(FF)
    total = 2 * n * f * d + 2 * frames * d * f + 2 * 2 * d * d
    length = math.ceil(n / 2)
    total += 2 * length * f * 3 * d
    for _ in range(6):
        length = math.ceil(length / 2)
        total += 2 * length * d * d * 7
    total += layer_flops(2 * d, n, None, hidden) + 2 * n * 2 * d * d
    total += 2 * (1 + words) * TEXT_DIM * d
    return BATCH * (total + LAYERS * layer_flops(d, n + 1, words, hidden))


def mdm_flops(frames=FRAMES):
    d, f, s = D, MDM_FEATS, frames + 1
    layer = 2 * s * d * 3 * d + 2 * 2 * s * s * d + 2 * s * d * d + 2 * 2 * s * d * FF
    io = 2 * frames * f * d * 2 + 2 * TEXT_DIM * d + 2 * 2 * d * d
    return BATCH * (io + LAYERS * layer)


# Untimed calls before the timed ones, as `semboost bench` (WARM_UP_CALLS).
WARM_UP_CALLS = 3


def median_ms(fn, reps, warmup=WARM_UP_CALLS):
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def result(name, ms, flops=None):
    gflops = None if flops is None else round(flops / (ms * 1e-3) / 1e9, 2)
    return {"name": name, "ms": round(ms, 3), "gflops": gflops}


def inputs(feats, pair="guidance"):
    """Two clips, as `semboost bench`'s ForwardPair: `guidance` is one guidance pair (the same
    x_t and step, the condition dropped in the second clip), `unrelated` two conditional clips
    with different x_t and steps."""
    sentence = torch.randn(BATCH, TEXT_DIM)
    words = torch.randn(BATCH, WORDS, TEXT_DIM)
    if pair == "guidance":
        x = torch.randn(1, FRAMES, feats).repeat(BATCH, 1, 1)
        return x, torch.tensor([500, 500]), sentence, words, torch.tensor([0, 1])
    x = torch.randn(BATCH, FRAMES, feats)
    return x, torch.tensor([10, 700]), sentence, words, torch.tensor([0, 0])


class CfgSampler:
    """Guided sampler over a cosine schedule respaced to `steps` (improved-diffusion formulas):
    `step` is one DDPM step (as `semboost bench`'s sampler_step_cfg), `generate` runs DDIM η=0
    (the CLI's default, as generate_20/50)."""

    def __init__(self, model, steps, scale=2.5):
        self.model, self.scale = model, scale
        t = torch.arange(1001, dtype=torch.float64) / 1000
        abar_full = torch.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2
        abar_full = (abar_full / abar_full[0])[1:].clamp(min=1e-12)
        use = torch.linspace(0, 999, steps).round().long()
        self.timesteps = use.tolist()
        abar = abar_full[use]
        prev = torch.cat([torch.ones(1, dtype=torch.float64), abar[:-1]])
        beta = 1 - abar / prev
        self.c0 = (beta * prev.sqrt() / (1 - abar)).float()
        self.ct = ((1 - prev) * (abar / prev).sqrt() / (1 - abar)).float()
        self.std = (beta * (1 - prev) / (1 - abar)).clamp(min=1e-20).sqrt().float()
        self.sqrt_abar, self.sqrt_1m_abar = abar.sqrt().float(), (1 - abar).sqrt().float()
        self.sqrt_prev, self.sqrt_1m_prev = prev.sqrt().float(), (1 - prev).sqrt().float()
        self.sentence = torch.randn(1, TEXT_DIM).repeat(2, 1)
        self.words = torch.randn(1, WORDS, TEXT_DIM).repeat(2, 1, 1)
        self.uncond = torch.tensor([0, 1])

    def guided_x0(self, x, i):
        t = torch.full((2,), self.timesteps[i], dtype=torch.long)
        both = self.model(torch.cat([x, x], 0), t, self.sentence, self.words, self.uncond)
        return both[1:] + self.scale * (both[:1] - both[1:])

    def step(self, x, i):
        mean = self.c0[i] * self.guided_x0(x, i) + self.ct[i] * x
        return mean + self.std[i] * torch.randn_like(x) if i > 0 else mean

    def ddim_step(self, x, i):
        x0 = self.guided_x0(x, i)
        eps = (x - self.sqrt_abar[i] * x0) / self.sqrt_1m_abar[i]
        return self.sqrt_prev[i] * x0 + self.sqrt_1m_prev[i] * eps

    def generate(self):
        x = torch.randn(1, FRAMES, CAMD_FEATS)
        for i in reversed(range(len(self.timesteps))):
            x = self.ddim_step(x, i)
        return x


def gemm_results(reps):
    out = []
    rows = BATCH * (FRAMES + 1)
    best = None
    for m, k, n in [(rows, D, D), (rows, D, swiglu_hidden(FF)), (rows, D, 3 * D), (1024, 1024, 1024)]:
        a, b = torch.randn(m, k), torch.randn(k, n)
        ms = median_ms(lambda: torch.mm(a, b), reps * 20, warmup=5)
        r = result(f"gemm_{m}x{k}x{n}", ms, 2.0 * m * k * n)
        out.append(r)
        best = r if best is None or r["gflops"] > best["gflops"] else best
    out.append({"name": "gemm", "ms": best["ms"], "gflops": best["gflops"]})
    return out


def inference_results(args, wants):
    camd, mdm = Camd(args.sdpa).eval(), Mdm().eval()
    results = []
    with torch.inference_mode():
        for name, pair in [("camd_forward", "guidance"), ("camd_forward_unrelated", "unrelated")]:
            if wants(name):
                cx = inputs(CAMD_FEATS, pair)
                ms = median_ms(lambda: camd(*cx), args.reps)
                results.append(result(name, ms, camd_flops()))
        if wants("mdm_forward"):
            mx = inputs(MDM_FEATS)
            results.append(result("mdm_forward", median_ms(lambda: mdm(*mx), args.reps), mdm_flops()))
        if wants("sampler_step_cfg"):
            sampler = CfgSampler(camd, 50)
            x = torch.randn(1, FRAMES, CAMD_FEATS)
            ms = median_ms(lambda: sampler.step(x, 25), args.reps)
            results.append(result("sampler_step_cfg", ms, camd_flops()))
        for steps in (20, 50):
            if wants(f"generate_{steps}"):
                s = CfgSampler(camd, steps)
                ms = median_ms(s.generate, max(1, args.reps // 2 if steps == 20 else 1), warmup=0)
                results.append(result(f"generate_{steps}", ms, steps * camd_flops()))
    return results


def train_step_result(args):
    train = Camd(args.sdpa).train()
    for m in train.modules():
        if isinstance(m, nn.Dropout):
            m.p = 0.0
    opt = torch.optim.AdamW(train.parameters(), lr=1e-4)
    # As semboost's train_step: two different clips and steps, the second's condition dropped.
    tx = inputs(CAMD_FEATS, "unrelated")[:4] + (torch.tensor([0, 1]),)
    target = torch.randn(BATCH, FRAMES, CAMD_FEATS)

    def train_step():
        opt.zero_grad(set_to_none=True)
        loss = F.mse_loss(train(*tx), target)
        loss.backward()
        opt.step()

    # Backward ≈ 2 × forward FLOPs, the usual 3× rule.
    return result("train_step", median_ms(train_step, args.reps), 3 * camd_flops())


# The shipped model's configuration (models/demo/config.toml) and `semboost bench`'s
# train_step_demo batch: 16 clips of 120 frames, 64 caption tokens, vocabulary of 296 words.
DEMO = CamdSize(d=128, layers=4, heads=4, ff=256, feats=MDM_FEATS, conv_blocks=3, text_dim=128)
DEMO_BATCH, DEMO_FRAMES, DEMO_TOKENS, DEMO_VOCAB = 16, 120, 64, 296
DEMO_CAPTION_TOKENS = 12
LAMBDA_VEL = 1.0


def train_step_demo_result(args):
    """As `semboost bench`'s train_step_demo: the demo's denoiser and learned text encoder trained
    together, x0 loss + lambda_vel x velocity loss, condition dropout 0.1, gradient clipping at 1,
    AdamW."""
    denoiser = Camd(args.sdpa, DEMO).train()
    text = LearnedText(DEMO_VOCAB, 128, 4, 2, 256, DEMO_TOKENS).train()
    params = list(denoiser.parameters()) + list(text.parameters())
    opt = torch.optim.AdamW(params, lr=1e-4, weight_decay=0.0)
    ids = torch.randint(2, DEMO_VOCAB, (DEMO_BATCH, DEMO_TOKENS))
    mask = torch.arange(DEMO_TOKENS)[None].expand(DEMO_BATCH, -1) < DEMO_CAPTION_TOKENS
    x0 = torch.randn(DEMO_BATCH, DEMO_FRAMES, MDM_FEATS)

    def train_step():
        t = torch.randint(0, 1000, (DEMO_BATCH,))
        x_t = x0 * 0.5 + torch.randn_like(x0) * 0.8
        uncond = (torch.rand(DEMO_BATCH) < 0.1).long()
        opt.zero_grad(set_to_none=True)
        sentence, words = text(ids, mask)
        pred = denoiser(x_t, t, sentence, words, uncond)
        loss = F.mse_loss(pred, x0) + LAMBDA_VEL * F.mse_loss(pred.diff(dim=1), x0.diff(dim=1))
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()

    return result("train_step_demo", median_ms(train_step, args.reps))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=torch.get_num_threads())
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--sdpa", action="store_true", help="use F.scaled_dot_product_attention")
    ap.add_argument("--only", default="",
                    help="only the timings whose names start with one of these comma-separated "
                         "prefixes (as `semboost bench --only`)")
    args = ap.parse_args()
    prefixes = [p for p in args.only.split(",") if p]

    def wants(name):
        return not prefixes or any(name.startswith(p) for p in prefixes)

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)

    results = inference_results(args, wants)
    if wants("train_step"):
        results.append(train_step_result(args))
    if wants("train_step_demo"):
        results.append(train_step_demo_result(args))
    if wants("gemm"):
        results.extend(gemm_results(args.reps))
    print(json.dumps({"backend": "torch-cpu", "threads": args.threads,
                      "torch": torch.__version__, "results": results}, indent=1))


if __name__ == "__main__":
    main()
