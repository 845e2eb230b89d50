"""The numbers every network, the manifest and the Rust runtime agree on: sensor order, joint sets,
the network input layout (with its one normalisation function) and the 6D rotation convention.

Everything here is written into ``manifest.json`` by :mod:`simucap_train.export`, so the runtime
reads it instead of re-declaring it.

Input normalisation (TransPose, Yi et al. 2021, appendix A.2; PIP code; FIELD.md "Inputs"):
every sensor's free acceleration and orientation is expressed relative to the root (pelvis) sensor,
in the root sensor's frame::

    a_i' = R_root^T (a_i - a_root) / ACC_SCALE      (i = 1..5)
    R_i' = R_root^T R_i                               (i = 1..5)
    a_0' = R_root^T a_root / ACC_SCALE,  R_0' = R_root (the root keeps its own global rotation)

``ACC_SCALE`` = 30 m/s^2 (TransPose's choice; PIP uses raw m/s^2, PNP 20). The 72-value vector is
laid out as ``[a_0' .. a_5' (6 x 3), R_0' .. R_5' (6 x 9, row-major)]`` — accelerations first, as
in TransPose's ``torch.cat((acc.flatten(1), ori.flatten(1)), 1)``.

6D rotations (Zhou et al., "On the Continuity of Rotation Representations", CVPR 2019, sec. 4):
the first two COLUMNS of the rotation matrix, ``[R00, R10, R20, R01, R11, R21]``; back to a matrix
by Gram-Schmidt (:func:`r6d_to_matrix`).

Pose outputs are the rotations of the 15 "reduced" joints (TransPose/PIP) relative to the root:
``R_root^T R_j`` with ``R_j`` the joint's global rotation and ``R_root`` the pelvis's. The runtime
composes them with the measured root rotation and recovers local rotations through the parents.
Wrists, ankles, feet and hands have no sensor and are not predicted (identity local rotation).
"""
from __future__ import annotations

import numpy as np

from . import fk

#: Sensor order (``simucap_body::Sensor``) and the segment (joint) each sensor is on.
SENSOR_NAMES = fk.SENSOR_NAMES
SENSOR_SEGMENTS = fk.SENSOR_SEGMENTS
NUM_SENSORS = 6
NUM_JOINTS = 24

#: Free acceleration divisor (m/s^2 per network unit).
ACC_SCALE = 30.0
#: Length of the normalised input vector.
INPUT_DIM = NUM_SENSORS * (3 + 9)

#: Joints whose rotations the networks predict (TransPose/PIP "reduced" joints), in output order.
REDUCED_JOINTS = (1, 2, 3, 4, 5, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19)
POSE_DIM = len(REDUCED_JOINTS) * 6

#: Where each sensor's pseudo-velocity is measured (VRN, eqs. 1-2): the distal end of the sensor's
#: segment (pelvis, L/R ankle, head, L/R wrist), the points whose motion the sensor sees best.
VELOCITY_SITES = (0, 7, 8, 15, 20, 21)
VEL_DIM = len(VELOCITY_SITES) * 3

#: The three regions (paper sec. 2.3.4): sensors (indices into SENSOR_NAMES) and the reduced joints
#: whose rotations the region's sub-model predicts. Together the joint sets cover REDUCED_JOINTS.
REGIONS = {
    "upper": {"sensors": (0, 4, 5), "joints": (13, 14, 16, 17, 18, 19)},
    "torso": {"sensors": (0, 3), "joints": (3, 6, 9, 12, 15)},
    "lower": {"sensors": (0, 1, 2, 3), "joints": (1, 2, 4, 5)},
}
#: Sensors the contact network reads (the paper's X_LL: root and both lower legs).
CONTACT_SENSORS = (0, 1, 2)
#: Feet the contact labels are for, in column order of ``contact`` ([T, 2]).
CONTACT_FEET = ("left", "right")


def x_indices(sensors) -> list:
    """Positions in the 72-value input of the given sensors' values (their accelerations in sensor
    order, then their rotation matrices)."""
    acc = [3 * s + k for s in sensors for k in range(3)]
    rot = [3 * NUM_SENSORS + 9 * s + k for s in sensors for k in range(9)]
    return acc + rot


def vel_indices(sensors) -> list:
    """Positions in the VRN output of the given sensors' pseudo-velocities."""
    return [3 * s + k for s in sensors for k in range(3)]


def pose_indices(joints) -> list:
    """Positions in the 90-value pose vector of the given reduced joints' 6D values."""
    return [6 * REDUCED_JOINTS.index(j) + k for j in joints for k in range(6)]


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of x, y, z, w quaternions (normalised first)."""
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return fk.quat_to_matrix(q / np.maximum(n, 1e-12))


def normalize_imu(imu_ori: np.ndarray, imu_acc: np.ndarray) -> np.ndarray:
    """THE input normalisation (module docs): ``imu_ori [..., 6, 4]`` (x, y, z, w, global sensor
    orientation) and ``imu_acc [..., 6, 3]`` (global free acceleration, m/s^2) => ``[..., 72]``
    float32. Computed in float64, rounded once."""
    imu_ori = np.asarray(imu_ori)
    imu_acc = np.asarray(imu_acc, dtype=np.float64)
    if imu_ori.shape[-2:] != (NUM_SENSORS, 4) or imu_acc.shape[-2:] != (NUM_SENSORS, 3):
        raise ValueError(f"expected [..., 6, 4] and [..., 6, 3], got {imu_ori.shape} and {imu_acc.shape}")
    r = quat_to_matrix(imu_ori)  # [..., 6, 3, 3]
    r_root = r[..., 0, :, :]
    r_root_t = np.swapaxes(r_root, -1, -2)
    acc = imu_acc.copy()
    acc[..., 1:, :] -= imu_acc[..., :1, :]
    acc = np.einsum("...ij,...sj->...si", r_root_t, acc) / ACC_SCALE
    rot = np.einsum("...ij,...sjk->...sik", r_root_t, r)
    rot[..., 0, :, :] = r_root
    lead = acc.shape[:-2]
    return np.concatenate([acc.reshape(lead + (18,)), rot.reshape(lead + (54,))], axis=-1).astype(np.float32)


def matrix_to_r6d(m: np.ndarray) -> np.ndarray:
    """``[..., 3, 3]`` => ``[..., 6]``: the first two columns (module docs)."""
    return np.concatenate([m[..., :, 0], m[..., :, 1]], axis=-1)


def r6d_to_matrix(r6):
    """``[..., 6]`` => ``[..., 3, 3]`` by Gram-Schmidt (Zhou et al. 2019, eq. 16). NumPy or torch."""
    a1, a2 = r6[..., 0:3], r6[..., 3:6]
    if hasattr(r6, "detach"):
        import torch

        b1 = torch.nn.functional.normalize(a1, dim=-1)
        b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
        b3 = torch.cross(b1, b2, dim=-1)
        return torch.stack([b1, b2, b3], dim=-1)
    b1 = a1 / np.maximum(np.linalg.norm(a1, axis=-1, keepdims=True), 1e-12)
    b2 = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    b2 = b2 / np.maximum(np.linalg.norm(b2, axis=-1, keepdims=True), 1e-12)
    return np.stack([b1, b2, np.cross(b1, b2)], axis=-1)


def pose_r6d(global_rot: np.ndarray) -> np.ndarray:
    """Global joint rotations ``[..., 24, 4]`` (x, y, z, w) => root-relative 6D of the reduced joints,
    ``[..., 90]`` (the pose outputs' and the init nets' representation)."""
    m = quat_to_matrix(global_rot)
    rel = np.einsum("...ji,...njk->...nik", m[..., 0, :, :], m[..., list(REDUCED_JOINTS), :, :])
    r6 = matrix_to_r6d(rel)
    return r6.reshape(r6.shape[:-2] + (POSE_DIM,)).astype(np.float32)


def root_frame_velocities(global_rot: np.ndarray, joint_vel: np.ndarray):
    """Velocity targets in the root (pelvis) frame from global rotations ``[..., 24, 4]`` and global
    joint velocities ``[..., 24, 3]``:

    - ``site``  [..., 18]: VRN pseudo-velocities of VELOCITY_SITES: the root's own velocity
      ``R_root^T v_0``, the others relative to the root ``R_root^T (v_j - v_0)`` (same scheme as the
      input normalisation);
    - ``joint`` [..., 72]: VEN targets, every joint's global velocity in the root frame ``R_root^T v_j``
      (PIP); the runtime rotates them back with the measured root rotation;
    - ``rel``   [..., 24, 3]: ``R_root^T (v_j - v_0)`` for every joint (the regions' local velocities).
    """
    r_root = quat_to_matrix(global_rot[..., 0, :])
    rt = np.swapaxes(r_root, -1, -2)
    v = np.asarray(joint_vel, dtype=np.float64)
    joint = np.einsum("...ij,...nj->...ni", rt, v)
    rel = joint - joint[..., :1, :]
    site = rel[..., list(VELOCITY_SITES), :].copy()
    site[..., 0, :] = joint[..., 0, :]
    lead = joint.shape[:-2]
    return (
        site.reshape(lead + (VEL_DIM,)).astype(np.float32),
        joint.reshape(lead + (NUM_JOINTS * 3,)).astype(np.float32),
        rel.astype(np.float32),
    )


def manifest_section() -> dict:
    """The layout, as written into ``manifest.json``."""
    return {
        "sensor_order": list(SENSOR_NAMES),
        "sensor_segments": list(SENSOR_SEGMENTS),
        "quaternion_order": "xyzw",
        "input": {
            "name": "x",
            "dim": INPUT_DIM,
            "acc_scale": ACC_SCALE,
            "layout": "[a_0'..a_5' (6x3), R_0'..R_5' (6x9 row-major)]",
            "formula": "a_i' = R_root^T (a_i - a_root) / acc_scale, R_i' = R_root^T R_i (i>0); "
            "a_0' = R_root^T a_root / acc_scale, R_0' = R_root; a = global free acceleration m/s^2, "
            "R = global sensor orientation",
            "source": "TransPose appendix A.2",
        },
        "rotation_6d": "first two columns of R: [R00,R10,R20,R01,R11,R21]; back by Gram-Schmidt "
        "(b1=n(a1), b2=n(a2-(b1.a2)b1), b3=b1xb2, R=[b1 b2 b3])",
        "pose": {
            "joints": list(REDUCED_JOINTS),
            "dim": POSE_DIM,
            "meaning": "per joint 6D of R_root^T R_joint (global rotations, root = pelvis joint)",
        },
        "velocity_sites": {
            "joints": list(VELOCITY_SITES),
            "dim": VEL_DIM,
            "meaning": "site 0: R_root^T v_pelvis; others R_root^T (v_j - v_pelvis); m/s",
        },
        "joint_velocity": {"dim": NUM_JOINTS * 3, "meaning": "R_root^T v_j for all 24 joints, m/s"},
        "regions": {k: {"sensors": list(v["sensors"]), "joints": list(v["joints"])} for k, v in REGIONS.items()},
        "contact": {"sensors": list(CONTACT_SENSORS), "feet": list(CONTACT_FEET), "meaning": "probability"},
    }
