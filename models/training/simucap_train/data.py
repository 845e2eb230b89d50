"""Training samples from the dataset export (``crates/dataset/FORMAT.md``, read with
:mod:`simucap_train.dataset`): windows of frames with their network inputs, init-net inputs and
targets, with augmentation.

Per window (``Sampler.window``):

1. temporal scaling (augmentation): the window plays the clip ``s`` times faster, ``s ~ U(0.8, 1.2)``:
   frames are read at times ``start + k s``; rotations by normalised linear interpolation (nlerp,
   after aligning hemispheres), positions-like values linearly; velocities are multiplied by ``s``
   and accelerations by ``s^2`` (chain rule); contact labels from the nearest frame.
2. IMU variant: the dataset's clean or noisy copy (p = 0.5; the noisy one has the dataset's noise
   model, including dropouts that hold the last sample).
3. mounting error (augmentation): one random rotation per sensor and window, angle ~ N(0, 5 deg)
   about a random axis, right-multiplied onto the sensor orientation (sensor-to-bone error).
4. sensor noise (augmentation): Gaussian, 0.1 m/s^2 on the accelerations and 0.5 deg on the
   orientations per frame (on top of the noisy copy's own noise).
5. network input: :func:`simucap_train.layout.normalize_imu` (the one normalisation).
6. targets from the ground-truth global rotations and joint velocities
   (:func:`simucap_train.layout.pose_r6d`, :func:`~simucap_train.layout.root_frame_velocities`);
   init-net inputs are the targets at the window's first frame (the calibrated pose at run time).

The dataset's ``joint_vel`` is a central difference of the joint positions; the paper's eq. 2 writes
a backward difference. Central is used (it is what the dataset stores, and half a frame less lag).

TSN samples (:class:`TsnSampler`, windows of the TSN's length, every frame a target): the TSN
corrects the physics stage's trajectory. Its input trajectory ("old" root velocity) is, with
``--tsn-source physics`` (the default), what OUR physics optimiser (crates/physics, run by
``simucap dataset physics``) produced for the sequence when driven by perturbed ground truth (GT
rotations with noise, GT joint velocities times a per-sequence scale U(0.7, 1.3) plus noise, GT
contacts with flips; crates/dataset/FORMAT.md) — a stand-in for the networks' errors, since the
TSN is trained separately from the networks. With ``--tsn-source proxy`` (tests, no physics files)
it is a KINEMATIC PROXY: the true root velocity times a random per-clip scale ``U(0.7, 1.3)`` plus
a constant bias ``N(0, 0.05) m/s`` and white noise 0.02 m/s. Features are world-frame (y-up); every
clip gets a random rotation about the vertical axis so that the net does not learn a heading.
"""
from __future__ import annotations

import math
import os
from typing import Dict, List, Tuple

import numpy as np

from . import fk
from . import layout as L
from .dataset import Dataset, DatasetError

ACC_NOISE = 0.1  # m/s^2
ORI_NOISE_DEG = 0.5
MOUNT_DEG = 5.0
TIME_SCALE = (0.8, 1.2)


def _normalise_q(q):
    return q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-12)


def random_rotations(rng: np.random.Generator, shape, sigma_deg: float) -> np.ndarray:
    """Quaternions (x, y, z, w) of random axes with angles ~ N(0, sigma)."""
    axis = rng.normal(size=tuple(shape) + (3,))
    axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
    ang = rng.normal(scale=math.radians(sigma_deg), size=tuple(shape) + (1,))
    return np.concatenate([axis * np.sin(ang / 2), np.cos(ang / 2)], axis=-1)


def yaw_quat(angle: float) -> np.ndarray:
    return np.array([0.0, math.sin(angle / 2), 0.0, math.cos(angle / 2)])


class Clip:
    """One sequence, with global rotations precomputed (float32)."""

    def __init__(self, t: Dict[str, np.ndarray], meta: dict):
        self.meta = meta
        grot, _ = fk.forward_kinematics(t["local_rot"].astype(np.float64), t["root_pos"].astype(np.float64), t["offsets"].astype(np.float64))
        self.grot = grot.astype(np.float32)
        self.jvel = t["joint_vel"]
        self.ori = {"clean": t["imu_ori"], "noisy": t["imu_ori_noisy"]}
        self.acc = {"clean": t["imu_acc"], "noisy": t["imu_acc_noisy"]}
        self.contact = t["contact"]
        self.frames = int(t["local_rot"].shape[0])
        #: Root velocity (world, m/s) of our physics optimiser driven by perturbed ground truth
        #: (``simucap dataset physics``), when attached: the TSN's input trajectory.
        self.v_phys = None


def load_clips(ds: Dataset, metas: List[dict]) -> List[Clip]:
    return [Clip(ds.load(m), m) for m in metas]


def physics_file(ds: Dataset, meta: dict, folder: str = "physics") -> str:
    """Where ``simucap dataset physics`` wrote a sequence's physics trajectory (``folder``:
    ``physics`` for the perturbed-ground-truth driver, ``physics-<config>`` for ``--models``)."""
    return os.path.join(ds.root, folder, os.path.basename(meta["file"]))


#: Sequences whose physics run diverged are left out of the TSN's samples: any state reset of
#: the optimiser, or an RMS root-velocity error against ground truth above this (m/s).
PHYSICS_MAX_RMS_VEL_ERROR = 2.0


def attach_physics(ds: Dataset, clips: List[Clip], folder: str = "physics") -> List[Clip]:
    """Reads every clip's physics root velocity (``DATA/<folder>/``, crates/dataset/FORMAT.md) and
    returns the clips usable for the TSN: those whose physics run did not diverge (index.json's
    per-sequence health and metrics; see :data:`PHYSICS_MAX_RMS_VEL_ERROR`)."""
    import json

    from safetensors.numpy import load_file

    index_path = os.path.join(ds.root, folder, "index.json")
    if not os.path.exists(index_path):
        raise DatasetError(f"{index_path}: no physics trajectories; run `simucap dataset physics --data {ds.root}` first "
                           "(or train the TSN with --tsn-source proxy)")
    with open(index_path, encoding="utf-8") as f:
        index = json.load(f)
    if index.get("format") != "simucap-dataset-physics":
        raise DatasetError(f"{index_path}: not a simucap physics index (format {index.get('format')!r})")
    entries = {e["file"]: e for e in index.get("sequences", [])}
    usable = []
    for clip in clips:
        name = os.path.basename(clip.meta["file"])
        path = physics_file(ds, clip.meta, folder)
        if name not in entries or not os.path.exists(path):
            raise DatasetError(f"{path}: no physics trajectory; run `simucap dataset physics --data {ds.root}` first "
                               "(or train the TSN with --tsn-source proxy)")
        t = load_file(path)
        v = t.get("root_vel_physics")
        if v is None or v.shape != (clip.frames, 3):
            raise DatasetError(f"{path}: expected root_vel_physics [{clip.frames}, 3], found "
                               f"{None if v is None else list(v.shape)}")
        if not np.all(np.isfinite(v)):
            raise DatasetError(f"{path}: non-finite physics velocities")
        clip.v_phys = v.astype(np.float32)
        e = entries[name]
        resets = (e.get("health") or {}).get("state_resets", 0)
        err = (e.get("metrics") or {}).get("rms_vel_error", 0.0)
        if resets == 0 and (err is None or err <= PHYSICS_MAX_RMS_VEL_ERROR):
            usable.append(clip)
    return usable


def _interp(a: np.ndarray, i0, i1, f, quat=False):
    a0, a1 = a[i0], a[i1]
    fs = f.reshape((-1,) + (1,) * (a.ndim - 1))
    if quat:
        sign = np.where(np.sum(a0 * a1, axis=-1, keepdims=True) < 0, -1.0, 1.0)
        return _normalise_q((1 - fs) * a0 + fs * sign * a1)
    return (1 - fs) * a0 + fs * a1


def frames_at(clip: Clip, times: np.ndarray, variant: str, speed: float) -> Dict[str, np.ndarray]:
    """Everything needed at (fractional) frame times; ``speed`` scales velocities and accelerations."""
    i0 = np.clip(np.floor(times).astype(np.int64), 0, clip.frames - 1)
    i1 = np.minimum(i0 + 1, clip.frames - 1)
    f = times - i0
    near = np.where(f < 0.5, i0, i1)
    if np.all(f == 0):
        return {
            "grot": clip.grot[i0].astype(np.float64), "jvel": clip.jvel[i0].astype(np.float64) * speed,
            "ori": clip.ori[variant][i0].astype(np.float64), "acc": clip.acc[variant][i0].astype(np.float64) * speed**2,
            "contact": clip.contact[near],
        }
    return {
        "grot": _interp(clip.grot, i0, i1, f, quat=True),
        "jvel": _interp(clip.jvel, i0, i1, f) * speed,
        "ori": _interp(clip.ori[variant], i0, i1, f, quat=True),
        "acc": _interp(clip.acc[variant], i0, i1, f) * speed**2,
        "contact": clip.contact[near],
    }


def targets_and_inputs(fr: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
    """Network input, init inputs and every target of a window (module docs, steps 5-6)."""
    x = L.normalize_imu(fr["ori"], fr["acc"])
    pose = L.pose_r6d(fr["grot"])
    site, joint, rel = L.root_frame_velocities(fr["grot"], fr["jvel"])
    out = {"x": x, "pose": pose, "vel": site, "jvel": joint, "contact": fr["contact"].astype(np.float32)}
    for region, r in L.REGIONS.items():
        out[f"rot_{region}"] = pose[:, L.pose_indices(r["joints"])]
        out[f"lvel_{region}"] = rel[:, list(r["joints"]), :].reshape(len(x), -1)
    out["init_pose"] = pose[0]
    out["init_vel"] = site[0]
    return out


def tsn_features(v_old: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """TSN per-frame features ``[..., 21]``: old root velocity (m/s, world) and the six global free
    accelerations / ACC_SCALE (world), in that order."""
    lead = v_old.shape[:-1]
    return np.concatenate([v_old, (acc / L.ACC_SCALE).reshape(lead + (18,))], axis=-1).astype(np.float32)


class Sampler:
    """Random training windows (augmented) and fixed validation windows."""

    def __init__(self, clips: List[Clip], window: int, seed: int, augment: bool = True):
        if not clips:
            raise ValueError("no sequences to sample from")
        self.clips = clips
        self.window = window
        self.rng = np.random.default_rng(seed)
        self.augment = augment
        lengths = np.array([c.frames for c in clips], dtype=np.float64)
        self.p = lengths / lengths.sum()
        self.total_frames = int(lengths.sum())

    def windows_per_epoch(self) -> int:
        return max(1, self.total_frames // self.window)

    def sample(self) -> Dict[str, np.ndarray]:
        rng = self.rng
        clip = self.clips[rng.choice(len(self.clips), p=self.p)]
        speed = rng.uniform(*TIME_SCALE) if self.augment else 1.0
        span = (self.window - 1) * speed
        if span <= clip.frames - 1:
            start = rng.uniform(0, clip.frames - 1 - span)
            start = math.floor(start) if speed == 1.0 else start
            n = self.window
        else:
            start, n = 0.0, int((clip.frames - 1) // speed) + 1
        times = start + np.arange(n) * speed
        variant = ("clean", "noisy")[rng.integers(2)] if self.augment else "noisy"
        fr = frames_at(clip, times, variant, speed)
        if self.augment:
            mount = random_rotations(rng, (L.NUM_SENSORS,), MOUNT_DEG)
            fr["ori"] = fk.quat_mul(fr["ori"], mount[None])
            fr["ori"] = fk.quat_mul(fr["ori"], random_rotations(rng, fr["ori"].shape[:-1], ORI_NOISE_DEG))
            fr["acc"] = fr["acc"] + rng.normal(scale=ACC_NOISE, size=fr["acc"].shape)
        return targets_and_inputs(fr)

    def batch(self, size: int) -> Dict[str, np.ndarray]:
        return collate([self.sample() for _ in range(size)], self.window)


def fixed_windows(clips: List[Clip], window: int) -> List[Dict[str, np.ndarray]]:
    """Non-overlapping windows covering every clip (noisy IMU copy, no augmentation): validation."""
    out = []
    for clip in clips:
        for start in range(0, clip.frames, window):
            n = min(window, clip.frames - start)
            if n < 2:
                continue
            out.append(targets_and_inputs(frames_at(clip, np.arange(start, start + n, dtype=np.float64), "noisy", 1.0)))
    return out


def collate(samples: List[Dict[str, np.ndarray]], window: int) -> Dict[str, np.ndarray]:
    """Stack windows, zero-padding short ones; ``mask [B, T]`` marks real frames."""
    t = max(len(s["x"]) for s in samples)
    out: Dict[str, np.ndarray] = {}
    for key in samples[0]:
        if key.startswith("init_"):
            out[key] = np.stack([s[key] for s in samples])
            continue
        arr = np.zeros((len(samples), t) + samples[0][key].shape[1:], dtype=np.float32)
        for i, s in enumerate(samples):
            arr[i, : len(s[key])] = s[key]
        out[key] = arr
    mask = np.zeros((len(samples), t), dtype=np.float32)
    for i, s in enumerate(samples):
        mask[i, : len(s["x"])] = 1.0
    out["mask"] = mask
    return out


class TsnSampler:
    """Clips of TSN features (kinematic proxy trajectory, module docs) and root-velocity targets."""

    def __init__(self, clips: List[Clip], length: int, seed: int, augment: bool = True):
        self.clips = clips
        self.length = length
        self.rng = np.random.default_rng(seed)
        self.augment = augment
        lengths = np.array([c.frames for c in clips], dtype=np.float64)
        self.p = lengths / lengths.sum()
        self.total_frames = int(lengths.sum())

    def clip_sample(self, clip: Clip, start: int, n: int, rng: np.random.Generator, variant: str):
        sl = slice(start, start + n)
        v_true = clip.jvel[sl, 0].astype(np.float64)
        acc = clip.acc[variant][sl].astype(np.float64)
        if clip.v_phys is not None:
            # The physics optimiser's trajectory (its input was perturbed ground truth, FORMAT.md).
            v_old = clip.v_phys[sl].astype(np.float64)
        else:
            scale = rng.uniform(0.7, 1.3)
            bias = rng.normal(scale=0.05, size=3)
            v_old = scale * v_true + bias + rng.normal(scale=0.02, size=v_true.shape)
        yaw = fk.quat_to_matrix(yaw_quat(rng.uniform(-math.pi, math.pi)))
        rot = lambda v: np.einsum("ij,...j->...i", yaw, v)  # noqa: E731
        return {"feats": tsn_features(rot(v_old), rot(acc)), "target": rot(v_true).astype(np.float32)}

    def batch(self, size: int) -> Dict[str, np.ndarray]:
        samples = []
        for _ in range(size):
            clip = self.clips[self.rng.choice(len(self.clips), p=self.p)]
            n = min(self.length, clip.frames)
            start = int(self.rng.integers(0, clip.frames - n + 1))
            variant = ("clean", "noisy")[self.rng.integers(2)]
            samples.append(self.clip_sample(clip, start, n, self.rng, variant))
        return _collate_tsn(samples)

    def fixed(self, seed: int) -> List[Dict[str, np.ndarray]]:
        rng = np.random.default_rng(seed)
        out = []
        for clip in self.clips:
            for start in range(0, clip.frames, self.length):
                n = min(self.length, clip.frames - start)
                if n >= 2:
                    out.append(_collate_tsn([self.clip_sample(clip, start, n, rng, "noisy")]))
        return out


def _collate_tsn(samples) -> Dict[str, np.ndarray]:
    t = max(len(s["feats"]) for s in samples)
    feats = np.zeros((len(samples), t, samples[0]["feats"].shape[-1]), dtype=np.float32)
    target = np.zeros((len(samples), t, 3), dtype=np.float32)
    mask = np.zeros((len(samples), t), dtype=np.float32)
    for i, s in enumerate(samples):
        n = len(s["feats"])
        feats[i, :n], target[i, :n], mask[i, :n] = s["feats"], s["target"], 1.0
    return {"feats": feats, "target": target, "mask": mask}
