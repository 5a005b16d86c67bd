"""Mutation check (issue #23): apply one deliberate one-line bug at a time, run the whole
suite (`cargo test --workspace --no-fail-fast`), record which tests fail, restore the file.

    python3 scripts/mutation-check.py [N ...]     (from the repository root; N picks mutations)

One JSON line per mutation on stdout, all of them in runs/mutation/results.json. Each needs a
rebuild of the crates above the mutated file: 1-3 minutes on 2 cores. Do not edit the tree
while it runs (it restores each file from memory). Results: docs/testing.md."""
import subprocess, sys, time, json, os
M = [
 ("q_sample off-by-one timestep", "semboost-diffusion/src/gaussian.rs",
  "timesteps.iter().map(|t| table[*t] as f32)", "timesteps.iter().map(|t| table[(*t + 1).min(table.len() - 1)] as f32)"),
 ("denormalise drops the std", "semboost-motion/src/dataset/stats.rs",
  "*v = *v * s + m;", "*v = *v + m;"),
 ("guidance sign swapped", "semboost-diffusion/src/guidance.rs",
  "uncond.clone() + (cond - uncond).mul_scalar(scale)", "uncond.clone() - (cond - uncond).mul_scalar(scale)"),
 ("foot-contact threshold x10", "semboost-motion/src/skeleton.rs",
  "pub const FEET_THRESHOLD: f32 = 0.002;", "pub const FEET_THRESHOLD: f32 = 0.02;"),
 ("enhanced captions before the originals", "semboost-enhance/src/dataset.rs",
  "Ok(captions.iter().cloned().chain(enhanced).collect())", "Ok(enhanced.into_iter().chain(captions.iter().cloned()).collect())"),
 ("BVH joint channel order swapped", "semboost-motion/src/bvh/export.rs",
  "const JOINT_CHANNELS: [Channel; 3] = [Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];",
  "const JOINT_CHANNELS: [Channel; 3] = [Channel::Xrotation, Channel::Zrotation, Channel::Yrotation];"),
 ("cosine schedule offset 0.008 -> 0.08", "semboost-diffusion/src/schedule.rs",
  "pub const COSINE_OFFSET: f64 = 0.008;", "pub const COSINE_OFFSET: f64 = 0.08;"),
 ("FID covmean term halved", "semboost-eval/src/metrics/fid.rs",
  "fid: diff.dot(&diff) + traces - 2.0 * tr_covmean,", "fid: diff.dot(&diff) + traces - tr_covmean,"),
 ("R-precision top-k off by one", "semboost-eval/src/metrics/matching.rs",
  "if rank <= k {", "if rank < k {"),
 ("EMA weights swapped", "semboost-diffusion/src/ema.rs",
  "shadow.mul_scalar(decay) + live.mul_scalar(1.0 - decay)", "shadow.mul_scalar(1.0 - decay) + live.mul_scalar(decay)"),
 ("handshake cross-fade reversed", "semboost-diffusion/src/long_motion.rs",
  "std::iter::repeat_n(k as f32 / h as f32, dim)", "std::iter::repeat_n(1.0 - k as f32 / h as f32, dim)"),
 ("contrastive margin halved", "semboost-eval/src/evaluator/train.rs",
  "dist.neg().add_scalar(margin).clamp_min(0.0).square()", "dist.neg().add_scalar(margin / 2.0).clamp_min(0.0).square()"),
 ("inpainting keeps the generated part", "semboost-diffusion/src/inpaint.rs",
  "+ self.known.clone() * self.mask.clone()", "+ self.known.clone() * self.mask.clone().mul_scalar(0.0)"),
 ("SAD word mask inverted", "semboost-model/src/camd/mod.rs",
  "(self.mask_words && words.is_some()).then(|| text.word_mask.clone().bool_not());",
  "(self.mask_words && words.is_some()).then(|| text.word_mask.clone());"),
]
env = dict(os.environ, CARGO_TARGET_DIR=os.path.expanduser("~/.cache/semboost-target"), SEMBOOST_NO_SKIP="1")
only = set(int(a) for a in sys.argv[1:])
results = []
for i, (name, path, old, new) in enumerate(M, 1):
    if only and i not in only:
        continue
    src = open(path).read()
    assert src.count(old) == 1, (name, src.count(old))
    open(path, "w").write(src.replace(old, new))
    t = time.time()
    try:
        p = subprocess.run(["cargo", "test", "--workspace", "--no-fail-fast"], env=env,
                           capture_output=True, text=True, timeout=1500)
        out = p.stdout + p.stderr
        failed = sorted({l.split()[1] for l in out.splitlines() if l.startswith("test ") and l.endswith("FAILED")})
        compiled = "could not compile" not in out
        r = dict(n=i, mutation=name, file=path, rc=p.returncode, compiled=compiled,
                 failed_tests=failed, seconds=round(time.time() - t))
    finally:
        open(path, "w").write(src)
    results.append(r)
    print(json.dumps(r), flush=True)
os.makedirs("runs/mutation", exist_ok=True)
json.dump(results, open("runs/mutation/results.json", "w"), indent=1)
