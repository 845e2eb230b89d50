"""torch vs ONNX Runtime: every exported graph, run step by step with its state fed back over 320
frames (the way the Rust runtime runs them), against torch's whole-sequence forward pass.
max |delta| <= 1e-5 on every output. Tiny configurations, and the full-size ``full`` configuration
(paper sizes; random weights: parity does not need training)."""
import json
import os

import numpy as np
import pytest
import torch

import synth
from simucap_train import layout as L
from simucap_train.config import CONFIGS, get_config
from simucap_train.data import tsn_features
from simucap_train.export import export_all
from simucap_train.nets import TSN, SimuCap
from simucap_train.runtime import OnnxPipeline

FRAMES = 320
TOL = 1e-5


@pytest.fixture(scope="module")
def sequence():
    from safetensors.numpy import load_file

    offsets = load_file(os.path.join(synth.HERE, "data", "fk_vectors.safetensors"))["offsets"].astype(np.float64)
    s = synth.sequence(np.random.default_rng(7), FRAMES, offsets)
    x = L.normalize_imu(s["imu_ori_noisy"], s["imu_acc_noisy"])
    g = np.random.default_rng(8)
    return x, g.normal(size=L.POSE_DIM).astype(np.float32) * 0.5, g.normal(size=L.VEL_DIM).astype(np.float32) * 0.5, s


def check(cfg, tmp_path, sequence, tsn_frames=FRAMES, exporter="legacy"):
    torch.manual_seed(1)
    model = SimuCap(cfg).eval()
    tsn = TSN(cfg.tsn).eval() if cfg.tsn else None
    out_dir = str(tmp_path / cfg.name)
    manifest = export_all(model, tsn, cfg, out_dir, exporter=exporter)
    x, p0, v0 = sequence[:3]
    with torch.no_grad():
        ref, _ = model(torch.from_numpy(x)[None], torch.from_numpy(p0)[None], torch.from_numpy(v0)[None])
    pipe = OnnxPipeline(out_dir)
    pipe.start(p0, v0)
    worst = {}
    for t in range(FRAMES):
        out = pipe.step(x[t])
        for k, v in out.items():
            worst[k] = max(worst.get(k, 0.0), float(np.max(np.abs(v - ref[k][0, t].numpy()))))
    assert set(worst) == set(ref), (sorted(worst), sorted(ref))
    for k, e in worst.items():
        assert e <= TOL, f"{cfg.name}: {k}: max |torch - onnx| = {e}"
    if tsn is not None:
        s = sequence[3]
        feats = tsn_features(s["joint_vel"][:, 0] * 1.1, s["imu_acc"])
        feats = feats[:tsn_frames].astype(np.float32)
        with torch.no_grad():  # torch over the whole clip vs the exported one-frame graph with its cache
            seq = tsn(torch.from_numpy(feats[None]), torch.ones(1, len(feats)), all_tokens=True)[0].numpy()
        pipe.tsn_reset()
        e = max(float(np.max(np.abs(pipe.tsn_step(feats[t]) - seq[t]))) for t in range(tsn_frames))
        assert e <= TOL, f"tsn: max |torch - onnx| = {e}"
        worst["root_vel"] = e
    # Every file the manifest names exists and is one self-contained file.
    files = [n["file"] for n in manifest["nets"]] + [n["init"]["file"] for n in manifest["nets"] if "file" in n.get("init", {})]
    for f in files:
        assert os.path.getsize(os.path.join(out_dir, f)) > 0
    assert not [f for f in os.listdir(out_dir) if f.endswith(".data")], "external data files were written"
    return worst, manifest


@pytest.mark.parametrize("name", CONFIGS)
def test_tiny_parity(name, tmp_path, sequence):
    worst, manifest = check(get_config(name, tiny=True), tmp_path, sequence)
    print(name, {k: f"{v:.1e}" for k, v in worst.items()})
    with open(os.path.join(tmp_path, name, "manifest.json")) as f:
        assert json.load(f) == json.loads(json.dumps(manifest))


def test_full_size_parity(tmp_path, sequence):
    worst, manifest = check(get_config("full"), tmp_path, sequence, tsn_frames=100)
    print("full-size", {k: f"{v:.1e}" for k, v in worst.items()})
    vrn = next(n for n in manifest["nets"] if n["name"] == "vrn")
    assert vrn["state"]["shape"] == [2, "batch", 256]
    assert [i["name"] for i in vrn["init"]["inputs"]] == ["init_pose", "init_vel"]
    assert manifest["layout"]["input"]["acc_scale"] == L.ACC_SCALE
    assert manifest["layout"]["sensor_order"] == list(L.SENSOR_NAMES)
    assert manifest["opset"] == 17 and manifest["version"] == 1


def test_dynamo_exporter_parity(tmp_path, sequence):
    pytest.importorskip("onnxscript")
    worst, manifest = check(get_config("old_tsn", tiny=True), tmp_path, sequence, tsn_frames=60, exporter="dynamo")
    print("dynamo", {k: f"{v:.1e}" for k, v in worst.items()})
    assert manifest["exporter"] == "dynamo"
