"""A small synthetic dataset in the dataset export's format, for tests (no shared data, no cargo):
random smooth joint rotations -> forward kinematics (``simucap_train.fk``) -> synthetic sensors.

Skeleton offsets come from ``tests/data/fk_vectors.safetensors`` (written by the Rust body crate's
built-in performer). Per joint, the rotation vector is a sum of two sinusoids (0.2-1.5 Hz,
amplitude up to 0.35 rad, the root turning slowly); the root walks a smooth path. IMU orientation =
the sensor segment's global rotation; free acceleration = central second difference of the segment
joint's position; the noisy copy adds Gaussian noise; contact = foot speed below 0.5 m/s and foot
height below 0.15 m above the clip's lowest foot.
"""
from __future__ import annotations

import json
import os

import numpy as np
from safetensors.numpy import load_file, save_file

from simucap_train import fk

HERE = os.path.dirname(os.path.abspath(__file__))
FPS = 60.0


def rotvec_to_quat(v):
    ang = np.linalg.norm(v, axis=-1, keepdims=True)
    axis = v / np.maximum(ang, 1e-12)
    return np.concatenate([axis * np.sin(ang / 2), np.cos(ang / 2)], axis=-1)


def sequence(rng, frames: int, offsets: np.ndarray) -> dict:
    t = np.arange(frames) / FPS
    nj = 24
    freq = rng.uniform(0.2, 1.5, size=(2, nj, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(2, nj, 3))
    amp = rng.uniform(0.0, 0.35, size=(2, nj, 3))
    rv = np.sum(amp[:, None] * np.sin(2 * np.pi * freq[:, None] * t[None, :, None, None] + phase[:, None]), axis=0)
    rv[:, 0] *= 0.3
    rv[:, 0, 1] += 0.4 * t * rng.uniform(-1, 1)  # slow turn
    local = rotvec_to_quat(rv)
    root = np.stack([0.6 * np.sin(0.3 * t + rng.uniform(0, 6)), 0.95 + 0.03 * np.sin(2 * np.pi * 1.7 * t), 0.5 * t], -1)
    grot, pos = fk.forward_kinematics(local, root, offsets)
    vel = np.gradient(pos, 1.0 / FPS, axis=0)
    seg = list(fk.SENSOR_SEGMENTS)
    acc = np.zeros_like(pos[:, seg])
    acc[1:-1] = (pos[2:, seg] - 2 * pos[1:-1, seg] + pos[:-2, seg]) * FPS**2
    acc[0], acc[-1] = acc[1], acc[-2]
    ori = grot[:, seg]
    noisy_acc = acc + rng.normal(scale=0.2, size=acc.shape)
    dq = rotvec_to_quat(rng.normal(scale=0.01, size=ori.shape[:-1] + (3,)))
    noisy_ori = fk.quat_mul(ori, dq)
    feet = pos[:, [10, 11]]
    speed = np.linalg.norm(vel[:, [10, 11]], axis=-1)
    contact = ((speed < 0.5) & (feet[..., 1] < feet[..., 1].min() + 0.15)).astype(np.float64)
    out = {
        "local_rot": local, "root_pos": root, "joint_pos": pos, "joint_vel": vel, "imu_ori": ori, "imu_acc": acc,
        "imu_ori_noisy": noisy_ori, "imu_acc_noisy": noisy_acc, "imu_valid_noisy": np.ones((frames, 6)),
        "contact": contact, "offsets": offsets,
    }
    return {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in out.items()}


def write_dataset(root: str, seed: int = 0, splits=("train", "train", "train", "train", "validation", "test"), frames: int = 400) -> str:
    os.makedirs(root, exist_ok=True)
    offsets = load_file(os.path.join(HERE, "data", "fk_vectors.safetensors"))["offsets"].astype(np.float64)
    rng = np.random.default_rng(seed)
    seqs = []
    for k, split in enumerate(splits):
        name = f"synth_{k:03d}.safetensors"
        save_file(sequence(rng, frames, offsets), os.path.join(root, name))
        seqs.append({"file": name, "split": split, "source": "synthetic", "licence": "MIT", "licence_class": "permissive",
                     "activity": "random", "subject_height": 1.75, "frames": frames, "origin": f"tests/synth.py seed {seed} #{k}",
                     "noise_seed": seed})
    index = {
        "format": "simucap-dataset", "version": 1, "fps": FPS, "quaternion_order": "xyzw",
        "quaternion_convention": "Hamilton, active", "units": "SI", "world": "y-up",
        "sensor_order": list(fk.SENSOR_NAMES), "sensor_segments": list(fk.SENSOR_SEGMENTS),
        "joint_names": list(fk.JOINT_NAMES), "parents": list(fk.PARENTS), "tensors": [], "build": {"generator": "tests/synth.py"},
        "sequences": seqs,
    }
    with open(os.path.join(root, "index.json"), "w") as f:
        json.dump(index, f)
    return root
