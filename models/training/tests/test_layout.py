"""The input normalisation and the rotation conventions (pure NumPy)."""
import numpy as np

from simucap_train import fk
from simucap_train import layout as L


def rand_quats(rng, shape):
    q = rng.normal(size=tuple(shape) + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def test_normalisation_by_hand():
    rng = np.random.default_rng(1)
    ori = rand_quats(rng, (6,))
    acc = rng.normal(size=(6, 3)) * 5
    x = L.normalize_imu(ori, acc)
    assert x.shape == (72,) and x.dtype == np.float32
    r = fk.quat_to_matrix(ori)
    rr = r[0]
    for i in range(6):
        a = rr.T @ (acc[i] - (acc[0] if i else 0.0)) / 30.0
        m = rr.T @ r[i] if i else rr
        np.testing.assert_allclose(x[3 * i : 3 * i + 3], a, atol=1e-6)
        np.testing.assert_allclose(x[18 + 9 * i : 27 + 9 * i], m.reshape(9), atol=1e-6)


def test_normalisation_invariant_to_world_rotation_except_root():
    rng = np.random.default_rng(2)
    ori = rand_quats(rng, (10, 6))
    acc = rng.normal(size=(10, 6, 3))
    w = rand_quats(rng, ())
    x = L.normalize_imu(ori, acc)
    x2 = L.normalize_imu(fk.quat_mul(np.broadcast_to(w, ori.shape), ori), fk.quat_rotate(np.broadcast_to(w, acc.shape[:-1] + (4,)), acc))
    root_rot = list(range(18, 27))
    keep = [i for i in range(72) if i not in root_rot]
    np.testing.assert_allclose(x[:, keep], x2[:, keep], atol=1e-5)
    assert np.max(np.abs(x[:, root_rot] - x2[:, root_rot])) > 1e-2


def test_indices_select_the_right_sensors():
    rng = np.random.default_rng(3)
    x = L.normalize_imu(rand_quats(rng, (6,)), rng.normal(size=(6, 3)))
    idx = L.x_indices([4])
    np.testing.assert_array_equal(x[idx[:3]], x[12:15])
    np.testing.assert_array_equal(x[idx[3:]], x[18 + 36 : 18 + 45])
    assert sorted(L.x_indices(range(6))) == list(range(72))
    joints = sorted(j for r in L.REGIONS.values() for j in r["joints"])
    assert joints == sorted(L.REDUCED_JOINTS)


def test_r6d_roundtrip_and_pose():
    rng = np.random.default_rng(4)
    q = rand_quats(rng, (20,))
    m = fk.quat_to_matrix(q)
    np.testing.assert_allclose(L.r6d_to_matrix(L.matrix_to_r6d(m)), m, atol=1e-12)
    g = rand_quats(rng, (5, 24))
    p = L.pose_r6d(g).reshape(5, 15, 6)
    rel = np.einsum("tji,tjk->tik", fk.quat_to_matrix(g[:, 0]), fk.quat_to_matrix(g[:, 3]))
    np.testing.assert_allclose(L.r6d_to_matrix(p[:, 2]), rel, atol=1e-5)  # joint 3 is the third reduced joint


def test_velocity_targets():
    rng = np.random.default_rng(5)
    g = rand_quats(rng, (24,))
    v = rng.normal(size=(24, 3))
    site, joint, rel = L.root_frame_velocities(g, v)
    rt = fk.quat_to_matrix(g[0]).T
    np.testing.assert_allclose(site[:3], rt @ v[0], atol=1e-5)
    np.testing.assert_allclose(site[3:6], rt @ (v[7] - v[0]), atol=1e-5)
    np.testing.assert_allclose(joint.reshape(24, 3)[20], rt @ v[20], atol=1e-5)
    np.testing.assert_allclose(rel[0], 0, atol=1e-6)
