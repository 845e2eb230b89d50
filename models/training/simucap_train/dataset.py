"""Reader of simucap's training dataset (``simucap dataset build``; format spec:
``crates/dataset/FORMAT.md``): ``index.json`` + one safetensors file of f32 tensors per sequence.

>>> ds = Dataset("out/dataset")                       # doctest: +SKIP
>>> ds.sequences(split="train", licence="permissive")  # metadata dicts  # doctest: +SKIP
>>> seq = ds.load(ds.index["sequences"][0])             # dict name -> np.ndarray  # doctest: +SKIP

Quaternions are x, y, z, w. Non-commercial (CC BY-NC, Bandai Namco) sequences are marked
``licence_class == "non-commercial"``; pass ``licence="permissive"`` to leave them out.
"""
from __future__ import annotations

import json
import os
from typing import Dict, Iterator, List, Optional

import numpy as np
from safetensors.numpy import load_file

FORMAT_NAME = "simucap-dataset"
FORMAT_VERSION = 1

#: Tensor name -> shape (T = frames), as written by the Rust crate ``simucap-dataset``.
TENSORS = {
    "local_rot": ("T", 24, 4),
    "root_pos": ("T", 3),
    "joint_pos": ("T", 24, 3),
    "joint_vel": ("T", 24, 3),
    "imu_ori": ("T", 6, 4),
    "imu_acc": ("T", 6, 3),
    "imu_ori_noisy": ("T", 6, 4),
    "imu_acc_noisy": ("T", 6, 3),
    "imu_valid_noisy": ("T", 6),
    "contact": ("T", 2),
    "offsets": (24, 3),
}


class DatasetError(ValueError):
    """The folder is not a readable simucap dataset (message says why)."""


class Dataset:
    """A built dataset folder."""

    def __init__(self, root: str):
        self.root = os.fspath(root)
        path = os.path.join(self.root, "index.json")
        try:
            with open(path, encoding="utf-8") as f:
                self.index = json.load(f)
        except FileNotFoundError as e:
            raise DatasetError(f"{path}: not found (build one with `simucap dataset build`)") from e
        except json.JSONDecodeError as e:
            raise DatasetError(f"{path}: invalid JSON: {e}") from e
        fmt, ver = self.index.get("format"), self.index.get("version")
        if fmt != FORMAT_NAME or ver != FORMAT_VERSION:
            raise DatasetError(f"{path}: format {fmt!r} version {ver!r}; this reader reads {FORMAT_NAME!r} {FORMAT_VERSION}")
        if self.index.get("quaternion_order") != "xyzw":
            raise DatasetError(f"{path}: quaternion order {self.index.get('quaternion_order')!r}, expected 'xyzw'")
        self.fps = float(self.index["fps"])
        self.sensor_order: List[str] = list(self.index["sensor_order"])
        self.joint_names: List[str] = list(self.index["joint_names"])
        self.parents = tuple(int(p) for p in self.index["parents"])

    def sequences(self, split: Optional[str] = None, licence: str = "any", source: Optional[str] = None) -> List[dict]:
        """Metadata of the sequences, filtered by split (train / validation / test), licence
        (``any`` or ``permissive``) and source."""
        if licence not in ("any", "permissive"):
            raise ValueError(f"licence must be 'any' or 'permissive', not {licence!r}")
        out = []
        for s in self.index["sequences"]:
            if split is not None and s["split"] != split:
                continue
            if licence == "permissive" and s["licence_class"] != "permissive":
                continue
            if source is not None and s["source"] != source:
                continue
            out.append(s)
        return out

    def load(self, meta: dict) -> Dict[str, np.ndarray]:
        """All tensors of one sequence (``meta`` from :meth:`sequences`), shapes checked."""
        path = os.path.join(self.root, meta["file"])
        try:
            tensors = load_file(path)
        except Exception as e:  # safetensors raises its own error types
            raise DatasetError(f"{path}: {e}") from e
        frames = int(meta["frames"])
        for name, shape in TENSORS.items():
            if name not in tensors:
                raise DatasetError(f"{path}: tensor {name!r} missing")
            want = tuple(frames if d == "T" else d for d in shape)
            got = tuple(tensors[name].shape)
            if got != want:
                raise DatasetError(f"{path}: tensor {name!r} has shape {got}, expected {want}")
            if tensors[name].dtype != np.float32:
                raise DatasetError(f"{path}: tensor {name!r} is {tensors[name].dtype}, expected float32")
        return tensors

    def __iter__(self) -> Iterator[Dict[str, np.ndarray]]:
        for meta in self.index["sequences"]:
            yield self.load(meta)

    def __len__(self) -> int:
        return len(self.index["sequences"])

    def minutes(self, **filters) -> float:
        """Minutes of motion in the sequences selected by :meth:`sequences`' filters."""
        return sum(s["frames"] for s in self.sequences(**filters)) / self.fps / 60.0
