"""Reference values from Pinocchio for simucap-dynamics' tests (`crates/dynamics/tests/pinocchio.rs`).

Usage: pinocchio_check.py INPUT.json OUTPUT.json

INPUT: {"model": <Model::description_json>, "points": [{"body": b, "offset": [x, y, z]}, ...],
        "draws": [{"q": [nq], "v": [nv], "a": [nv], "tau": [nv], "q1": [nq]}, ...]}
   (all vectors in simucap's layout; see pinocchio_model.py for the mapping).
OUTPUT: {"pinocchio_version": str, "results": [per draw: {
   "rnea": [nv], "nle": [nv], "M": [nv][nv], "aba": [nv],
   "placements": [nbodies][3]          world position of each body's origin,
   "jacobians": [points][6][nv]        LOCAL_WORLD_ALIGNED frame Jacobians, rows (lin, ang),
   "acc": [points][6]                  classical acceleration (lin, ang), world-aligned, at (q, v, a),
   "jdotv": [points][6]                the same at (q, v, 0): J̇ v,
   "com": [3], "jcom": [3][nv],
   "integrate": [nq]                   integrate(q, v),
   "difference": [nv]                  difference(q, q1) }]}
Exit status 3 when Pinocchio cannot be imported (the Rust test decides whether that is fatal).
"""
import json
import sys

try:
    import numpy as np
    import pinocchio as pin
except ImportError as e:  # pragma: no cover - exercised when the venv lacks pin
    print(f"pinocchio_check.py: cannot import Pinocchio/numpy: {e}", file=sys.stderr)
    sys.exit(3)

sys.path.insert(0, __import__("os").path.dirname(__file__))
from pinocchio_model import RefModel  # noqa: E402

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def main(inp, outp):
    with open(inp) as f:
        spec = json.load(f)
    ref = RefModel(spec["model"])
    frames = [ref.add_point_frame(p["body"], p["offset"], f"point{i}") for i, p in enumerate(spec["points"])]
    model = ref.model
    data = model.createData()
    results = []
    for d in spec["draws"]:
        q = ref.q_to_pin(np.array(d["q"]))
        v = ref.v_to_pin(np.array(d["v"]))
        a = ref.v_to_pin(np.array(d["a"]))
        tau = ref.v_to_pin(np.array(d["tau"]))
        q1 = ref.q_to_pin(np.array(d["q1"]))
        r = {}
        r["rnea"] = ref.v_from_pin(pin.rnea(model, data, q, v, a)).tolist()
        r["nle"] = ref.v_from_pin(pin.nonLinearEffects(model, data, q, v)).tolist()
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T  # Pinocchio fills the upper triangle only
        r["M"] = ref.mat_from_pin(M).tolist()
        r["aba"] = ref.v_from_pin(pin.aba(model, data, q, v, tau)).tolist()
        # Kinematics at (q, v, a).
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        r["placements"] = [data.oMi[ref.joint_of[b]].translation.tolist() for b in range(len(ref.joint_of))]
        pin.computeJointJacobians(model, data, q)
        r["jacobians"] = [ref.cols_from_pin(pin.getFrameJacobian(model, data, fid, LWA)).tolist() for fid in frames]
        r["acc"] = [pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector.tolist() for fid in frames]
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        r["jdotv"] = [pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector.tolist() for fid in frames]
        r["com"] = pin.centerOfMass(model, data, q).tolist()
        r["jcom"] = ref.cols_from_pin(pin.jacobianCenterOfMass(model, data, q)).tolist()
        r["integrate"] = ref.q_from_pin(pin.integrate(model, q, v)).tolist()
        r["difference"] = ref.v_from_pin(pin.difference(model, q, q1)).tolist()
        results.append(r)
    with open(outp, "w") as f:
        json.dump({"pinocchio_version": pin.__version__, "results": results}, f)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2])
