"""Build simucap's body model in Pinocchio from the JSON that `simucap-dynamics` exports
(`Model::description_json`), and map vectors between simucap's layout and Pinocchio's.

simucap numbers bodies in SMPL joint order (parents precede children, but the order is not
depth-first). Pinocchio needs joints added in depth-first order, or its CRBA is silently wrong
(STACK.md), so the joints are added depth-first and `q` / `v` are permuted at the edges:
simucap body b  <->  Pinocchio joint `joint_of[b]`. Both use quaternions (x, y, z, w), free-flyer
velocities in the local frame and spherical-joint angular velocities in the child frame, so only the
order of the blocks differs.
"""
import json

import numpy as np
import pinocchio as pin


class RefModel:
    def __init__(self, desc):
        self.desc = desc
        parents = desc["parents"]
        nb = desc["nbodies"]
        children = [[] for _ in range(nb)]
        for b in range(1, nb):
            children[parents[b]].append(b)
        order = []
        stack = [0]
        while stack:
            b = stack.pop()
            order.append(b)
            stack.extend(reversed(children[b]))
        self.order = order  # depth-first, children in index order
        m = pin.Model()
        m.gravity = pin.Motion(np.array(desc["gravity"], dtype=float), np.zeros(3))
        self.joint_of = [0] * nb
        for b in order:
            if b == 0:
                jid = m.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), desc["names"][0])
            else:
                placement = pin.SE3(np.eye(3), np.array(desc["placements"][b], dtype=float))
                jid = m.addJoint(self.joint_of[parents[b]], pin.JointModelSpherical(), placement, desc["names"][b])
            self.joint_of[b] = jid
            i3 = np.array(desc["inertias"][b], dtype=float)
            i3 = 0.5 * (i3 + i3.T)  # exact symmetry (the export is symmetric to rounding)
            inertia = pin.Inertia(float(desc["masses"][b]), np.array(desc["coms"][b], dtype=float), i3)
            m.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        self.model = m
        self.nq, self.nv = m.nq, m.nv
        assert self.nq == desc["nq"] and self.nv == desc["nv"], (self.nq, self.nv)
        # Index maps: ours -> Pinocchio's, for q and for v.
        qmap = np.zeros(self.nq, dtype=int)
        vmap = np.zeros(self.nv, dtype=int)
        for b in range(nb):
            j = m.joints[self.joint_of[b]]
            oq, ov = (0, 0) if b == 0 else (7 + 4 * (b - 1), 6 + 3 * (b - 1))
            qmap[oq : oq + j.nq] = np.arange(j.idx_q, j.idx_q + j.nq)
            vmap[ov : ov + j.nv] = np.arange(j.idx_v, j.idx_v + j.nv)
        self.qmap, self.vmap = qmap, vmap

    def q_to_pin(self, q):
        out = np.zeros(self.nq)
        out[self.qmap] = q
        return out

    def v_to_pin(self, v):
        out = np.zeros(self.nv)
        out[self.vmap] = v
        return out

    def v_from_pin(self, v):
        return np.asarray(v)[self.vmap]

    def q_from_pin(self, q):
        return np.asarray(q)[self.qmap]

    def cols_from_pin(self, mat):
        """Reorder the columns of a (rows x nv) matrix into our v order."""
        return np.asarray(mat)[:, self.vmap]

    def mat_from_pin(self, mat):
        mat = np.asarray(mat)
        return mat[np.ix_(self.vmap, self.vmap)]

    def add_point_frame(self, body, offset, name):
        """A frame on `body` at `offset` (body frame, axes parallel to the body's)."""
        jid = self.joint_of[body]
        frame = pin.Frame(name, jid, 0, pin.SE3(np.eye(3), np.array(offset, dtype=float)), pin.FrameType.OP_FRAME)
        return self.model.addFrame(frame)


def load(path):
    with open(path) as f:
        return json.load(f)
