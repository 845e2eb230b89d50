"""End to end: ``python -m simucap_train`` on a synthetic dataset in tiny mode: trains, exports,
writes the manifest and golden vectors; ONNX Runtime reproduces the golden vectors from their raw
sensor frames; training is reproducible; bad input is a clear error; DDP via torchrun runs."""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch
from safetensors.numpy import load_file

import synth
from simucap_train import layout as L
from simucap_train.cli import main
from simucap_train.config import get_config
from simucap_train.runtime import OnnxPipeline

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return synth.write_dataset(str(tmp_path_factory.mktemp("ds")))


def run(args):
    return main(args + ["--threads", "1"])


def test_tiny_full_trains_exports_and_golden_matches_onnx(dataset, tmp_path):
    out, gold = str(tmp_path / "models"), str(tmp_path / "golden")
    assert run(["--data", dataset, "--out", out, "--config", "full", "--tiny", "--tsn-source", "proxy", "--golden", gold, "--golden-frames", "320"]) == 0
    d = os.path.join(out, "full_tiny")
    with open(os.path.join(d, "manifest.json")) as f:
        m = json.load(f)
    assert m["config"] == "full" and m["tiny"] is True
    assert m["evaluation_order"] == ["gfe", "vrn", "region_upper", "region_torso", "region_lower", "prn", "cfn", "ven"]
    assert m["tsn"]["file"] == "tsn.onnx"
    hist = m["training"]["nets"]["epochs"]
    assert len(hist) == 2 and all(np.isfinite(e["val_loss"]) for e in hist)
    assert hist[-1]["train_loss"] < hist[0]["train_loss"] * 1.5
    assert m["training"]["tsn"]["trajectory"].startswith("kinematic proxy")
    with open(os.path.join(gold, "golden.json")) as f:
        g = json.load(f)
    assert len(g["files"]) == 1  # one test sequence in the synthetic set
    v = load_file(os.path.join(gold, g["files"][0]["file"]))
    assert v["x"].shape == (320, 72)
    # The normalisation from the raw frames reproduces the stored input.
    np.testing.assert_allclose(L.normalize_imu(v["imu_ori"], v["imu_acc"]), v["x"], atol=1e-6)
    pipe = OnnxPipeline(d)
    pipe.start(v["init_pose"], v["init_vel"])
    worst = 0.0
    for t in range(320):
        o = pipe.step(v["x"][t])
        for k, val in o.items():
            worst = max(worst, float(np.max(np.abs(val - v[k][t]))))
    assert worst <= 1e-5, worst
    # The exported TSN, one frame at a time with its key/value cache, reproduces the golden outputs
    # (torch over the whole clip) well past several windows.
    pipe.tsn_reset()
    e = max(float(np.max(np.abs(pipe.tsn_step(v["tsn_feats"][t]) - v["root_vel"][t]))) for t in range(320))
    assert e <= 1e-5, e
    assert 320 > 4 * m["tsn"]["window"]


def test_training_is_reproducible(dataset, tmp_path):
    for k in ("a", "b"):
        assert run(["--data", dataset, "--out", str(tmp_path / k), "--config", "old", "--tiny", "--seed", "3"]) == 0
    wa = torch.load(str(tmp_path / "a" / "old_tiny" / "weights.pt"))["model"]
    wb = torch.load(str(tmp_path / "b" / "old_tiny" / "weights.pt"))["model"]
    assert wa.keys() == wb.keys()
    for key in wa:
        assert torch.equal(wa[key], wb[key]), key


def test_bad_dataset_is_a_clear_error(tmp_path, capsys):
    assert run(["--data", str(tmp_path), "--out", str(tmp_path / "m"), "--config", "old", "--tiny"]) == 2
    assert "index.json: not found" in capsys.readouterr().err


def test_tiny_on_performer_dataset_if_present(tmp_path):
    root = os.environ.get("SIMUCAP_TINY_DATASET")
    if not root:
        pytest.skip("SIMUCAP_TINY_DATASET not set (cargo run -p simucap-dataset --example tiny -- DIR); skipping")
    assert run(["--data", root, "--out", str(tmp_path), "--config", "kinematic", "--tiny"]) == 0


@pytest.mark.skipif(shutil.which("torchrun") is None and not os.path.exists(os.path.join(os.path.dirname(sys.executable), "torchrun")),
                    reason="torchrun not found")
def test_torchrun_ddp_two_processes(dataset, tmp_path):
    torchrun = shutil.which("torchrun") or os.path.join(os.path.dirname(sys.executable), "torchrun")
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT)
    r = subprocess.run(
        [torchrun, "--standalone", "--nproc_per_node", "2", "-m", "simucap_train", "--data", dataset,
         "--out", str(tmp_path), "--config", "old", "--tiny", "--threads", "1"],
        capture_output=True, text=True, timeout=300, env=env, cwd=ROOT,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    assert "2 process(es)" in r.stdout
    with open(tmp_path / "old_tiny" / "manifest.json") as f:
        assert json.load(f)["training"]["world_size"] == 2


def _write_physics(dataset, scale, folder="physics"):
    """Physics files as `simucap dataset physics` writes them (FORMAT.md), here a scaled true
    root velocity so that the test knows what the TSN should learn."""
    from safetensors.numpy import save_file

    from simucap_train.dataset import Dataset

    ds = Dataset(dataset)
    os.makedirs(os.path.join(dataset, folder), exist_ok=True)
    entries = []
    for k, m in enumerate(ds.sequences()):
        # The first sequence is marked as diverged: it must be left out, not break training.
        entries.append({"file": os.path.basename(m["file"]), "health": {"state_resets": int(k == 0)},
                        "metrics": {"rms_vel_error": 0.1}})
        t = ds.load(m)
        v = (t["joint_vel"][:, 0] * scale).astype(np.float32)
        save_file({"root_vel_physics": v, "root_pos_physics": np.cumsum(v, 0) / 60.0,
                   "scale": np.array([scale], np.float32)},
                  os.path.join(dataset, folder, os.path.basename(m["file"])))
    with open(os.path.join(dataset, folder, "index.json"), "w") as f:
        json.dump({"format": "simucap-dataset-physics", "version": 1, "sequences": entries}, f)


def test_tsn_trains_on_physics_trajectories_and_missing_ones_are_a_clear_error(tmp_path, capsys):
    ds = synth.write_dataset(str(tmp_path / "ds"))
    assert run(["--data", ds, "--out", str(tmp_path / "m"), "--config", "old_tsn", "--tiny"]) == 2
    assert "simucap dataset physics" in capsys.readouterr().err
    _write_physics(ds, 1.25)
    assert run(["--data", ds, "--out", str(tmp_path / "m"), "--config", "old_tsn", "--tiny"]) == 0
    with open(os.path.join(tmp_path, "m", "old_tsn_tiny", "train_log.json")) as f:
        log = json.load(f)
    assert log["tsn"]["trajectory"].startswith("physics")
    # Reusing the trained parts: same networks and TSN, nothing retrained, identical weights.
    src = str(tmp_path / "m" / "old_tsn_tiny")
    assert run(["--data", ds, "--out", str(tmp_path / "n"), "--config", "old_tsn", "--tiny", "--nets-from", src, "--tsn-from", src]) == 0
    a = torch.load(os.path.join(src, "weights.pt"), weights_only=False)
    b = torch.load(os.path.join(tmp_path, "n", "old_tsn_tiny", "weights.pt"), weights_only=False)
    for k in a["model"]:
        assert torch.equal(a["model"][k], b["model"][k])
    for k in a["tsn"]:
        assert torch.equal(a["tsn"][k], b["tsn"][k])
    # A configuration whose networks differ cannot take them.
    assert run(["--data", ds, "--out", str(tmp_path / "o"), "--config", "full", "--tiny", "--nets-from", src]) == 2
    # Fine-tuning on another physics folder (`simucap dataset physics --models ... --config old`):
    # a missing folder is a clear error; --tsn-init starts from the given TSN (with a vanishing
    # learning rate the result stays at it), and the log names both.
    capsys.readouterr()
    tune = ["--data", ds, "--out", str(tmp_path / "p"), "--config", "old_tsn", "--tiny", "--nets-from", src,
            "--tsn-init", src, "--tsn-physics", "physics-old", "--epochs", "1", "--max-batches", "1", "--lr", "1e-12"]
    assert run(tune) == 2
    assert "physics-old" in capsys.readouterr().err
    _write_physics(ds, 0.8, "physics-old")
    assert run(tune) == 0
    c = torch.load(os.path.join(tmp_path, "p", "old_tsn_tiny", "weights.pt"), weights_only=False)
    for k in a["tsn"]:
        assert torch.allclose(a["tsn"][k], c["tsn"][k], atol=1e-6), k
    with open(os.path.join(tmp_path, "p", "old_tsn_tiny", "train_log.json")) as f:
        t = json.load(f)["tsn"]
    assert t["physics_folder"] == "physics-old" and t["initialised_from"] == os.path.abspath(src)
    assert t["clip_length"] == 3 * get_config("old_tsn", tiny=True).tsn.window


def test_time_budget_stops_training(dataset, tmp_path):
    assert run(["--data", dataset, "--out", str(tmp_path), "--config", "old", "--tiny", "--epochs", "50",
                "--budget-minutes", "0.0001"]) == 0
    with open(os.path.join(tmp_path, "old_tiny", "train_log.json")) as f:
        log = json.load(f)
    assert log["nets"]["stopped_by"] == "budget" and len(log["nets"]["epochs"]) == 1
