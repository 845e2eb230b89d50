"""A reference runner of an exported model folder with ONNX Runtime, driven only by
``manifest.json``: what the Rust runtime does, in a few lines (and what the parity tests use).

>>> p = OnnxPipeline("models/full")          # doctest: +SKIP
>>> p.start(init_pose, init_vel)              # run the init graphs once   # doctest: +SKIP
>>> out = p.step(x)                           # one frame: every net in evaluation order   # doctest: +SKIP
"""
from __future__ import annotations

import json
import os
from typing import Dict, Optional

import numpy as np


class OnnxPipeline:
    def __init__(self, model_dir: str, threads: int = 1):
        import onnxruntime as ort

        with open(os.path.join(model_dir, "manifest.json"), encoding="utf-8") as f:
            self.manifest = json.load(f)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1

        def session(name):
            return ort.InferenceSession(os.path.join(model_dir, name), opts, providers=["CPUExecutionProvider"])

        self.nets = self.manifest["nets"]
        self.sessions = {n["name"]: session(n["file"]) for n in self.nets}
        self.init_sessions = {n["name"]: session(n["init"]["file"]) for n in self.nets if "file" in n.get("init", {})}
        self.tsn = session(self.manifest["tsn"]["file"]) if self.manifest.get("tsn") else None
        self.state: Dict[str, tuple] = {}

    def start(self, init_pose: np.ndarray, init_vel: Optional[np.ndarray] = None) -> None:
        """Initial states: the init graphs for nets that have one, zeros otherwise."""
        feeds = {"init_pose": np.asarray(init_pose, np.float32).reshape(1, -1)}
        if init_vel is not None:
            feeds["init_vel"] = np.asarray(init_vel, np.float32).reshape(1, -1)
        self.state = {}
        for n in self.nets:
            if n["kind"] != "rnn":
                continue
            if n["name"] in self.init_sessions:
                names = [i["name"] for i in n["init"]["inputs"]]
                h, c = self.init_sessions[n["name"]].run(["h", "c"], {k: feeds[k] for k in names})
            else:
                st = n["state"]
                h = np.zeros((st["layers"], 1, st["hidden"]), np.float32)
                c = h.copy()
            self.state[n["name"]] = (h, c)

    def step(self, x: np.ndarray) -> Dict[str, np.ndarray]:
        """One frame (x: the normalised [72] input) -> every net output ([width] each)."""
        named = {"x": np.asarray(x, np.float32).reshape(1, -1)}
        for n in self.nets:
            feeds = {i["name"]: named[i["name"]] for i in n["inputs"]}
            outs = [o["name"] for o in n["outputs"]]
            if n["kind"] == "rnn":
                h, c = self.state[n["name"]]
                feeds.update({"h": h, "c": c})
                res = self.sessions[n["name"]].run(outs + ["h_out", "c_out"], feeds)
                self.state[n["name"]] = (res[-2], res[-1])
                res = res[:-2]
            else:
                res = self.sessions[n["name"]].run(outs, feeds)
            named.update(dict(zip(outs, res)))
        return {k: v[0] for k, v in named.items() if k != "x"}

    def tsn_reset(self) -> None:
        """Empties the TSN's key/value cache (a new clip)."""
        if self.tsn is None:
            raise ValueError("this model folder has no TSN")
        c = self.manifest["tsn"]["cache"]
        self.kv = np.zeros((c["layers"], 2, c["heads"], c["slots"], c["head_dim"]), np.float32)
        self.age = np.arange(1, c["slots"] + 1, dtype=np.float32)
        self.valid = np.zeros(c["slots"], np.float32)
        self.slot = 0

    def tsn_step(self, frame: np.ndarray) -> np.ndarray:
        """Frame t's TSN features [21] -> its root velocity [3]; keeps the cache (manifest ``tsn.cache``)."""
        if self.tsn is None:
            raise ValueError("this model folder has no TSN")
        if not hasattr(self, "kv"):
            self.tsn_reset()
        out, new = self.tsn.run(["root_vel", "kv_new"], {"frame": np.asarray(frame, np.float32).reshape(1, -1),
                                                         "kv": self.kv, "age": self.age, "valid": self.valid})
        self.kv[:, :, :, self.slot] = new
        self.age += 1.0
        self.age[self.slot] = 1.0
        self.valid[self.slot] = 1.0
        self.slot = (self.slot + 1) % len(self.age)
        return out[0]
