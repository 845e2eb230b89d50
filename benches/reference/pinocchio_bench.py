"""Time Pinocchio on simucap's body model (the JSON of `Model::description_json`) from Python and
print it beside simucap-dynamics' timings (and Pinocchio's C++ timings, if given), with ratios.

Usage: pinocchio_bench.py MODEL.json [--ours FILE] [--cxx FILE] [--criterion DIR]
                          [--repeat N] [--number N] [--json]

Timing scheme, the same on every side (simucap: `cargo run --release --example timing`,
Pinocchio C++: pinocchio_bench.cpp, Pinocchio Python: here, timeit): REPEAT loops of NUMBER calls
at one random configuration, per-call mean of each loop, median over loops. Short loops (tens of
µs) let most loops run unpreempted on a busy machine; the median discards the others.
--ours / --cxx: files of `name median_us` lines from those programs. --criterion: criterion's
output folder; its medians are printed too (they are long samples, inflated on a busy machine).

Python calls pay a fixed binding overhead; it is measured on a one-body model (same call,
negligible computation) and printed, so `pin py - overhead` estimates the C++-side time when no
C++ build is available.
"""
import argparse
import json
import os
import statistics
import sys
import timeit

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.dirname(__file__))
from pinocchio_model import RefModel  # noqa: E402

# Rows: criterion / examples/timing.rs names. frame_jacobian_foot reads one frame's Jacobian from
# precomputed data (Pinocchio: after computeJointJacobians; simucap: after forward_kinematics);
# fk_frame_jacobian_foot computes it from scratch at q.
CASES = ["rnea", "nle", "crba", "aba", "forward_kinematics", "fk_frame_jacobian_foot", "frame_jacobian_foot"]


def time_call(fn, number, repeat):
    times = timeit.repeat(fn, number=number, repeat=repeat)
    per_call = sorted(t / number for t in times)
    return statistics.median(per_call), per_call


def calls(model, data, q, v, a, tau, foot_frame):
    def frame_jac():
        return pin.getFrameJacobian(model, data, foot_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    return {
        "rnea": lambda: pin.rnea(model, data, q, v, a),
        "nle": lambda: pin.nonLinearEffects(model, data, q, v),
        "crba": lambda: pin.crba(model, data, q),
        "aba": lambda: pin.aba(model, data, q, v, tau),
        "forward_kinematics": lambda: pin.forwardKinematics(model, data, q),
        "fk_frame_jacobian_foot": lambda: pin.computeFrameJacobian(
            model, data, q, foot_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ),
        "frame_jacobian_foot": frame_jac,
    }


def criterion_median_us(root, name):
    path = os.path.join(root, "dynamics", name, "new", "estimates.json")
    try:
        with open(path) as f:
            est = json.load(f)
    except OSError:
        return None
    return est["median"]["point_estimate"] / 1000.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--criterion", help="criterion output dir (target/criterion) to compare with")
    ap.add_argument("--ours", help="simucap timings: `name median_us` lines (examples/timing.rs)")
    ap.add_argument("--cxx", help="Pinocchio C++ timings: `name median_us` lines (pinocchio_bench.cpp)")
    ap.add_argument("--repeat", type=int, default=2001)
    ap.add_argument("--number", type=int, default=50)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with open(args.model) as f:
        ref = RefModel(json.load(f))
    foot = ref.add_point_frame(10, [0.0, -0.05, 0.05], "foot_point")  # body 10 = L_foot
    model = ref.model
    data = model.createData()
    rng = np.random.default_rng(7)
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    q[1] = 1.0
    v = rng.uniform(-2, 2, model.nv)
    a = rng.uniform(-5, 5, model.nv)
    tau = pin.rnea(model, data, q, v, a).copy()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)

    # Binding overhead: the same calls on a one-body free-flyer model.
    m1 = pin.Model()
    j = m1.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    m1.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    f1 = m1.addFrame(pin.Frame("p", j, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    d1 = m1.createData()
    q1, v1 = pin.neutral(m1), np.zeros(m1.nv)
    pin.computeJointJacobians(m1, d1, q1)
    small = calls(m1, d1, q1, v1, v1, v1, f1)
    big = calls(model, data, q, v, a, tau, foot)

    ours = read_lines(args.ours)
    cxx = read_lines(args.cxx)
    rows = []
    for name in CASES:
        med, _ = time_call(big[name], args.number, args.repeat)
        ovh, _ = time_call(small[name], args.number, args.repeat)
        row = {"name": name, "pin_py_us": med * 1e6, "py_overhead_us": ovh * 1e6}
        row["simucap_us"] = ours.get(name)
        row["pin_cxx_us"] = cxx.get(name)
        if args.criterion:
            row["simucap_criterion_us"] = criterion_median_us(args.criterion, name)
        rows.append(row)
    if args.json:
        print(json.dumps({"pinocchio_version": pin.__version__, "rows": rows}))
        return

    def f(x):
        return f"{x:.3f}" if x is not None else "-"

    def ratio(a, b):
        return f"{a / b:.2f}" if a is not None and b else "-"

    print(f"Pinocchio {pin.__version__}; median of {args.repeat} loops x {args.number} calls, us per call")
    print(
        f"{'algorithm':<22}{'simucap':>9}{'pin C++':>9}{'ratio':>7}{'pin py':>9}{'py ovh':>8}{'py-ovh':>8}"
        f"{'ratio*':>8}{'criterion':>11}"
    )
    for r in rows:
        o, c, p, ov = r["simucap_us"], r["pin_cxx_us"], r["pin_py_us"], r["py_overhead_us"]
        corr = max(p - ov, 1e-9)
        print(
            f"{r['name']:<22}{f(o):>9}{f(c):>9}{ratio(o, c):>7}{f(p):>9}{f(ov):>8}{f(corr):>8}"
            f"{ratio(o, corr):>8}{f(r.get('simucap_criterion_us')):>11}"
        )
    print("ratio = simucap / Pinocchio C++; ratio* = simucap / (Pinocchio via Python - binding overhead);")
    print("criterion = simucap's criterion median (long samples) in the same run")


def read_lines(path):
    out = {}
    if path:
        with open(path) as f:
            for line in f:
                parts = line.split()
                if len(parts) == 2:
                    out[parts[0]] = float(parts[1])
    return out


if __name__ == "__main__":
    main()
