"""The Python reference pipeline: the per-frame work of `simucap_pipeline::Pipeline`, written the way
one would in Python, timed frame by frame on one thread, on the inputs `simucap bench --export DIR`
wrote (the same decoded, calibrated frames, the same ONNX models and manifest).

    python benches/reference/pipeline.py DIR [--frames N] [--warmup W] [--json]

Per frame (every stage timed with ``time.perf_counter``):

1. **normalise**: ``simucap_train.layout.normalize_imu`` (THE training normalisation) of the
   calibrated bone orientations and free accelerations -> the 72-value input.
2. **nets**: every graph of the manifest in evaluation order through ONNX Runtime
   (``simucap_train.runtime.OnnxPipeline``, one intra-op thread, state fed back), then the pose
   assembly: 6D -> R_root^T R_j (Gram-Schmidt) composed with the measured pelvis rotation, local
   rotations through the parents (joints without a prediction keep identity local rotations), joint
   velocities rotated to the world, contact probabilities.
3. **physics**: the paper's QP (eqs. 9-15) with the same objective, weights, gains and constraints as
   ``simucap_physics`` (PhysicsConfig defaults; dual PD on the manifold; 8 contact points; exact
   friction cones mu = 0.6; no-slide and no-penetration rows; a penalised residual root wrench while
   a foot is labelled, pinned (1e8) in flight; torque, force weights), dynamics terms from
   **Pinocchio** (``computeAllTerms``: CRBA, non-linear effects, joint Jacobians; ``forwardKinematics``
   with zero acceleration for J-dot v), solved by **Clarabel** (Python) as posed: the unreduced
   105-variable problem (q-ddot 75, contact forces 24, residual wrench 6) with 6 equality rows,
   the torques substituted into their regulariser. Semi-implicit Euler with ``pinocchio.integrate``.
   What it does NOT replicate of the Rust optimiser: the exact condensation to 42 variables and the
   dense interior-point solver (the Rust side solves the same problem reduced; its tests show the
   reduction is exact), the health guards beyond one relaxed retry and a kinematic fallback
   (speed limits, non-finite input replacement), and the allocation-free workspace.
4. **tsn**: this frame's ``[v_old (root velocity of the physics trajectory, m/s, world), free acc /
   acc_scale (18)]`` through the one-frame TSN graph with its key/value cache of the last window - 1
   frames (``OnnxPipeline.tsn_step``; the cache empty at the start), one ONNX run per frame, root
   integrated with the predicted velocity.

Checks, on the same run: the physics step alone against ``simucap_physics`` on identical inputs
(``physics_reference.json``: the clip's own poses as the reference, 200 steps; measured agreement
0.011 mm root, 0.03 deg rotations), and the root of the whole pipeline against the Rust run's
(``rust_outputs.json``; the network outputs agree to float32 rounding, about 0.03 deg, but with
barely trained models whose contact probabilities sit at the 0.5 label threshold the two physics
trajectories separate within frames, so this number says little until trained models are used).

It prints (or writes, ``--json``) p50 / p90 / p99 / mean / max and frames/s per stage and end to end,
and peak RSS (``resource.getrusage``). ``run.sh`` runs the Rust bench and this on the same inputs in
one go and prints both tables with their ratio.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

# One thread everywhere (BLAS included: must be set before numpy loads).
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "models", "training"))
sys.path.insert(0, HERE)

import clarabel  # noqa: E402
import pinocchio as pin  # noqa: E402
from scipy import sparse  # noqa: E402

from pinocchio_model import RefModel  # noqa: E402
from simucap_train import layout as L  # noqa: E402
from simucap_train.runtime import OnnxPipeline  # noqa: E402

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def quat_mat(q):
    """x, y, z, w -> 3x3."""
    return L.quat_to_matrix(np.asarray(q, dtype=np.float64))


def mat_quat(m):
    """3x3 -> x, y, z, w."""
    return pin.Quaternion(np.asarray(m, dtype=float)).coeffs().copy()


def quat_log(q):
    """Rotation vector of a unit quaternion (x, y, z, w), angle in [0, pi]."""
    if q[3] < 0:
        q = -q
    xyz = q[:3]
    s = np.linalg.norm(xyz)
    if s < 1e-9:
        return 2.0 * xyz
    return xyz * (2.0 * np.arctan2(s, q[3]) / s)


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def quat_conj(a):
    return np.array([-a[0], -a[1], -a[2], a[3]])


class Physics:
    """The physics step (module docs, 3.), Pinocchio + Clarabel."""

    def __init__(self, desc, cfg, points, ankles):
        self.ref = RefModel(desc)
        self.model = self.ref.model
        self.data = self.model.createData()
        self.data_ref = self.model.createData()
        self.cfg = cfg
        self.nb = desc["nbodies"]
        self.jid = self.ref.joint_of  # body -> Pinocchio joint id
        self.ankle = list(ankles)  # body index of the left and right ankle (simucap_body::Joint)
        self.points = [(int(p["foot"]), np.array(p["offset"], dtype=float)) for p in points]
        self.sigma = max(pin.computeTotalMass(self.model) * np.linalg.norm(desc["gravity"]) / 4.0, 1.0)
        self.nv = self.model.nv
        self.q = pin.neutral(self.model)
        self.v = np.zeros(self.nv)
        self.qp_fail = 0
        self.fallbacks = 0

    def idx_q(self, b):
        return self.model.joints[self.jid[b]].idx_q + (3 if b == 0 else 0)

    def idx_w(self, b):
        """First angular velocity DoF of body b (root: its angular half)."""
        return self.model.joints[self.jid[b]].idx_v + (3 if b == 0 else 0)

    def q_of(self, local, root):
        q = np.zeros(self.model.nq)
        q[0:3] = root
        for b in range(self.nb):
            q[self.idx_q(b):self.idx_q(b) + 4] = local[b]
        return q

    def reset(self, local, root, root_vel):
        self.q = self.q_of(local, root)
        self.v = np.zeros(self.nv)
        r = quat_mat(local[0])
        self.v[0:3] = r.T @ np.asarray(root_vel, dtype=float)

    def pose(self):
        local = np.array([self.q[self.idx_q(b):self.idx_q(b) + 4] for b in range(self.nb)])
        return local / np.linalg.norm(local, axis=1, keepdims=True), self.q[0:3].copy()

    def step(self, ref_local, ref_vel, contact):
        c = self.cfg
        g, wt = c["gains"], c["weights"]
        dt, nv, sg = c["dt"], self.nv, self.sigma
        ref_vel = np.asarray(ref_vel, dtype=float)
        speed = np.linalg.norm(ref_vel, axis=1, keepdims=True)
        ref_vel = np.where(speed > c["max_reference_speed"], ref_vel * (c["max_reference_speed"] / np.maximum(speed, 1e-12)), ref_vel)
        contact = np.clip(np.nan_to_num(np.asarray(contact, dtype=float)), 0.0, 1.0)
        m, d, q, v = self.model, self.data, self.q, self.v
        pin.computeAllTerms(m, d, q, v)
        pin.forwardKinematics(m, d, q, v, np.zeros(nv))
        M = np.triu(d.M) + np.triu(d.M, 1).T
        h = d.nle.copy()
        # Dual PD (eqs. 10-11).
        P = np.zeros((nv, nv))
        qv = np.zeros(nv)
        for b in range(self.nb):
            cur = q[self.idx_q(b):self.idx_q(b) + 4]
            err = quat_log(quat_mul(quat_conj(cur), ref_local[b]))
            iw = self.idx_w(b)
            dang = g["kp_angular"] * err - g["kd_angular"] * v[iw:iw + 3]
            P[iw:iw + 3, iw:iw + 3] += wt["angular"] * np.eye(3)
            qv[iw:iw + 3] -= wt["angular"] * dang
        for b in range(self.nb):
            j = self.jid[b]
            jac = pin.getJointJacobian(m, d, j, LWA)[:3]
            rd = pin.getVelocity(m, d, j, LWA).linear
            jdv = pin.getClassicalAcceleration(m, d, j, LWA).linear
            e = ref_vel[b] * (g["kp_positional"] * dt) - rd * g["kd_positional"] - jdv
            P += wt["positional"] * jac.T @ jac
            qv -= wt["positional"] * jac.T @ e
        # Contact points: world position, lever, velocity, J-dot v (rigid foot motion), Jacobian.
        pin.forwardKinematics(m, self.data_ref, self.q_of(ref_local, np.zeros(3)))
        np_ = len(self.points)
        jc = np.zeros((3 * np_, nv))
        pw, pv, pj, ref_y = [], [], [], []
        for i, (foot, off) in enumerate(self.points):
            j = self.jid[self.ankle[foot]]
            x = d.oMi[j]
            p = x.act(off)
            r = p - x.translation
            jf = pin.getJointJacobian(m, d, j, LWA)
            sk = pin.skew(r)
            jc[3 * i:3 * i + 3] = jf[:3] - sk @ jf[3:]
            vel = pin.getVelocity(m, d, j, LWA)
            acc = pin.getClassicalAcceleration(m, d, j, LWA)
            pw.append(p)
            pv.append(vel.linear + np.cross(vel.angular, r))
            pj.append(acc.linear + np.cross(acc.angular, r))
            ref_y.append(self.data_ref.oMi[j].act(off)[1])
        floor = c["floor_height"]
        labelled, active = [], []
        for i, (foot, _) in enumerate(self.points):
            lo = min(ref_y[k] for k, (f, _) in enumerate(self.points) if f == foot)
            down = ref_y[i] - lo <= c["contact_point_tolerance"]
            height = pw[i][1] - floor
            touching = height <= c["touch_height"]
            lab = contact[foot] >= c["contact_threshold"] and (down or touching) and height <= c["max_contact_height"]
            labelled.append(lab)
            active.append(lab or touching)
        # The QP in x = [q-ddot (nv), lambda / sigma (3 np), residual / sigma (6)].
        nl = 3 * np_
        nx = nv + nl + 6
        H = np.zeros((nx, nx))
        f = np.zeros(nx)
        H[:nv, :nv] = P
        f[:nv] = qv
        # Torque regulariser on the actuated rows: tau_a = (M qdd + h - Jc^T sigma lam)_a.
        at = np.hstack([M[6:], -sg * jc.T[6:], np.zeros((nv - 6, 6))])
        H += wt["torque"] * at.T @ at
        f += wt["torque"] * at.T @ h[6:]
        for i in range(np_):
            hgt = max(pw[i][1] - floor, 0.0)
            H[nv + 3 * i:nv + 3 * i + 3, nv + 3 * i:nv + 3 * i + 3] += (wt["force"] + wt["force_height"] * hgt) * sg * sg * np.eye(3)
        wr = wt["root_residual"] if any(labelled) else 1e8
        H[nv + nl:, nv + nl:] += wr * sg * sg * np.eye(6)
        for relaxed in (False, True):
            rows, rhs, cones = [], [], []
            # Floating-base rows of eq. 9: M_u qdd + h_u - Jc_u^T sigma lam - sigma r = 0.
            eq = np.hstack([M[:6], -sg * jc.T[:6], -sg * np.eye(6)])
            rows.append(eq)
            rhs.append(-h[:6])
            nzero = 6
            for i in range(np_):
                if not active[i]:
                    e = np.zeros((3, nx))
                    e[:, nv + 3 * i:nv + 3 * i + 3] = np.eye(3)
                    rows.append(e)
                    rhs.append(np.zeros(3))
                    nzero += 3
            cones.append(clarabel.ZeroConeT(nzero))
            nnn = 0
            if not relaxed:
                for i in range(np_):
                    jp = jc[3 * i:3 * i + 3]
                    vmin = (floor - pw[i][1]) / dt
                    e = np.zeros((1, nx))
                    e[0, :nv] = -jp[1]
                    rows.append(e)
                    rhs.append(np.array([-((vmin - pv[i][1]) / dt) + pj[i][1]]))
                    nnn += 1
                    if labelled[i]:
                        cp = contact[self.points[i][0]]
                        bnd = max(-np.log(min(max(cp, 1e-6), 0.85) / 0.85) * c["sliding_scale"], c["min_sliding_bound"])
                        for k in (0, 2):
                            e = np.zeros((2, nx))
                            e[0, :nv] = jp[k]
                            e[1, :nv] = -jp[k]
                            rows.append(e)
                            rhs.append(np.array([(bnd - pv[i][k]) / dt - pj[i][k], (bnd + pv[i][k]) / dt + pj[i][k]]))
                            nnn += 2
            if nnn:
                cones.append(clarabel.NonnegativeConeT(nnn))
            for i in range(np_):
                if active[i]:
                    e = np.zeros((3, nx))
                    e[0, nv + 3 * i + 1] = -c["mu"]
                    e[1, nv + 3 * i + 0] = -1.0
                    e[2, nv + 3 * i + 2] = -1.0
                    rows.append(e)
                    rhs.append(np.zeros(3))
                    cones.append(clarabel.SecondOrderConeT(3))
            A = sparse.csc_matrix(np.vstack(rows))
            b = np.concatenate(rhs)
            settings = clarabel.DefaultSettings()
            settings.verbose = False
            settings.max_iter = int(c["qp_max_iter"])
            settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = float(c["qp_tolerance"])
            solver = clarabel.DefaultSolver(sparse.csc_matrix(np.triu(H)), f, A, b, cones, settings)
            sol = solver.solve()
            if str(sol.status) in ("Solved", "AlmostSolved"):
                qdd = np.asarray(sol.x)[:nv]
                if np.all(np.isfinite(qdd)) and np.max(np.abs(qdd)) <= c["max_acceleration"]:
                    vn = v + qdd * dt
                    self.q = pin.integrate(m, q, vn * dt)
                    self.v = vn
                    forces = np.asarray(sol.x)[nv:nv + nl].reshape(np_, 3) * sg
                    return forces, relaxed
            self.qp_fail += 1
        # Kinematic fallback: the reference pose at the current root, reference root velocity.
        self.fallbacks += 1
        self.reset(ref_local, self.q[0:3].copy(), ref_vel[0])
        return np.zeros((np_, 3)), True


class Reference:
    def __init__(self, inputs, desc):
        self.inp = inputs
        self.nets = OnnxPipeline(inputs["model_dir"], threads=1)
        man = self.nets.manifest
        self.fps = float(man.get("fps", 60.0))
        self.parents = desc["parents"]
        self.pose_joints = list(man["layout"]["pose"]["joints"])
        self.acc_scale = float(man["layout"]["input"]["acc_scale"])
        self.phys = Physics(desc, inputs["physics"], inputs["contact_points"], inputs["ankle_joints"]) if inputs.get("physics") else None
        self.tsn = man.get("tsn")
        self.frame = np.zeros(21, np.float32) if self.tsn else None

    def reset(self, pose):
        local = np.asarray(pose["local"], dtype=np.float64)
        root = np.asarray(pose["root"], dtype=np.float64)
        glob = self.globals_of(local)
        init_pose = L.pose_r6d(np.array([mat_quat(g) for g in glob]))
        self.nets.start(init_pose, np.zeros(L.VEL_DIM, np.float32))
        if self.phys:
            self.phys.reset(local, root, np.zeros(3))
        self.root = root.copy()
        self.prev_phys_root = root.copy()
        if self.frame is not None:
            self.nets.tsn_reset()

    def globals_of(self, local):
        g = [None] * len(self.parents)
        for j, p in enumerate(self.parents):
            r = quat_mat(local[j])
            g[j] = r if p < 0 else g[p] @ r
        return g

    def step(self, fr):
        t0 = time.perf_counter()
        bone = np.asarray(fr["bone"], dtype=np.float64)
        acc = np.asarray(fr["acc"], dtype=np.float64)
        x = L.normalize_imu(bone, acc)
        t1 = time.perf_counter()
        out = self.nets.step(x)
        # Pose assembly: R_j = R_root (R_root^T R_j), locals through the parents.
        r_root = quat_mat(bone[0])
        rel = L.r6d_to_matrix(np.asarray(out["pose"], dtype=np.float64).reshape(-1, 6))
        glob = [None] * len(self.parents)
        pred = {j: r_root @ rel[k] for k, j in enumerate(self.pose_joints)}
        local = np.zeros((len(self.parents), 4))
        for j, p in enumerate(self.parents):
            if j == 0:
                glob[j] = r_root
            elif j in pred:
                glob[j] = pred[j]
            else:
                glob[j] = glob[p]
            local[j] = mat_quat(glob[j] if p < 0 else glob[p].T @ glob[j])
        jvel = (r_root @ np.asarray(out["jvel"], dtype=np.float64).reshape(-1, 3).T).T
        contact = np.asarray(out["contact"], dtype=np.float64)
        t2 = time.perf_counter()
        if self.phys:
            self.phys.step(local, jvel, contact)
            local, phys_root = self.phys.pose()
        else:
            phys_root = self.root + jvel[0] / self.fps
        t3 = time.perf_counter()
        if self.frame is not None:
            self.frame[:3] = (phys_root - self.prev_phys_root) * self.fps
            self.frame[3:] = (acc / self.acc_scale).reshape(-1)
            rv = np.asarray(self.nets.tsn_step(self.frame), dtype=np.float64)
            # Horizontal translation from the TSN, height from the physics (as the Rust pipeline).
            self.root = np.array([self.root[0] + rv[0] / self.fps, phys_root[1], self.root[2] + rv[2] / self.fps])
        else:
            self.root = phys_root
        self.prev_phys_root = phys_root
        t4 = time.perf_counter()
        return (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0), local, self.root


def stats(v):
    v = np.asarray(v) * 1e6
    return {"p50_us": float(np.percentile(v, 50, method="inverted_cdf")), "p90_us": float(np.percentile(v, 90, method="inverted_cdf")),
            "p99_us": float(np.percentile(v, 99, method="inverted_cdf")), "mean_us": float(v.mean()), "max_us": float(v.max()),
            "fps": float(1e6 / v.mean()), "n": int(v.size)}


def main(argv=None):
    p = argparse.ArgumentParser(prog="benches/reference/pipeline.py")
    p.add_argument("dir", help="folder written by `simucap bench --stage all --export DIR`")
    p.add_argument("--frames", type=int, help="timed frames (default: the Rust run's)")
    p.add_argument("--warmup", type=int, help="untimed frames first (default: the Rust run's)")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    with open(os.path.join(a.dir, "inputs.json")) as f:
        inputs = json.load(f)
    with open(os.path.join(a.dir, "model.json")) as f:
        desc = json.load(f)
    frames = a.frames if a.frames is not None else int(inputs["total_frames"])
    warmup = a.warmup if a.warmup is not None else int(inputs["warmup"])
    t_load = time.perf_counter()
    ref = Reference(inputs, desc)
    load_s = time.perf_counter() - t_load
    ref.reset(inputs["initial_pose"])
    clip = inputs["frames"]
    n = len(clip)
    names = ("normalise", "nets", "physics", "tsn", "pipeline_step")
    times = {k: [] for k in names}
    first_pass = []
    t_loop = time.perf_counter()
    c_loop = time.thread_time()
    for k in range(warmup + frames):
        if k == warmup:
            t_loop = time.perf_counter()
            c_loop = time.thread_time()
        t, local, root = ref.step(clip[k % n])
        if k < n:
            first_pass.append(root.copy())
        if k >= warmup:
            for name, dt in zip(names, t):
                times[name].append(dt)
    wall = time.perf_counter() - t_loop
    cpu_us_per_frame = (time.thread_time() - c_loop) * 1e6 / frames
    rows = []
    for name in names:
        if name == "physics" and ref.phys is None or name == "tsn" and ref.frame is None:
            continue
        rows.append({"name": name, **stats(times[name])})
    e2e = {"name": "end_to_end", **stats(times["pipeline_step"])}
    e2e["fps"] = frames / wall
    rows.append(e2e)
    report = {
        "implementation": f"Python {sys.version.split()[0]}: numpy {np.__version__}, onnxruntime, pinocchio {pin.__version__}, clarabel {clarabel.__version__}",
        "frames": frames, "warmup": warmup, "threads": 1, "load_s": load_s, "wall_s": wall, "cpu_us_per_frame": cpu_us_per_frame, "rows": rows,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "physics_qp_failures": ref.phys.qp_fail if ref.phys else 0,
        "physics_fallbacks": ref.phys.fallbacks if ref.phys else 0,
    }
    # Parity with the Rust run's first pass (same inputs, same models).
    rust_out = os.path.join(a.dir, "rust_outputs.json")
    if os.path.exists(rust_out):
        with open(rust_out) as f:
            ro = json.load(f)
        m = min(len(ro), len(first_pass))
        if m:
            d = np.linalg.norm(np.array([r["root"] for r in ro[:m]]) - np.array(first_pass[:m]), axis=1)
            report["root_vs_rust_m"] = {"frames": m, "median": float(np.median(d)), "max": float(d.max()), "last": float(d[-1])}
    # Physics parity on identical inputs (the clip's own poses as the reference, see
    # `physics_reference.json`): this Physics against simucap_physics, step by step.
    pr_path = os.path.join(a.dir, "physics_reference.json")
    if ref.phys is not None and os.path.exists(pr_path):
        with open(pr_path) as f:
            pref = json.load(f)
        ph = Physics(desc, inputs["physics"], inputs["contact_points"], inputs["ankle_joints"])
        ph.reset(np.array(pref["init"]["pose"]["local"]), np.array(pref["init"]["pose"]["root"]), np.array(pref["init"]["root_velocity"]))
        droot, dang, tphys = [], [], []
        for st in pref["steps"]:
            t0 = time.perf_counter()
            ph.step(np.array(st["ref_local"]), np.array(st["ref_vel"]), st["contact"])
            tphys.append(time.perf_counter() - t0)
            local, root = ph.pose()
            droot.append(float(np.linalg.norm(root - np.array(st["root"]))))
            dot = np.abs(np.sum(local * np.array(st["local"]), axis=1))
            dang.append(float(np.degrees(2 * np.arccos(np.clip(dot, 0.0, 1.0))).max()))
        report["physics_parity"] = {
            "steps": len(droot), "root_max_m": max(droot), "root_median_m": float(np.median(droot)),
            "angle_max_deg": max(dang), "qp_failures": ph.qp_fail, "fallbacks": ph.fallbacks,
            "python_step_p50_us": float(np.median(tphys) * 1e6),
        }
    with open(os.path.join(a.dir, "python.json"), "w") as f:
        json.dump(report, f, indent=2)
    if a.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"Python reference: {frames} frames (+{warmup} warm-up), 1 thread; {report['implementation']}")
        print(f"{'stage':<18}{'p50 us':>11}{'p90 us':>11}{'p99 us':>11}{'mean us':>11}{'max us':>11}{'frames/s':>12}")
        for r in rows:
            print(f"{r['name']:<18}{r['p50_us']:>11.2f}{r['p90_us']:>11.2f}{r['p99_us']:>11.2f}{r['mean_us']:>11.2f}{r['max_us']:>11.1f}{r['fps']:>12.0f}")
        print(f"CPU time of the thread per frame (mean over the timed loop): {cpu_us_per_frame:.1f} us; load average {' '.join(open('/proc/loadavg').read().split()[:3])}")
        print(f"memory: peak RSS {report['peak_rss_mb']:.1f} MB; physics QP failures {report['physics_qp_failures']}, fallbacks {report['physics_fallbacks']}")
        if "physics_parity" in report:
            pp = report["physics_parity"]
            print(f"physics parity with simucap_physics on the clip's own poses ({pp['steps']} steps, identical inputs): "
                  f"root max {pp['root_max_m'] * 1e3:.3f} mm, joint rotations max {pp['angle_max_deg']:.3f} deg, "
                  f"QP failures {pp['qp_failures']}, fallbacks {pp['fallbacks']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
