"""Golden vectors for the Rust runtime (``--golden DIR``).

For a few sequences, one safetensors file each (``golden_<k>.safetensors``, f32), computed by torch
over the whole sequence (the reference the exported graphs are tested against):

- raw sensor frames: ``imu_ori [T, 6, 4]`` (x, y, z, w, global) and ``imu_acc [T, 6, 3]`` (global free
  acceleration, m/s^2) — the dataset's noisy copy, as a runtime would receive it;
- ``init_local_rot [24, 4]``: the local joint rotations of the first frame (the "calibrated" pose),
  from which the runtime computes ``init_pose`` (layout.pose) itself; ``init_pose [90]``,
  ``init_vel [18]`` (the ground-truth velocity sites at frame 0);
- ``x [T, 72]``: the normalised network input (:func:`simucap_train.layout.normalize_imu`);
- every network output ``<name> [T, width]`` (activated, as the exported graphs return them);
- for the TSN: ``tsn_v_old [T, 3]`` (its kinematic-proxy input trajectory velocity, world),
  ``tsn_feats [T, 21]`` and ``root_vel [T, 3]`` (its output at every frame, causal).

``golden.json`` lists the files, their sequences and these meanings. Golden vectors that are to be
COMMITTED must come from the built-in performer's dataset (``cargo run -p simucap-dataset --example
tiny``), never from ``../shared/data``.
"""
from __future__ import annotations

import json
import os
from typing import List, Optional

import numpy as np
import torch
from safetensors.numpy import save_file

from . import data as D
from . import layout as L
from .dataset import Dataset
from .nets import TSN, SimuCap

GOLDEN_FORMAT = "simucap-golden"
GOLDEN_VERSION = 1


def tsn_proxy(clip: D.Clip) -> np.ndarray:
    """Deterministic kinematic proxy old trajectory for golden vectors: 1.2 x the true root velocity
    plus a bias of (0.03, 0, -0.02) m/s."""
    return (1.2 * clip.jvel[:, 0].astype(np.float64) + np.array([0.03, 0.0, -0.02])).astype(np.float32)


def sequence_vectors(model: SimuCap, tsn: Optional[TSN], ds: Dataset, meta: dict, frames: int) -> dict:
    t = ds.load(meta)
    n = min(frames, int(meta["frames"]))
    t = {k: (v[:n] if k != "offsets" else v) for k, v in t.items()}
    clip = D.Clip(t, meta)
    fr = D.frames_at(clip, np.arange(n, dtype=np.float64), "noisy", 1.0)
    s = D.targets_and_inputs(fr)
    out = {
        "imu_ori": t["imu_ori_noisy"], "imu_acc": t["imu_acc_noisy"],
        "init_local_rot": t["local_rot"][0], "init_pose": s["init_pose"], "init_vel": s["init_vel"], "x": s["x"],
    }
    with torch.no_grad():
        outs, _ = model(torch.from_numpy(s["x"])[None], torch.from_numpy(s["init_pose"])[None], torch.from_numpy(s["init_vel"])[None])
    out.update({k: v[0].numpy() for k, v in outs.items()})
    if tsn is not None:
        v_old = tsn_proxy(clip)
        feats = D.tsn_features(v_old, clip.acc["noisy"])
        with torch.no_grad():  # the whole clip at once: sliding-window attention, every frame's output
            rv = tsn(torch.from_numpy(feats[None].astype(np.float32)), torch.ones(1, len(feats)), all_tokens=True)[0].numpy()
        out.update({"tsn_v_old": v_old, "tsn_feats": feats, "root_vel": rv})
    return {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in out.items()}


def write_golden(model: SimuCap, tsn: Optional[TSN], ds: Dataset, metas: List[dict], out_dir: str, frames: int = 360) -> dict:
    os.makedirs(out_dir, exist_ok=True)
    model = model.cpu().eval()
    tsn = None if tsn is None else tsn.cpu().eval()
    files = []
    for k, meta in enumerate(metas):
        vec = sequence_vectors(model, tsn, ds, meta, frames)
        name = f"golden_{k}.safetensors"
        save_file(vec, os.path.join(out_dir, name))
        files.append({"file": name, "origin": meta.get("origin", ""), "source": meta.get("source", ""),
                      "licence": meta.get("licence", ""), "frames": int(vec["x"].shape[0]),
                      "tensors": {n: list(v.shape) for n, v in vec.items()}})
    index = {
        "format": GOLDEN_FORMAT, "version": GOLDEN_VERSION, "config": model.cfg.name, "tiny": model.cfg.tiny,
        "acc_scale": L.ACC_SCALE, "imu_variant": "noisy", "files": files,
        "meaning": {
            "imu_ori": "raw global sensor orientations, xyzw", "imu_acc": "raw global free accelerations, m/s^2",
            "init_local_rot": "local joint rotations of frame 0 (calibrated pose), xyzw",
            "x": "normalised input", "init_pose": "init-net pose input", "init_vel": "init-net velocity input",
            "tsn_v_old": "TSN input trajectory velocity (kinematic proxy), world, m/s",
            "tsn_feats": "TSN per-frame features", "root_vel": "TSN output per frame (causal, sliding window)",
            "other": "network outputs by manifest name, activated",
        },
        "tolerance": 1e-5,
    }
    with open(os.path.join(out_dir, "golden.json"), "w", encoding="utf-8") as f:
        json.dump(index, f, indent=2)
    return index
