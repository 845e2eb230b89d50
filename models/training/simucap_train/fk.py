"""Forward kinematics of simucap's body model in NumPy (mirrors ``simucap_body::forward_kinematics``).

Conventions (identical to the Rust crate ``simucap-body``):

- quaternions are stored **x, y, z, w** (the dataset's ``quaternion_order``), Hamilton product,
  active rotations;
- a joint's local rotation maps its frame into its parent's frame; the root's local rotation is
  global;
- ``global_rot[j] = global_rot[parent[j]] * local_rot[j]`` and
  ``pos[j] = pos[parent[j]] + global_rot[parent[j]] (offsets[j])``, ``pos[0] = root_pos``;
- world y-up, metres.

All functions accept arbitrary leading batch dimensions (``[..., 24, 4]``) and work on any array
type that supports NumPy-style indexing and arithmetic (NumPy arrays; the same code runs on torch
tensors when ``xp=torch``-compatible operations are used — only ``stack`` differs, see ``_stack``).
Parity with Rust is tested to 1e-5 against vectors the Rust test ``fk_vectors`` writes
(``tests/data/fk_vectors.safetensors``).
"""
from __future__ import annotations

import numpy as np

#: Parent of each joint (SMPL 24-joint topology), -1 for the root. Same as ``simucap_body::PARENTS``.
PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21)

#: Joint names in index order (``simucap_body::JOINT_NAMES``).
JOINT_NAMES = (
    "pelvis", "L_hip", "R_hip", "spine1", "L_knee", "R_knee", "spine2", "L_ankle", "R_ankle",
    "spine3", "L_foot", "R_foot", "neck", "L_collar", "R_collar", "head", "L_shoulder",
    "R_shoulder", "L_elbow", "R_elbow", "L_wrist", "R_wrist", "L_hand", "R_hand",
)

#: The project's sensor order and the joint (segment) each sensor is on (``simucap_body::Sensor``).
SENSOR_NAMES = ("pelvis", "left_lower_leg", "right_lower_leg", "head", "left_forearm", "right_forearm")
SENSOR_SEGMENTS = (0, 4, 5, 15, 18, 19)


def _stack(parts, axis):
    try:
        import torch  # noqa: F401

        if hasattr(parts[0], "detach"):
            return torch.stack(parts, dim=axis)
    except ImportError:  # pragma: no cover - torch is optional
        pass
    return np.stack(parts, axis=axis)


def quat_mul(a, b):
    """Hamilton product ``a * b`` of quaternions stored x, y, z, w (last axis)."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return _stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        -1,
    )


def quat_rotate(q, v):
    """Rotate vectors ``v`` (``[..., 3]``) by unit quaternions ``q`` (``[..., 4]``, x, y, z, w).

    Uses ``v' = v + 2 w (u x v) + 2 u x (u x v)`` with ``u = (x, y, z)`` (the expansion of
    ``q v q*`` for a unit quaternion).
    """
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _cross(a, b):
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return _stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], -1)


def quat_to_matrix(q):
    """Rotation matrices ``[..., 3, 3]`` of unit quaternions (x, y, z, w)."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        _stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        _stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        _stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ]
    return _stack(rows, -2)


def forward_kinematics(local_rot, root_pos, offsets, parents=PARENTS):
    """(local rotations ``[..., J, 4]`` x,y,z,w; root position ``[..., 3]``; offsets ``[J, 3]`` or
    ``[..., J, 3]``) => (global rotations ``[..., J, 4]``, joint positions ``[..., J, 3]``)."""
    n = local_rot.shape[-2]
    if len(parents) != n:
        raise ValueError(f"{n} joints in local_rot but {len(parents)} parents")
    rots = [None] * n
    pos = [None] * n
    rots[0] = local_rot[..., 0, :]
    pos[0] = root_pos
    for j in range(1, n):
        p = parents[j]
        if not 0 <= p < j:
            raise ValueError(f"joint {j}: parent {p} must precede it")
        rots[j] = quat_mul(rots[p], local_rot[..., j, :])
        pos[j] = pos[p] + quat_rotate(rots[p], offsets[..., j, :])
    return _stack(rots, -2), _stack(pos, -2)


def joint_positions(local_rot, root_pos, offsets, parents=PARENTS):
    """Joint positions only (see :func:`forward_kinematics`)."""
    return forward_kinematics(local_rot, root_pos, offsets, parents)[1]
