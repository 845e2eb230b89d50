"""``python -m simucap_train --data DIR --out models/ --config full|kinematic|old|old_tsn [--tiny]``

Reads a dataset export (``simucap dataset build``), trains the configuration's networks (then the
TSN where the configuration has one), exports every graph to ``OUT/<config>/`` (``<config>_tiny``
with ``--tiny``) with ``manifest.json``, ``weights.pt`` and ``train_log.json``; ``--golden DIR``
also writes golden vectors. Under ``torchrun`` it trains with DDP; rank 0 writes the files.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import torch

from . import data as D
from .config import CONFIGS, get_config
from .dataset import Dataset, DatasetError
from .export import export_all, save_weights
from .golden import write_golden
from .nets import TSN, SimuCap
from .train import TrainOptions, setup, train_main, train_tsn


def parse(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m simucap_train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="dataset folder (index.json + safetensors), from `simucap dataset build`")
    p.add_argument("--out", required=True, help="models folder; files go to OUT/<config>[_tiny]/")
    p.add_argument("--config", required=True, choices=CONFIGS)
    p.add_argument("--tiny", action="store_true", help="tiny networks, 2 epochs, short windows: trains in seconds (tests)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, help="maximum epochs (default: 100, tiny 2)")
    p.add_argument("--patience", type=int, help="early-stopping patience in epochs (default 10)")
    p.add_argument("--batch", type=int, help="global batch size (default 64, tiny 8)")
    p.add_argument("--lr", type=float, help="Adam learning rate (default 1e-4)")
    p.add_argument("--window", type=int, help="training window in frames (default 180, tiny 32)")
    p.add_argument("--max-batches", type=int, help="cap batches per epoch (smoke runs)")
    p.add_argument("--max-sequences", type=int, help="use at most this many training sequences (spread over the list)")
    p.add_argument("--licence", choices=("any", "permissive"), default="any", help="'permissive' leaves out non-commercial data")
    p.add_argument("--threads", type=int, help="torch CPU threads")
    p.add_argument("--device", default="cpu", help="cpu or cuda[:N]")
    p.add_argument("--hidden", type=int, help="override every LSTM's hidden size (paper: 256) - a measured trade-off only")
    p.add_argument("--tsn-width", type=int, help="TSN model width (default: paper's 512)")
    p.add_argument("--tsn-ff", type=int, help="TSN feed-forward width")
    p.add_argument("--exporter", choices=("legacy", "dynamo"), default="legacy", help="torch ONNX exporter (default legacy, dynamo=False)")
    p.add_argument("--budget-minutes", type=float, help="wall-clock budget of the nets stage: no epoch starts that would end after it (best epoch kept)")
    p.add_argument("--tsn-budget-minutes", type=float, help="wall-clock budget of the TSN stage")
    p.add_argument("--nets-from", help="take the (non-TSN) networks from this trained model folder's weights.pt instead of training them "
                   "(same network specs required; e.g. full = kinematic's nets + a TSN)")
    p.add_argument("--tsn-from", help="take the TSN from this trained model folder's weights.pt instead of training it")
    p.add_argument("--tsn-init", help="start the TSN's training from this trained model folder's TSN weights (fine-tuning; "
                   "same TSN spec required) instead of a random initialisation")
    p.add_argument("--tsn-physics", default="physics", metavar="FOLDER",
                   help="with --tsn-source physics: the physics folder under DATA (default 'physics', driven by perturbed ground "
                        "truth; 'physics-<config>' from `simucap dataset physics --models DIR --config <config>` is the "
                        "trajectory the pipeline really feeds the TSN)")
    p.add_argument("--tsn-clip-length", type=int, help="frames per TSN training clip (default: 3 windows; every frame a target, "
                   "so clips longer than the window train the sliding-window attention across window boundaries)")
    p.add_argument("--tsn-source", choices=("physics", "proxy"), default="physics",
                   help="TSN input trajectory: 'physics' = DATA/physics/ from `simucap dataset physics` (our Rust physics optimiser), "
                   "'proxy' = a kinematic proxy (scaled true velocity; tests only)")
    p.add_argument("--golden", help="also write golden vectors into this folder")
    p.add_argument("--golden-sequences", type=int, default=3)
    p.add_argument("--golden-frames", type=int, default=360)
    return p.parse_args(argv)


def _spread(metas, n):
    if n is None or n >= len(metas):
        return metas
    step = len(metas) / n
    return [metas[int(i * step)] for i in range(n)]


def _load_weights(folder: str) -> dict:
    path = os.path.join(folder, "weights.pt")
    if not os.path.exists(path):
        raise ValueError(f"{path}: no such file (train that configuration first)")
    return torch.load(path, map_location="cpu", weights_only=False)


def _train_log(folder: str) -> dict:
    path = os.path.join(folder, "train_log.json")
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    return {}


def load_nets(cfg, folder: str):
    """The non-TSN networks of ``folder`` (a trained configuration with the same network specs)."""
    w = _load_weights(folder)
    if w["config"]["nets"] != cfg.to_json()["nets"]:
        raise ValueError(f"{folder}: its networks differ from configuration {cfg.name!r}'s (sizes or wiring)")
    model = SimuCap(cfg)
    model.load_state_dict(w["model"])
    hist = dict(_train_log(folder).get("nets") or {})
    hist["taken_from"] = os.path.abspath(folder)
    return model, hist


def load_tsn(cfg, folder: str):
    w = _load_weights(folder)
    if w.get("tsn") is None or w["config"]["tsn"] != cfg.to_json()["tsn"]:
        raise ValueError(f"{folder}: no TSN with configuration {cfg.name!r}'s TSN spec")
    tsn = TSN(cfg.tsn)
    tsn.load_state_dict(w["tsn"])
    hist = dict(_train_log(folder).get("tsn") or {})
    hist["taken_from"] = os.path.abspath(folder)
    return tsn, hist


def main(argv=None) -> int:
    a = parse(argv)
    if a.threads:
        torch.set_num_threads(a.threads)
    cfg = get_config(a.config, tiny=a.tiny)
    if a.hidden:
        for n in cfg.nets:
            n.hidden = a.hidden
    if cfg.tsn is not None:
        if a.tsn_width:
            cfg.tsn.d_model = a.tsn_width
        if a.tsn_ff:
            cfg.tsn.ff = a.tsn_ff
    d = setup(a.seed, a.device)

    def log(msg):
        if d.rank == 0:
            print(msg, flush=True)

    try:
        ds = Dataset(a.data)
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if ds.fps != 60.0:
        print(f"error: {a.data}: dataset at {ds.fps} Hz; the networks run at 60 Hz", file=sys.stderr)
        return 2
    train_m = _spread(ds.sequences(split="train", licence=a.licence), a.max_sequences)
    val_m = ds.sequences(split="validation", licence=a.licence)
    if not train_m:
        print(f"error: {a.data}: no training sequences (licence filter {a.licence!r})", file=sys.stderr)
        return 2
    if not val_m:
        log("warning: no validation sequences; validating on the training sequences (early stopping is then meaningless)")
        val_m = train_m
    t0 = time.perf_counter()
    train_clips, val_clips = D.load_clips(ds, train_m), D.load_clips(ds, val_m)
    log(f"{cfg.name}{' (tiny)' if cfg.tiny else ''}: {len(train_clips)} training sequences "
        f"({sum(c.frames for c in train_clips)} frames), {len(val_clips)} validation; "
        f"loaded in {time.perf_counter() - t0:.1f} s; {d.world} process(es), {torch.get_num_threads()} thread(s)")
    opts = TrainOptions(seed=a.seed, epochs=a.epochs, patience=a.patience, batch=a.batch, lr=a.lr,
                        window=a.window, device=a.device, max_batches=a.max_batches,
                        budget_s=None if a.budget_minutes is None else a.budget_minutes * 60,
                        tsn_budget_s=None if a.tsn_budget_minutes is None else a.tsn_budget_minutes * 60,
                        tsn_clip_length=a.tsn_clip_length)
    t1 = time.perf_counter()
    try:
        if a.nets_from:
            model, hist = load_nets(cfg, a.nets_from)
            log(f"networks taken from {a.nets_from} (not retrained)")
        else:
            model, hist = train_main(cfg, train_clips, val_clips, opts, d, log)
        tsn, tsn_hist = None, None
        if cfg.tsn is not None:
            if a.tsn_from:
                tsn, tsn_hist = load_tsn(cfg, a.tsn_from)
                log(f"TSN taken from {a.tsn_from} (not retrained)")
            else:
                tsn_train, tsn_val = train_clips, val_clips
                if a.tsn_source == "physics":
                    tsn_train, tsn_val = D.attach_physics(ds, train_clips, a.tsn_physics), D.attach_physics(ds, val_clips, a.tsn_physics)
                    log(f"TSN on physics trajectories: {len(tsn_train)} of {len(train_clips)} training and {len(tsn_val)} of "
                        f"{len(val_clips)} validation sequences (the others' physics runs diverged)")
                    if not tsn_train or not tsn_val:
                        raise ValueError("no usable physics trajectories for the TSN")
                init = None
                if a.tsn_init:
                    init, _ = load_tsn(cfg, a.tsn_init)
                    log(f"TSN training starts from {a.tsn_init}'s TSN")
                tsn, tsn_hist = train_tsn(cfg, tsn_train, tsn_val, opts, d, log, init=init)
                if a.tsn_init:
                    tsn_hist["initialised_from"] = os.path.abspath(a.tsn_init)
                if a.tsn_source == "physics":
                    tsn_hist["physics_folder"] = a.tsn_physics
                    with open(os.path.join(a.data, a.tsn_physics, "index.json"), encoding="utf-8") as f:
                        tsn_hist["trajectory"] = "physics: " + json.load(f).get("description", "")
    except (DatasetError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    seconds = time.perf_counter() - t1
    log(f"trained in {seconds:.1f} s")
    if d.active:
        import torch.distributed as dist

        dist.barrier()
        dist.destroy_process_group()
    if d.rank != 0:
        return 0
    out_dir = os.path.join(a.out, cfg.name + ("_tiny" if cfg.tiny else ""))
    training = {
        "dataset": {"path": os.path.abspath(a.data), "build": ds.index.get("build", {}), "licence_filter": a.licence,
                    "train_sequences": len(train_m), "validation_sequences": len(val_m),
                    "non_commercial_sequences": sum(m["licence_class"] != "permissive" for m in train_m)},
        "seed": a.seed, "world_size": d.world, "seconds": seconds, "nets": hist, "tsn": tsn_hist,
        "config": cfg.to_json(),
    }
    manifest = export_all(model, tsn, cfg, out_dir, training, exporter=a.exporter)
    save_weights(model, tsn, cfg, os.path.join(out_dir, "weights.pt"))
    with open(os.path.join(out_dir, "train_log.json"), "w", encoding="utf-8") as f:
        json.dump(training, f, indent=2)
    log(f"wrote {len(manifest['nets'])} networks{' + TSN' if tsn is not None else ''} to {out_dir}")
    if a.golden:
        metas = ds.sequences(split="test", licence=a.licence) or val_m
        idx = write_golden(model, tsn, ds, metas[: a.golden_sequences], a.golden, a.golden_frames)
        log(f"wrote {len(idx['files'])} golden files to {a.golden}")
    return 0
