"""Python reader and FK against Rust.

1. ``tests/data/fk_vectors.safetensors`` is written by the Rust test
   ``cargo test -p simucap-dataset --test roundtrip fk_vectors`` from the built-in performer (never
   from shared data): poses, offsets, and the joint positions / global rotations Rust's FK gives.
   Python FK must reproduce them to 1e-5.
2. A tiny dataset built by Rust from the performer (``cargo run -p simucap-dataset --example tiny``)
   into a temporary folder is read with ``simucap_train.dataset`` and checked for consistency
   (FK of the stored rotations = stored joint positions; sensor orientations = segment rotations).
   Skips with a message when cargo is not available; ``SIMUCAP_TINY_DATASET=DIR`` uses a folder
   that example already wrote instead.
3. If a full dataset exists (``SIMUCAP_DATASET`` env var), its first sequences are checked the same
   way; otherwise that test skips with a message.
"""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from safetensors.numpy import load_file

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(HERE, ".."))

from simucap_train import fk  # noqa: E402
from simucap_train.dataset import Dataset, DatasetError  # noqa: E402

VECTORS = os.path.join(HERE, "data", "fk_vectors.safetensors")


def quat_close(a, b, tol):
    # q and -q are the same rotation.
    d = np.abs(np.sum(a * b, axis=-1))
    return np.all(d > 1.0 - tol)


def test_fk_matches_rust_vectors():
    v = load_file(VECTORS)
    rot, pos = fk.forward_kinematics(v["local_rot"].astype(np.float64), v["root_pos"].astype(np.float64), v["offsets"].astype(np.float64))
    assert v["local_rot"].shape[0] >= 10
    err = np.max(np.abs(pos - v["joint_pos"]))
    assert err < 1e-5, f"max joint position error {err} m"
    assert quat_close(rot, v["global_rot"], 1e-6)
    # The vectors are not trivial: joints move away from the rest pose.
    assert np.std(v["joint_pos"][:, 20, 1]) > 0.05


def test_fk_float32_batch_shapes():
    v = load_file(VECTORS)
    lr = v["local_rot"][None]  # [1, T, 24, 4]
    rp = v["root_pos"][None]
    _, pos = fk.forward_kinematics(lr, rp, v["offsets"])
    assert pos.shape == (1,) + v["joint_pos"].shape
    assert np.max(np.abs(pos[0] - v["joint_pos"])) < 1e-5


def test_quaternion_helpers():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    vec = rng.normal(size=(50, 3))
    m = fk.quat_to_matrix(q)
    assert np.allclose(np.einsum("nij,nj->ni", m, vec), fk.quat_rotate(q, vec), atol=1e-12)
    # (a b) v = a (b v)
    a, b = q[:25], q[25:]
    assert np.allclose(fk.quat_rotate(fk.quat_mul(a, b), vec[:25]), fk.quat_rotate(a, fk.quat_rotate(b, vec[:25])), atol=1e-12)


def _check_sequence(ds, meta, tol):
    t = ds.load(meta)
    rot, pos = fk.forward_kinematics(t["local_rot"].astype(np.float64), t["root_pos"].astype(np.float64), t["offsets"].astype(np.float64))
    err = np.max(np.abs(pos - t["joint_pos"]))
    assert err < tol, f"{meta['file']}: FK error {err} m"
    seg = rot[:, list(fk.SENSOR_SEGMENTS), :]
    assert quat_close(seg, t["imu_ori"], 1e-5), f"{meta['file']}: sensor orientation != segment rotation"
    # Velocity: central difference.
    v = (t["joint_pos"][2:] - t["joint_pos"][:-2]) * (ds.fps / 2.0)
    assert np.max(np.abs(v - t["joint_vel"][1:-1])) < 1e-3
    assert set(np.unique(t["contact"])) <= {0.0, 1.0}
    assert set(np.unique(t["imu_valid_noisy"])) <= {0.0, 1.0}


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    prebuilt = os.environ.get("SIMUCAP_TINY_DATASET")
    if prebuilt:
        return Dataset(prebuilt)
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.skip("cargo not found: cannot build the tiny performer dataset")
    out = tmp_path_factory.mktemp("tiny")
    r = subprocess.run(
        [cargo, "run", "-q", "-p", "simucap-dataset", "--example", "tiny", "--", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=900,
    )
    if r.returncode != 0:
        pytest.fail(f"building the tiny dataset failed:\n{r.stderr[-3000:]}")
    return Dataset(str(out))


def test_tiny_dataset_reads_and_agrees(tiny_dataset):
    ds = tiny_dataset
    assert ds.fps == 60.0
    assert ds.sensor_order == list(fk.SENSOR_NAMES)
    assert ds.joint_names == list(fk.JOINT_NAMES)
    assert ds.parents == fk.PARENTS
    assert len(ds) == 3
    assert abs(ds.minutes() - (12 + 8 + 6) / 60.0) < 1e-9
    for meta in ds.sequences():
        assert meta["licence_class"] == "permissive"
        _check_sequence(ds, meta, 1e-5)
    assert ds.sequences(licence="permissive") == ds.sequences()


def test_bad_folder_is_a_clear_error(tmp_path):
    with pytest.raises(DatasetError, match="not found"):
        Dataset(str(tmp_path))
    (tmp_path / "index.json").write_text('{"format": "x", "version": 1}')
    with pytest.raises(DatasetError, match="format"):
        Dataset(str(tmp_path))


def test_full_dataset_if_present():
    root = os.environ.get("SIMUCAP_DATASET")
    if not root or not os.path.exists(os.path.join(root, "index.json")):
        pytest.skip("SIMUCAP_DATASET not set to a built dataset (simucap dataset build --out DIR); skipping")
    ds = Dataset(root)
    metas = ds.sequences()
    assert metas, "empty dataset"
    for meta in metas[:: max(1, len(metas) // 20)]:
        _check_sequence(ds, meta, 1e-4)
    nc = [m for m in metas if m["source"] == "bandai_namco"]
    assert all(m["licence_class"] == "non-commercial" for m in nc)
