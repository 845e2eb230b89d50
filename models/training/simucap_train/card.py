"""``python -m simucap_train.card MODELS_DIR... --data DATASET [--split validation]``: the model
card's tables, measured from the trained folders (not typed by hand).

For every folder (``models/<config>``): parameters and file sizes from the manifest and the files,
training time, epochs, stop reason and best validation loss from ``train_log.json``, and the
validation loss per output, recomputed here with the trained weights (``weights.pt``) on the
dataset's validation windows (same windows and noise copy as training's validation: the dataset's
noisy IMU copy, no augmentation). Losses are the training losses: masked mean squared error per
output component (6D rotations, m/s for velocities) and binary cross-entropy for the contacts;
the TSN's is the squared error of the corrected root velocity (m/s)^2 on its validation clips.
Also reported: the pose output's mean angle error in degrees (6D -> rotation matrix, against the
target), the contact accuracy at 0.5 and the TSN's root-speed error (m/s) next to its input's.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np
import torch

from . import data as D
from . import layout as L
from .config import Config, TsnSpec, NetSpec, InputSpec
from .dataset import Dataset
from .nets import TSN, SimuCap
from .train import loss_terms, to_torch


def _config_from_json(j: dict) -> Config:
    nets = []
    for n in j["nets"]:
        n = dict(n)
        n["inputs"] = [InputSpec(**i) for i in n["inputs"]]
        n["init_hidden"] = tuple(n["init_hidden"])
        nets.append(NetSpec(**n))
    tsn = TsnSpec(**j["tsn"]) if j.get("tsn") else None
    rest = {k: v for k, v in j.items() if k not in ("nets", "tsn")}
    return Config(nets=nets, tsn=tsn, **rest)


def _angle_deg(pred6: torch.Tensor, target6: torch.Tensor) -> torch.Tensor:
    """Per joint rotation angle between two 6D rotations, degrees, [..., J]."""
    a = L.r6d_to_matrix(pred6.reshape(pred6.shape[:-1] + (-1, 6)))
    b = L.r6d_to_matrix(target6.reshape(target6.shape[:-1] + (-1, 6)))
    rel = torch.einsum("...ji,...jk->...ik", a, b)
    cos = ((rel.diagonal(dim1=-2, dim2=-1).sum(-1) - 1) / 2).clamp(-1, 1)
    return torch.rad2deg(torch.acos(cos))


def evaluate(folder: str, ds: Dataset, split: str, licence: str) -> dict:
    w = torch.load(os.path.join(folder, "weights.pt"), map_location="cpu", weights_only=False)
    cfg = _config_from_json(w["config"])
    metas = ds.sequences(split=split, licence=licence)
    clips = D.load_clips(ds, metas)
    model = SimuCap(cfg)
    model.load_state_dict(w["model"])
    model.eval()
    window = cfg.window
    with open(os.path.join(folder, "train_log.json"), encoding="utf-8") as f:
        log = json.load(f)
    window = (log.get("nets") or {}).get("window", window)
    sums, frames = {}, 0.0
    ang_sum, contact_ok = 0.0, 0.0
    with torch.no_grad():
        wins = D.fixed_windows(clips, window)
        for i in range(0, len(wins), 64):
            b = to_torch(D.collate(wins[i : i + 64], window), "cpu")
            _, raw = model(b["x"], b["init_pose"], b["init_vel"])
            n = float(b["mask"].sum())
            for k, v in loss_terms(raw, b).items():
                sums[k] = sums.get(k, 0.0) + float(v) * n
            frames += n
            m = b["mask"]
            if "pose" in raw:
                ang_sum += float((_angle_deg(raw["pose"], b["pose"]).mean(-1) * m).sum())
            if "contact" in raw:
                ok = ((raw["contact"] > 0) == (b["contact"] > 0.5)).float().mean(-1)
                contact_ok += float((ok * m).sum())
    out = {"validation_frames": int(frames), "loss_per_output": {k: v / frames for k, v in sums.items()},
           "pose_angle_error_deg": ang_sum / frames, "contact_accuracy": contact_ok / frames}
    if w.get("tsn") is not None:
        tsn = TSN(cfg.tsn)
        tsn.load_state_dict(w["tsn"])
        tsn.eval()
        try:
            tsn_clips = D.attach_physics(ds, clips, (log.get("tsn") or {}).get("physics_folder", "physics"))
        except Exception as e:  # noqa: BLE001 - reported, not fatal for the card
            out["tsn_error"] = str(e)
        else:
            se, se_in, speed, speed_in, n = 0.0, 0.0, 0.0, 0.0, 0.0
            with torch.no_grad():
                # Clips of the training clip length (train.train_tsn: 3 windows unless told otherwise).
                length = (log.get("tsn") or {}).get("clip_length") or 3 * cfg.tsn.window
                for b in D.TsnSampler(tsn_clips, length, seed=0).fixed(seed=0):
                    t = to_torch(b, "cpu")
                    pred = tsn(t["feats"], t["mask"], all_tokens=True)
                    m = t["mask"]
                    v_in = t["feats"][..., :3]
                    se += float((((pred - t["target"]) ** 2).mean(-1) * m).sum())
                    se_in += float((((v_in - t["target"]) ** 2).mean(-1) * m).sum())
                    speed += float(((pred.norm(dim=-1) - t["target"].norm(dim=-1)).abs() * m).sum())
                    speed_in += float(((v_in.norm(dim=-1) - t["target"].norm(dim=-1)).abs() * m).sum())
                    n += float(m.sum())
            out["tsn"] = {"frames": int(n), "val_mse": se / n, "input_mse": se_in / n,
                          "speed_error_ms": speed / n, "input_speed_error_ms": speed_in / n}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m simucap_train.card", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folders", nargs="+")
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="validation")
    p.add_argument("--json", help="also write the numbers to this file")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    ds = Dataset(a.data)
    rows, allj = [], {}
    for folder in a.folders:
        man_path = os.path.join(folder, "manifest.json")
        if not os.path.exists(man_path):
            print(f"error: {man_path}: no such file", file=sys.stderr)
            return 2
        with open(man_path, encoding="utf-8") as f:
            man = json.load(f)
        tr = man["training"]
        licence = tr["dataset"]["licence_filter"]
        params = sum(n["parameters"] for n in man["nets"]) + ((man["tsn"] or {}).get("parameters") or 0)
        files = [n["file"] for n in man["nets"]] + [n["init"]["file"] for n in man["nets"] if (n.get("init") or {}).get("file")]
        if man.get("tsn"):
            files.append(man["tsn"]["file"])
        size = sum(os.path.getsize(os.path.join(folder, f)) for f in files)
        ev = evaluate(folder, ds, a.split, licence)
        nets = tr["nets"] or {}
        tsn = tr.get("tsn") or {}
        allj[folder] = {"manifest_training": tr, "evaluation": ev, "parameters": params, "onnx_bytes": size}
        rows.append((folder, man["config"], licence, params, size, nets, tsn, ev))
    print("| folder | config | data | parameters | ONNX size | nets: epochs, stop, minutes | nets best val loss | TSN: epochs, minutes, val MSE |")
    print("|---|---|---|---|---|---|---|---|")
    for folder, cfgname, licence, params, size, nets, tsn, ev in rows:
        ne = len(nets.get("epochs", []))
        tsn_txt = "-"
        if tsn:
            tsn_txt = f"{len(tsn.get('epochs', []))}, {tsn.get('seconds', 0) / 60:.1f}, {tsn.get('best_val_loss', math.nan):.4f}"
        src = " (reused)" if nets.get("taken_from") else ""
        print(f"| `{folder}` | {cfgname} | {licence} | {params:,} | {size / 1e6:.1f} MB | {ne}, {nets.get('stopped_by', '?')}, "
              f"{nets.get('seconds', 0) / 60:.1f}{src} | {nets.get('best_val_loss', math.nan):.4f} | {tsn_txt} |")
    print()
    print(f"Per output, {a.split} split (recomputed from weights.pt):")
    print()
    print("| folder | pose MSE (6D) | pose angle error | contact BCE | contact accuracy | joint-velocity MSE | site-velocity MSE | TSN MSE (input MSE) | TSN speed error (input) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for folder, _c, _l, _p, _s, _n, _t, ev in rows:
        lp = ev["loss_per_output"]
        t = ev.get("tsn")
        tt = f"{t['val_mse']:.4f} ({t['input_mse']:.4f})" if t else "-"
        ts = f"{t['speed_error_ms']:.3f} m/s ({t['input_speed_error_ms']:.3f})" if t else "-"
        print(f"| `{folder}` | {lp.get('pose', math.nan):.4f} | {ev['pose_angle_error_deg']:.1f}° | {lp.get('contact', math.nan):.4f} | "
              f"{100 * ev['contact_accuracy']:.1f} % | {lp.get('jvel', math.nan):.4f} | {lp.get('vel', math.nan):.4f} | {tt} | {ts} |")
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump(allj, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
