"""ONNX export (opset 17, one self-contained file per graph) and ``manifest.json``.

ONNX Runtime is stateless, so every recurrent network is exported as a SINGLE-STEP graph with its
state explicit (STACK.md): inputs = the net's named inputs + ``h``, ``c`` (``[layers, batch,
hidden]``), outputs = its named outputs + ``h_out``, ``c_out``. The caller feeds ``h_out``/``c_out``
back as the next frame's ``h``/``c``. The learnable initialisation is a separate graph
``<net>_init.onnx`` (init inputs -> ``h``, ``c``), run once at the calibrated start; a net without one
starts from zeros (the manifest says which). Input subsets (a region's sensors) are selected inside
the graphs, so the runtime feeds whole named tensors. The TSN graph takes its window as input.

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
from .nets import TSN, TSN_FEATURES, SimuCap, count_parameters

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
        w = tsn.spec.window
        path = os.path.join(out_dir, "tsn.onnx")
        _export(tsn, [torch.zeros(1, w, TSN_FEATURES), torch.ones(1, w)], path, ["window", "valid"], ["root_vel"],
                {"window": {0: "batch"}, "valid": {0: "batch"}, "root_vel": {0: "batch"}}, exporter)
        tsn_entry = {
            "name": "tsn", "file": "tsn.onnx", "window": w, "parameters": count_parameters(tsn),
            "inputs": [
                {"name": "window", "shape": ["batch", w, TSN_FEATURES], "dtype": "float32",
                 "meaning": "frames t-W+1..t oldest first; per frame [v_old (3, m/s, world: (p(k)-p(k-1))*fps "
                            "of the physics trajectory), free acc of the 6 sensors / acc_scale (18, world)]; zeros before the start"},
                {"name": "valid", "shape": ["batch", w], "dtype": "float32",
                 "meaning": "1 for real frames, 0 for padding (only at the front, before the clip start)"},
            ],
            "outputs": [{"name": "root_vel", "shape": ["batch", 3], "dtype": "float32",
                         "meaning": "scale-corrected root velocity of frame t, m/s, world frame; integrate p(t) = p(t-1) + root_vel / fps"}],
            "spec": {"d_model": tsn.spec.d_model, "heads": tsn.spec.heads, "layers": tsn.spec.layers, "ff": tsn.spec.ff,
                     "positional_encoding": "ALiBi (relative)", "mask": "causal within the window, padding excluded; additive -1e9", "alibi_slopes": "2^(-8h/heads), h=1..heads"},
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
