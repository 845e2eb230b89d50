"""Timings.

- ``python -m simucap_train.bench MODEL_DIR [--frames N]``: per-frame ONNX Runtime latency of an
  exported model folder, one thread: median and 90th percentile of each graph's ``run`` (state fed
  back), of a whole frame (every net in order) and of the TSN's one-frame step (key/value cache).
- ``python -m simucap_train.bench --train-step --config full [--hidden H] [--tsn-width W]
  [--batch B] [--window T] [--steps N]``: seconds per Adam step of the networks (random inputs of
  the real shapes, so no dataset is needed) and of the TSN (B windows of its length), current
  torch threads.

Python timings; the Rust runtime's are its own benchmark's business."""
from __future__ import annotations

import argparse
import time

import numpy as np

from .runtime import OnnxPipeline


def train_step(a) -> int:
    import torch

    from . import layout as L
    from .config import get_config
    from .nets import TSN, SimuCap, count_parameters
    from .train import loss_terms

    torch.set_num_threads(a.threads)
    cfg = get_config(a.config)
    if a.hidden:
        for n in cfg.nets:
            n.hidden = a.hidden
    if cfg.tsn is not None and a.tsn_width:
        cfg.tsn.d_model = a.tsn_width
        if a.tsn_ff:
            cfg.tsn.ff = a.tsn_ff
    g = torch.Generator().manual_seed(0)
    b, t = a.batch, a.window
    batch = {"x": torch.randn(b, t, L.INPUT_DIM, generator=g), "init_pose": torch.randn(b, L.POSE_DIM, generator=g),
             "init_vel": torch.randn(b, L.VEL_DIM, generator=g), "mask": torch.ones(b, t)}
    model = SimuCap(cfg)
    for name, w in model.widths.items():
        if name not in batch:
            batch[name] = torch.rand(b, t, w, generator=g)
    opt = torch.optim.Adam(model.parameters(), 1e-4)

    def timed(fn):
        r = []
        for _ in range(a.steps):
            s = time.perf_counter()
            fn()
            r.append(time.perf_counter() - s)
        return np.median(r)

    def step():
        _, raw = model(batch["x"], batch["init_pose"], batch["init_vel"])
        loss = sum(loss_terms(raw, batch).values())
        opt.zero_grad()
        loss.backward()
        opt.step()

    sec = timed(step)
    print(f"{cfg.name} (LSTM hidden {cfg.nets[-1].hidden}, {count_parameters(model)} parameters): "
          f"median {sec:.2f} s per Adam step of {b} x {t} frames = {sec / (b * t) * 1e3:.2f} ms per frame "
          f"({a.steps} steps, {torch.get_num_threads()} thread(s))")
    if cfg.tsn is not None:
        tsn = TSN(cfg.tsn)
        topt = torch.optim.Adam(tsn.parameters(), 1e-4)
        w = 3 * cfg.tsn.window  # training clips: 3 windows (train.train_tsn)
        feats, target, mask = torch.randn(b, w, 21, generator=g), torch.randn(b, w, 3, generator=g), torch.ones(b, w)

        def tstep():
            loss = ((tsn(feats, mask, all_tokens=True) - target) ** 2).mean()
            topt.zero_grad()
            loss.backward()
            topt.step()

        sec = timed(tstep)
        print(f"tsn (width {cfg.tsn.d_model}, ff {cfg.tsn.ff}, {count_parameters(tsn)} parameters): median {sec:.2f} s "
              f"per Adam step of {b} x {w} frames = {sec / (b * w) * 1e3:.2f} ms per frame")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m simucap_train.bench")
    p.add_argument("model_dir", nargs="?")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--train-step", action="store_true")
    p.add_argument("--config", default="full")
    p.add_argument("--hidden", type=int)
    p.add_argument("--tsn-width", type=int)
    p.add_argument("--tsn-ff", type=int)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--window", type=int, default=180)
    p.add_argument("--steps", type=int, default=3)
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args(argv)
    if a.train_step:
        return train_step(a)
    if not a.model_dir:
        p.error("MODEL_DIR is required (or --train-step)")
    pipe = OnnxPipeline(a.model_dir, threads=1)
    m = pipe.manifest
    rng = np.random.default_rng(0)
    pipe.start(np.zeros(90, np.float32), np.zeros(18, np.float32))
    per_net = {n["name"]: [] for n in pipe.nets}
    frame = []
    for _ in range(a.frames):
        x = rng.normal(size=72).astype(np.float32)
        t0 = time.perf_counter()
        named = {"x": x.reshape(1, -1)}
        for n in pipe.nets:
            feeds = {i["name"]: named[i["name"]] for i in n["inputs"]}
            outs = [o["name"] for o in n["outputs"]]
            s = time.perf_counter()
            if n["kind"] == "rnn":
                h, c = pipe.state[n["name"]]
                feeds.update({"h": h, "c": c})
                res = pipe.sessions[n["name"]].run(outs + ["h_out", "c_out"], feeds)
                pipe.state[n["name"]] = (res[-2], res[-1])
                res = res[:-2]
            else:
                res = pipe.sessions[n["name"]].run(outs, feeds)
            per_net[n["name"]].append(time.perf_counter() - s)
            named.update(dict(zip(outs, res)))
        frame.append(time.perf_counter() - t0)

    def fmt(v):
        v = np.asarray(v[10:]) * 1e6
        return f"median {np.median(v):8.1f} us   p90 {np.percentile(v, 90):8.1f} us"

    print(f"{a.model_dir} ({m['config']}{', tiny' if m['tiny'] else ''}), {a.frames} frames, 1 thread")
    for k, v in per_net.items():
        print(f"  {k:14s} {fmt(v)}")
    print(f"  {'frame (nets)':14s} {fmt(frame)}")
    if pipe.tsn is not None:
        pipe.tsn_reset()
        ts = []
        for _ in range(a.frames):
            f = rng.normal(size=21).astype(np.float32)
            s = time.perf_counter()
            pipe.tsn_step(f)
            ts.append(time.perf_counter() - s)
        print(f"  {'tsn (frame)':14s} {fmt(ts)}  (d_model {m['tsn']['spec']['d_model']}, window {m['tsn']['window']}, key/value cache)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
