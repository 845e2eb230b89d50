"""Training loop (paper sec. 3.2): Adam, learning rate 1e-4, batch 64, up to 100 epochs, early
stopping on the validation loss with patience 10; the best epoch's weights are kept.

All networks of a configuration except the TSN are trained jointly, end to end (the init FCNs with
their LSTMs, sec. 2.2; downstream nets read upstream predictions, not ground truth, as at run
time). Loss: the sum over outputs of the masked mean squared error (eqs. 2, 4, 8 and the region
targets; the paper's L2), and binary cross-entropy for the contacts (eq. 6, on logits). The TSN
is trained afterwards on its own samples (eq. 17, squared error of the root velocity, see
:mod:`simucap_train.data`).

Reproducible: ``torch.manual_seed``, NumPy generators seeded from ``--seed`` (and the rank),
``torch.use_deterministic_algorithms(True)``. Scale-out: when ``WORLD_SIZE`` > 1 (``torchrun``),
torch.distributed (gloo on CPU, NCCL on CUDA) with ``DistributedDataParallel``; each rank samples
its own windows (seed + rank), the global batch is split across ranks, validation losses are summed
across ranks so every rank takes the same early-stopping decision. Otherwise one process.
"""
from __future__ import annotations

import copy
import math
import os
import time
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np
import torch
import torch.distributed as dist
import torch.nn.functional as F

from . import data as D
from .config import Config
from .nets import TSN, SimuCap


@dataclass
class TrainOptions:
    seed: int = 0
    epochs: Optional[int] = None
    patience: Optional[int] = None
    batch: Optional[int] = None
    lr: Optional[float] = None
    window: Optional[int] = None
    device: str = "cpu"
    #: Stop an epoch after this many batches (smoke runs); None = a full epoch.
    max_batches: Optional[int] = None
    #: Wall-clock budget of the nets stage / the TSN stage in seconds: no epoch starts after it is
    #: spent (the best epoch so far is kept). None = no budget (epochs and early stopping only).
    budget_s: Optional[float] = None
    tsn_budget_s: Optional[float] = None
    #: Frames per TSN training clip; None = 3 windows.
    tsn_clip_length: Optional[int] = None


@dataclass
class Dist:
    rank: int = 0
    world: int = 1

    @property
    def active(self) -> bool:
        return self.world > 1


def setup(seed: int, device: str) -> Dist:
    """Seeds, determinism and (under torchrun) the process group."""
    if device.startswith("cuda"):
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.use_deterministic_algorithms(True, warn_only=True)
    d = Dist()
    if int(os.environ.get("WORLD_SIZE", "1")) > 1:
        if not dist.is_initialized():
            dist.init_process_group("nccl" if device.startswith("cuda") else "gloo")
        d = Dist(dist.get_rank(), dist.get_world_size())
    torch.manual_seed(seed + d.rank)
    return d


def to_torch(batch: Dict[str, np.ndarray], device: str) -> Dict[str, torch.Tensor]:
    return {k: torch.from_numpy(np.ascontiguousarray(v)).to(device) for k, v in batch.items()}


def loss_terms(raw: Dict[str, torch.Tensor], batch: Dict[str, torch.Tensor]) -> Dict[str, torch.Tensor]:
    """Per-output loss (masked mean over real frames and the output's width)."""
    mask = batch["mask"][..., None]
    frames = mask.sum().clamp(min=1.0)
    out = {}
    for name, pred in raw.items():
        if name == "g":
            continue
        target = batch[name]
        if name == "contact":
            e = F.binary_cross_entropy_with_logits(pred, target, reduction="none")
        else:
            e = (pred - target) ** 2
        out[name] = (e * mask).sum() / (frames * pred.shape[-1])
    return out


def _reduce_sum(values: List[float], d: Dist) -> List[float]:
    if not d.active:
        return values
    t = torch.tensor(values, dtype=torch.float64)
    dist.all_reduce(t)
    return t.tolist()


def _epoch_loop(
    name: str,
    model: torch.nn.Module,
    step: Callable[[torch.nn.Module, bool], torch.Tensor],
    validate: Callable[[torch.nn.Module], List[float]],
    batches: int,
    epochs: int,
    patience: int,
    lr: float,
    d: Dist,
    log: Callable[[str], None],
    budget_s: Optional[float] = None,
) -> dict:
    """Generic Adam + early-stopping loop; ``step(model, train)`` returns a batch loss."""
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    best, best_state, best_epoch, bad = math.inf, copy.deepcopy(model.state_dict()), -1, 0
    history = []
    start = time.perf_counter()
    stopped = "epochs"
    for epoch in range(epochs):
        if budget_s is not None and epoch > 0:
            # Stop when the next epoch (as long as the last one) would end past the budget.
            spent = float(_reduce_sum([time.perf_counter() - start], d)[0]) / d.world
            if spent + history[-1]["seconds"] >= budget_s:
                log(f"[{name}] time budget of {budget_s / 60:.1f} min spent after {epoch} epochs (best {best_epoch}: {best:.5f})")
                stopped = "budget"
                break
        t0 = time.perf_counter()
        model.train()
        total = 0.0
        for _ in range(batches):
            loss = step(model, True)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            total += float(loss.detach())
        train_s = time.perf_counter() - t0
        model.eval()
        with torch.no_grad():
            s, n = _reduce_sum(validate(model), d)
        val = s / max(n, 1.0)
        seconds = time.perf_counter() - t0
        history.append({"epoch": epoch, "train_loss": total / max(batches, 1), "val_loss": val,
                        "train_seconds": train_s, "seconds": seconds, "batches": batches})
        log(f"[{name}] epoch {epoch}: train {total / max(batches, 1):.5f} val {val:.5f} "
            f"({batches} batches, {train_s:.1f} s train, {seconds:.1f} s total)")
        if val < best:
            best, best_state, best_epoch, bad = val, copy.deepcopy(model.state_dict()), epoch, 0
        else:
            bad += 1
            if bad >= patience:
                log(f"[{name}] early stop after epoch {epoch} (best {best_epoch}: {best:.5f})")
                stopped = "early_stopping"
                break
    model.load_state_dict(best_state)
    return {"best_epoch": best_epoch, "best_val_loss": best, "epochs": history, "stopped_by": stopped,
            "budget_s": budget_s, "seconds": time.perf_counter() - start}


def train_main(cfg: Config, train_clips, val_clips, opts: TrainOptions, d: Dist, log) -> Tuple[SimuCap, dict]:
    window = opts.window or cfg.window
    batch = opts.batch or cfg.batch
    per_rank = max(1, batch // d.world)
    model = SimuCap(cfg).to(opts.device)
    net = torch.nn.parallel.DistributedDataParallel(model) if d.active else model
    sampler = D.Sampler(train_clips, window, seed=opts.seed * 1000 + d.rank)
    val_windows = D.fixed_windows(val_clips, window)[d.rank :: d.world]
    batches = max(1, math.ceil(sampler.windows_per_epoch() / batch))
    if opts.max_batches is not None:
        batches = min(batches, opts.max_batches)

    def step(m, _train):
        b = to_torch(sampler.batch(per_rank), opts.device)
        _, raw = m(b["x"], b["init_pose"], b["init_vel"])
        return sum(loss_terms(raw, b).values())

    def validate(m):
        s, n = 0.0, 0.0
        for i in range(0, len(val_windows), batch):
            b = to_torch(D.collate(val_windows[i : i + batch], window), opts.device)
            _, raw = m(b["x"], b["init_pose"], b["init_vel"])
            frames = float(b["mask"].sum())
            s += float(sum(loss_terms(raw, b).values())) * frames
            n += frames
        return [s, n]

    hist = _epoch_loop(cfg.name, net, step, validate, batches, opts.epochs or cfg.epochs,
                       opts.patience or cfg.patience, opts.lr or cfg.lr, d, log, opts.budget_s)
    hist.update({"window": window, "batch": batch, "train_frames": sampler.total_frames})
    return model, hist


def train_tsn(cfg: Config, train_clips, val_clips, opts: TrainOptions, d: Dist, log,
              init: Optional[TSN] = None) -> Tuple[TSN, dict]:
    """Trains the TSN on clips of ``opts.tsn_clip_length`` frames (default 3 windows), every frame a
    target: the sliding-window attention (nets.TSN) then sees contexts of every length 1..W at a
    clip's start and full windows whose keys were themselves computed over earlier windows, which
    is what the run-time key/value cache computes. ``init``: start from these weights."""
    spec = cfg.tsn
    length = opts.tsn_clip_length or 3 * spec.window
    if length < 2:
        raise ValueError(f"TSN clip length {length}: at least 2 frames")
    batch = opts.batch or cfg.batch
    per_rank = max(1, batch // d.world)
    model = TSN(spec)
    if init is not None:
        model.load_state_dict(init.state_dict())
    model = model.to(opts.device)
    net = torch.nn.parallel.DistributedDataParallel(model) if d.active else model
    sampler = D.TsnSampler(train_clips, length, seed=opts.seed * 1000 + 500 + d.rank)
    val = D.TsnSampler(val_clips, length, seed=0).fixed(seed=opts.seed)[d.rank :: d.world]
    batches = max(1, math.ceil(sampler.total_frames / (length * batch)))
    if opts.max_batches is not None:
        batches = min(batches, opts.max_batches)

    def masked(m, b):
        pred = m(b["feats"], b["mask"], all_tokens=True)
        e = ((pred - b["target"]) ** 2).mean(-1) * b["mask"]
        return e.sum(), b["mask"].sum()

    def step(m, _train):
        s, n = masked(m, to_torch(sampler.batch(per_rank), opts.device))
        return s / n.clamp(min=1.0)

    def validate(m):
        s, n = 0.0, 0.0
        for b in val:
            bs, bn = masked(m, to_torch(b, opts.device))
            s, n = s + float(bs), n + float(bn)
        return [s, n]

    hist = _epoch_loop("tsn", net, step, validate, batches, opts.epochs or cfg.epochs,
                       opts.patience or cfg.patience, opts.lr or cfg.lr, d, log, opts.tsn_budget_s)
    hist.update({"clip_length": length, "batch": batch, "train_frames": sampler.total_frames,
                 "trajectory": ("physics: our Rust physics optimiser driven by perturbed ground truth (simucap dataset physics)"
                                if all(c.v_phys is not None for c in train_clips)
                                else "kinematic proxy (true root velocity x U(0.7,1.3) + bias + noise)")})
    return model, hist
