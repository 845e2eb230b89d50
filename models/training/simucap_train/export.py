"""ONNX export (opset 17, one self-contained file per graph) and ``manifest.json``.

ONNX Runtime is stateless, so every recurrent network is exported as a SINGLE-STEP graph with its
state explicit (STACK.md): inputs = the net's named inputs + ``h``, ``c`` (``[layers, batch,
hidden]``), outputs = its named outputs + ``h_out``, ``c_out``. The caller feeds ``h_out``/``c_out``
back as the next frame's ``h``/``c``. The learnable initialisation is a separate graph
``<net>_init.onnx`` (init inputs -> ``h``, ``c``), run once at the calibrated start; a net without one
starts from zeros (the manifest says which). Input subsets (a region's sensors) are selected inside
the graphs, so the runtime feeds whole named tensors. The TSN is exported in its one-frame form
(:class:`nets.TsnStep`): this frame's features and a key/value cache of the previous window - 1
frames in, the velocity and this frame's keys and values out; the caller keeps the cache (a ring).

Exporter: by default torch's TorchScript-based exporter (``dynamo=False``; deprecated, but one graph
exported in about 1 s here against about 11 s with dynamo): it maps ``nn.LSTM`` onto the ONNX ``LSTM`` operator (gate order converted by
torch). ``exporter="dynamo"`` uses the torch.export-based one (needs onnxscript); both are covered
by the parity tests.
The batch dimension is dynamic (named ``batch``) with the legacy exporter, 1 with dynamo; the
runtime uses 1.
"""
from __future__ import annotations

import hashlib
import json
import os
import warnings
from typing import Dict, List, Optional

import torch
from torch import nn

from . import __version__
from . import layout as L
from .config import Config, NetSpec
from .nets import TSN, TSN_FEATURES, SimuCap, TsnStep, count_parameters

OPSET = 17
MANIFEST_FORMAT = "simucap-models"
MANIFEST_VERSION = 1

#: What each tensor name means (manifest documentation).
MEANING = {
    "x": "normalised IMU input (layout.input)",
    "g": "GFE global features",
    "vel": "VRN pseudo-velocities of the velocity sites (layout.velocity_sites), m/s",
    "pose": "6D of R_root^T R_j for layout.pose.joints",
    "contact": "foot contact probability, [left, right]",
    "jvel": "joint velocities R_root^T v_j (layout.joint_velocity), m/s",
    "init_pose": "calibrated initial pose: layout.pose representation",
    "init_vel": "initial velocity-site velocities: layout.velocity_sites representation (0 when standing still)",
    "h": "LSTM hidden state in", "c": "LSTM cell state in",
    "h_out": "LSTM hidden state out (feed back as h)", "c_out": "LSTM cell state out (feed back as c)",
}
for _r, _s in L.REGIONS.items():
    MEANING[f"rot_{_r}"] = f"6D of R_root^T R_j for joints {list(_s['joints'])}"
    MEANING[f"lvel_{_r}"] = f"R_root^T (v_j - v_root) for joints {list(_s['joints'])}, m/s"


class _Step(nn.Module):
    def __init__(self, net, names: List[str]):
        super().__init__()
        self.net, self.names = net, names

    def forward(self, *args):
        named = dict(zip(self.names, args))
        h, c = args[len(self.names)], args[len(self.names) + 1]
        y, (h2, c2) = self.net.step_raw({k: v[:, None, :] for k, v in named.items()}, (h, c))
        outs = self.net.split(y[:, 0], activate=True)
        return tuple(outs.values()) + (h2, c2)


class _Init(nn.Module):
    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, *args):
        return self.net.init(torch.cat(args, dim=-1)) if len(args) > 1 else self.net.init(args[0])


class _Mlp(nn.Module):
    def __init__(self, net, names):
        super().__init__()
        self.net, self.names = net, names

    def forward(self, *args):
        return tuple(self.net(dict(zip(self.names, args))).values())


EXPORTERS = ("legacy", "dynamo")


def _export(module: nn.Module, args, path: str, inputs: List[str], outputs: List[str], dynamic: Dict[str, Dict[int, str]],
            exporter: str = "legacy"):
    module.eval()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if exporter == "legacy":
            torch.onnx.export(
                module, tuple(args), path, input_names=inputs, output_names=outputs,
                dynamic_axes=dynamic, opset_version=OPSET, dynamo=False, do_constant_folding=True,
            )
        elif exporter == "dynamo":
            # Needs onnxscript; one self-contained file (external_data=False, STACK.md). Batch fixed
            # at 1: torch cannot turn these dynamic_axes into dynamic_shapes (batch 1 specialises).
            torch.onnx.export(
                module, tuple(args), path, input_names=inputs, output_names=outputs,
                opset_version=OPSET, dynamo=True, external_data=False, verbose=False,
            )
        else:
            raise ValueError(f"unknown exporter {exporter!r}; one of {EXPORTERS}")


def _unique_inputs(spec: NetSpec) -> List[str]:
    names: List[str] = []
    for i in spec.inputs:
        if i.name not in names:
            names.append(i.name)
    return names


def _tensor(name: str, shape, extra: Optional[dict] = None) -> dict:
    d = {"name": name, "shape": list(shape), "dtype": "float32", "meaning": MEANING.get(name, "")}
    if extra:
        d.update(extra)
    return d


def _sha256(path: str) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def export_all(model: SimuCap, tsn: Optional[TSN], cfg: Config, out_dir: str, training: Optional[dict] = None,
               exporter: str = "legacy") -> dict:
    """Write every graph and ``manifest.json`` into ``out_dir``; returns the manifest."""
    os.makedirs(out_dir, exist_ok=True)
    model = model.cpu().eval()
    widths = model.widths
    nets = []
    for spec in cfg.nets:
        net = model.nets[spec.name]
        names = _unique_inputs(spec)
        args = [torch.zeros(1, widths[n]) for n in names]
        batch = {n: {0: "batch"} for n in names + list(spec.outputs)}
        entry = {
            "name": spec.name, "kind": spec.kind, "meaning": spec.meaning, "file": f"{spec.name}.onnx",
            "inputs": [_tensor(n, ["batch", widths[n]]) for n in names],
            "input_subsets": {i.name: i.index for i in spec.inputs if i.index is not None},
            "outputs": [_tensor(n, ["batch", w], {"activation": spec.activation.get(n, "none")}) for n, w in spec.outputs.items()],
            "parameters": count_parameters(net),
        }
        path = os.path.join(out_dir, entry["file"])
        if spec.kind == "mlp":
            _export(_Mlp(net, names), args, path, names, list(spec.outputs), batch, exporter)
        else:
            st = ["layers", "batch", "hidden"]
            h0 = torch.zeros(spec.layers, 1, spec.hidden)
            dyn = dict(batch)
            dyn.update({k: {1: "batch"} for k in ("h", "c", "h_out", "c_out")})
            _export(_Step(net, names), args + [h0, h0.clone()], path, names + ["h", "c"], list(spec.outputs) + ["h_out", "c_out"], dyn, exporter)
            entry["state"] = {
                "layers": spec.layers, "hidden": spec.hidden, "shape": [spec.layers, "batch", spec.hidden],
                "inputs": ["h", "c"], "outputs": ["h_out", "c_out"],
                "note": "feed h_out, c_out back as h, c of the next frame",
            }
            if spec.init:
                init_file = f"{spec.name}_init.onnx"
                iargs = [torch.zeros(1, widths[n]) for n in spec.init]
                _export(_Init(net), iargs, os.path.join(out_dir, init_file), list(spec.init), ["h", "c"],
                        {**{n: {0: "batch"} for n in spec.init}, "h": {1: "batch"}, "c": {1: "batch"}}, exporter)
                entry["init"] = {
                    "file": init_file, "inputs": [_tensor(n, ["batch", widths[n]]) for n in spec.init],
                    "outputs": [_tensor("h", st), _tensor("c", st)], "sha256": _sha256(os.path.join(out_dir, init_file)),
                }
            else:
                entry["init"] = {"zeros": True, "note": "initial h and c are zeros"}
        entry["sha256"] = _sha256(path)
        nets.append(entry)

    tsn_entry = None
    if tsn is not None:
        tsn = tsn.cpu().eval()
        sp = tsn.spec
        w, slots, dk = sp.window, sp.window - 1, sp.d_model // sp.heads
        kv_shape = [sp.layers, 2, sp.heads, slots, dk]
        path = os.path.join(out_dir, "tsn.onnx")
        _export(TsnStep(tsn), [torch.zeros(1, TSN_FEATURES), torch.zeros(*kv_shape), torch.arange(1, slots + 1).float(),
                               torch.zeros(slots)], path, ["frame", "kv", "age", "valid"], ["root_vel", "kv_new"], {}, exporter)
        tsn_entry = {
            "name": "tsn", "kind": "kv_cache", "file": "tsn.onnx", "window": w, "parameters": count_parameters(tsn),
            "cache": {"layers": sp.layers, "heads": sp.heads, "head_dim": dk, "slots": slots,
                      "note": "kv holds the keys and values of the last `slots` frames, one slot each, in any order; after a step "
                              "write kv_new into the slot of the oldest frame (a ring), set its age to 0 and valid to 1, "
                              "then add 1 to every age before the next step"},
            "inputs": [
                {"name": "frame", "shape": [1, TSN_FEATURES], "dtype": "float32",
                 "meaning": "frame t: [v_old (3, m/s, world: (p(t)-p(t-1))*fps of the physics trajectory), "
                            "free acc of the 6 sensors / acc_scale (18, world)]"},
                {"name": "kv", "shape": kv_shape, "dtype": "float32",
                 "meaning": "[layer, key|value, head, slot, head_dim]: the cached keys and values of earlier frames"},
                {"name": "age", "shape": [slots], "dtype": "float32",
                 "meaning": "frames between each slot's frame and frame t (1..slots); its ALiBi distance"},
                {"name": "valid", "shape": [slots], "dtype": "float32",
                 "meaning": "1 where the slot holds a frame, 0 where it is empty (before the clip start)"},
            ],
            "outputs": [
                {"name": "root_vel", "shape": [1, 3], "dtype": "float32",
                 "meaning": "scale-corrected root velocity of frame t, m/s, world frame; integrate p(t) = p(t-1) + root_vel / fps"},
                {"name": "kv_new", "shape": [sp.layers, 2, sp.heads, dk], "dtype": "float32",
                 "meaning": "frame t's keys and values per layer: the cache entry of frame t"},
            ],
            "spec": {"d_model": sp.d_model, "heads": sp.heads, "layers": sp.layers, "ff": sp.ff,
                     "positional_encoding": "ALiBi (relative)",
                     "mask": "causal sliding window: a frame attends to itself and the window - 1 frames before it, "
                             "empty slots excluded; additive -1e9",
                     "receptive_field": sp.layers * slots + 1, "alibi_slopes": "2^(-8h/heads), h=1..heads"},
            "sha256": _sha256(path),
        }

    manifest = {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "config": cfg.name,
        "tiny": cfg.tiny,
        "producer": f"simucap_train {__version__}, torch {torch.__version__}",
        "opset": OPSET,
        "exporter": exporter,
        "batch": "dynamic (dimension named 'batch')" if exporter == "legacy" else "fixed at 1",
        "fps": 60.0,
        "layout": L.manifest_section(),
        "evaluation_order": [n["name"] for n in nets],
        "nets": nets,
        "tsn": tsn_entry,
        "training": training or {},
    }
    with open(os.path.join(out_dir, "manifest.json"), "w", encoding="utf-8") as f:
        json.dump(manifest, f, indent=2)
    return manifest


def save_weights(model: SimuCap, tsn: Optional[TSN], cfg: Config, path: str):
    torch.save({"config": cfg.to_json(), "model": model.state_dict(), "tsn": None if tsn is None else tsn.state_dict()}, path)


def reexport(folder: str, out_dir: Optional[str] = None, exporter: str = "legacy") -> dict:
    """Re-exports a trained folder (its ``weights.pt`` and ``train_log.json``) into ``out_dir``
    (default: in place): every graph and ``manifest.json`` in the current export format, nothing
    retrained. For when the export format changes, not the weights."""
    from .card import _config_from_json  # the config as stored with the weights

    w = torch.load(os.path.join(folder, "weights.pt"), map_location="cpu", weights_only=False)
    cfg = _config_from_json(w["config"])
    model = SimuCap(cfg)
    model.load_state_dict(w["model"])
    tsn = None
    if w.get("tsn") is not None:
        tsn = TSN(cfg.tsn)
        tsn.load_state_dict(w["tsn"])
    training = {}
    log_path = os.path.join(folder, "train_log.json")
    if os.path.exists(log_path):
        with open(log_path, encoding="utf-8") as f:
            training = json.load(f)
    out_dir = out_dir or folder
    manifest = export_all(model, tsn, cfg, out_dir, training, exporter=exporter)
    if os.path.abspath(out_dir) != os.path.abspath(folder):
        save_weights(model, tsn, cfg, os.path.join(out_dir, "weights.pt"))
        with open(os.path.join(out_dir, "train_log.json"), "w", encoding="utf-8") as f:
            json.dump(training, f, indent=2)
    return manifest


def main(argv=None) -> int:
    """``python -m simucap_train.export FOLDER [--out DIR]``: :func:`reexport`."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m simucap_train.export", description=reexport.__doc__)
    p.add_argument("folder", help="a trained model folder (with weights.pt)")
    p.add_argument("--out", help="write here instead of in place")
    p.add_argument("--exporter", choices=EXPORTERS, default="legacy")
    a = p.parse_args(argv)
    m = reexport(a.folder, a.out, a.exporter)
    print(f"re-exported {a.folder} -> {a.out or a.folder}: {len(m['nets'])} networks{' + TSN' if m['tsn'] else ''}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
