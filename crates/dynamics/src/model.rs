//! The immutable [`Model`] (built once from a [`Body`]) and the preallocated [`Data`] workspace
//! every algorithm writes into (Pinocchio's Model / Data split).
use crate::spatial::{ArticulatedInertia, Force, Motion, RigidInertia, Transform};
use glam::{DMat3, DQuat, DVec3};
use simucap_body::{Body, Pose, Segment, NUM_JOINTS, PARENTS};

/// Number of bodies (one per skeleton joint frame): body `b` is moved by joint `b`.
pub const NB: usize = NUM_JOINTS;
/// Number of spherical joints (every joint but the root's free-flyer).
pub const NJ: usize = NB - 1;
/// Dimension of the configuration `q`: root position (3) + root quaternion (4) + 4 per joint = 99.
pub const NQ: usize = 7 + 4 * NJ;
/// Dimension of the tangent space (velocities, accelerations, torques): 6 + 3 per joint = 75.
pub const NV: usize = 6 + 3 * NJ;

/// Start of body `b`'s joint in `q` (`0` for the root's 7 numbers).
#[inline(always)]
pub const fn idx_q(b: usize) -> usize {
    if b == 0 {
        0
    } else {
        7 + 4 * (b - 1)
    }
}

/// Start of body `b`'s joint in `v` (`0` for the root's 6 numbers).
#[inline(always)]
pub const fn idx_v(b: usize) -> usize {
    if b == 0 {
        0
    } else {
        6 + 3 * (b - 1)
    }
}

/// Standard gravity, m/s², along −y (the project's world is y-up).
pub const GRAVITY: DVec3 = DVec3::new(0.0, -9.81, 0.0);

/// The rigid multibody: floating base (body 0, the pelvis) and 23 spherical joints in the skeleton's
/// joint order ([`simucap_body::Joint`]; parents precede children, which is all Featherstone's
/// recursions need — no depth-first renumbering).
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Parent body of each body; `parents[0]` (the root, whose parent is the world) is `0` and unused.
    pub parents: [usize; NB],
    /// Joint placement: origin of body `b`'s joint frame in its parent's frame, metres (the skeleton
    /// offset; the joint frame is aligned with the parent at q = identity). `placements[0]` is zero:
    /// the root's placement is entirely in `q`.
    pub placements: [DVec3; NB],
    /// Spatial inertia of each body about its joint frame's origin.
    pub inertias: [RigidInertia; NB],
    /// Gravity in the world frame, m/s² (default [`GRAVITY`]).
    pub gravity: DVec3,
    /// Total mass, kg.
    pub total_mass: f64,
    /// Number of joints between the root and body `b` (root: 0).
    pub depth: [usize; NB],
}

/// What the body crate's `Segment::inertia` is (principal moments as a `Vec3`, or a full symmetric
/// `Mat3`): the one place that reads it.
trait SegmentInertia {
    fn to_dmat3(&self) -> DMat3;
}

impl SegmentInertia for glam::Vec3 {
    fn to_dmat3(&self) -> DMat3 {
        DMat3::from_diagonal(self.as_dvec3())
    }
}

impl SegmentInertia for glam::Mat3 {
    fn to_dmat3(&self) -> DMat3 {
        self.as_dmat3()
    }
}

/// A body segment's inertial parameters (f32, about its centre of mass) as a spatial inertia about
/// the joint frame's origin (f64). The inertia tensor is symmetrised (`(I + Iᵀ)/2`): a tensor
/// rotated in f32 (`R D Rᵀ`) is symmetric only to ~1e-7 relative, and an asymmetric tensor would make
/// M(q) asymmetric and disagree with references that store a symmetric tensor (Pinocchio).
pub fn segment_inertia(seg: &Segment) -> RigidInertia {
    let i = seg.inertia.to_dmat3();
    RigidInertia::from_com(
        f64::from(seg.mass),
        seg.com.as_dvec3(),
        (i + i.transpose()) * 0.5,
    )
}

impl Model {
    /// The model of `body`: free-flyer root + 23 spherical joints, placements from the skeleton
    /// offsets, inertias from the segments, gravity (0, −9.81, 0).
    pub fn from_body(body: &Body) -> Model {
        let mut parents = [0usize; NB];
        let mut placements = [DVec3::ZERO; NB];
        let mut inertias = [RigidInertia::ZERO; NB];
        let mut depth = [0usize; NB];
        for b in 0..NB {
            if b > 0 {
                // PARENTS[b] is Some and < b for every b > 0 (checked by the body crate's tests).
                parents[b] = PARENTS[b].unwrap_or(0);
                placements[b] = body.offsets[b].as_dvec3();
                depth[b] = depth[parents[b]] + 1;
            }
            inertias[b] = segment_inertia(&body.segments[b]);
        }
        let total_mass = inertias.iter().map(|i| i.mass).sum();
        Model {
            parents,
            placements,
            inertias,
            gravity: GRAVITY,
            total_mass,
            depth,
        }
    }

    /// The rest configuration: identity rotations, root at the skeleton's rest position
    /// (`body.offsets[0]`, kept here as the root placement of the neutral pose).
    pub fn neutral(&self, root: DVec3) -> [f64; NQ] {
        let mut q = [0.0; NQ];
        q[0] = root.x;
        q[1] = root.y;
        q[2] = root.z;
        for b in 0..NB {
            q[idx_q(b) + if b == 0 { 6 } else { 3 }] = 1.0;
        }
        q
    }

    /// Configuration of a body [`Pose`] (root position, root global rotation, local joint rotations).
    pub fn q_from_pose(&self, pose: &Pose) -> [f64; NQ] {
        let mut q = [0.0; NQ];
        q[0] = f64::from(pose.root.x);
        q[1] = f64::from(pose.root.y);
        q[2] = f64::from(pose.root.z);
        for b in 0..NB {
            let r = pose.local[b].as_dquat().normalize();
            let i = idx_q(b) + if b == 0 { 3 } else { 0 };
            q[i] = r.x;
            q[i + 1] = r.y;
            q[i + 2] = r.z;
            q[i + 3] = r.w;
        }
        q
    }
}

/// Quaternion of body `b`'s joint in `q` (x, y, z, w order).
#[inline(always)]
pub fn joint_quat(q: &[f64; NQ], b: usize) -> DQuat {
    let i = idx_q(b) + if b == 0 { 3 } else { 0 };
    DQuat::from_xyzw(q[i], q[i + 1], q[i + 2], q[i + 3])
}

/// The 3-vector at `v[i..i + 3]`.
#[inline(always)]
pub(crate) fn v3(v: &[f64; NV], i: usize) -> DVec3 {
    DVec3::new(v[i], v[i + 1], v[i + 2])
}

/// Write a 3-vector to `v[i..i + 3]`.
#[inline(always)]
pub(crate) fn set3(v: &mut [f64; NV], i: usize, x: DVec3) {
    v[i] = x.x;
    v[i + 1] = x.y;
    v[i + 2] = x.z;
}

/// Preallocated workspace and results of the algorithms. Build it once with [`Data::new`]; no
/// algorithm allocates. Each field says which algorithm writes it. Body quantities (`Motion`,
/// `Force`) are in the body's own joint frame at its origin unless the name starts with `o`
/// (world frame).
#[derive(Clone, Debug)]
pub struct Data {
    /// Placement of each body's joint frame in its parent's frame (root: in the world). Written by
    /// every algorithm (it is the first step of all of them).
    pub li_mi: [Transform; NB],
    /// Placement of each body in the world. Written by the `forward_kinematics*` functions and
    /// [`crate::compute_all_terms`] (not by RNEA, CRBA or ABA).
    pub o_mi: [Transform; NB],
    /// Placement of each body in the root's frame. Written by CRBA.
    pub r_mi: [Transform; NB],
    /// Spatial velocity of each body (body frame). Written by `forward_kinematics_v(a)`, RNEA, ABA.
    pub v: [Motion; NB],
    /// Spatial acceleration of each body (body frame, without gravity). Written by
    /// `forward_kinematics_va` (with q̈ = 0 by `forward_kinematics_v`: the velocity-product bias).
    pub a: [Motion; NB],
    /// Spatial acceleration of each body including the fictitious upward gravity acceleration
    /// (Featherstone's `a_0 = −g` trick). Written by RNEA and ABA.
    pub a_gf: [Motion; NB],
    /// RNEA: spatial force transmitted to each body across its joint (body frame).
    pub f: [Force; NB],
    /// RNEA result: generalised forces τ (NV). Root entries: force (3) then moment (3), root frame.
    pub tau: [f64; NV],
    /// [`crate::nonlinear_effects`] result: bias forces h(q, v) = C(q, v) v + g(q) (NV).
    pub nle: [f64; NV],
    /// CRBA result: joint-space inertia matrix M(q), NV × NV, row-major, both triangles filled.
    /// Entries coupling joints that do not support one another (e.g. the two legs) are structural
    /// zeros that CRBA never writes: read it, copy it, but do not write into it.
    pub m: Box<[[f64; NV]; NV]>,
    /// ABA result: generalised accelerations q̈ (NV).
    pub ddq: [f64; NV],
    /// CRBA: composite-rigid-body inertia of each body's subtree (root frame).
    pub ycrb: [RigidInertia; NB],
    /// ABA: articulated-body inertia of each body (body frame).
    pub ia: [ArticulatedInertia; NB],
    /// ABA: articulated bias force of each body (body frame).
    pub pa: [Force; NB],
    /// ABA: `D⁻¹` of each spherical joint (3×3; index 0 unused).
    pub dinv: [DMat3; NB],
    /// ABA: `u = τ − Sᵀ pA` of each spherical joint (index 0 unused).
    pub u: [DVec3; NB],
    /// ABA: velocity-product acceleration `c = v × vJ` of each body.
    pub c: [Motion; NB],
    /// Centre of mass in the world, m. Written by [`crate::center_of_mass`] and
    /// [`crate::jacobian_center_of_mass`].
    pub com: DVec3,
    /// Mass-weighted world position sum of each subtree (Σ m c), used for the CoM Jacobian.
    pub subtree_mc: [DVec3; NB],
    /// Mass of each subtree, kg.
    pub subtree_mass: [f64; NB],
}

impl Data {
    /// A workspace sized for `model` (the only allocation: the boxed mass matrix).
    pub fn new(model: &Model) -> Data {
        let _ = model;
        Data {
            li_mi: [Transform::IDENTITY; NB],
            o_mi: [Transform::IDENTITY; NB],
            r_mi: [Transform::IDENTITY; NB],
            v: [Motion::ZERO; NB],
            a: [Motion::ZERO; NB],
            a_gf: [Motion::ZERO; NB],
            f: [Force::ZERO; NB],
            tau: [0.0; NV],
            nle: [0.0; NV],
            m: Box::new([[0.0; NV]; NV]),
            ddq: [0.0; NV],
            ycrb: [RigidInertia::ZERO; NB],
            ia: [ArticulatedInertia::ZERO; NB],
            pa: [Force::ZERO; NB],
            dinv: [DMat3::ZERO; NB],
            u: [DVec3::ZERO; NB],
            c: [Motion::ZERO; NB],
            com: DVec3::ZERO,
            subtree_mc: [DVec3::ZERO; NB],
            subtree_mass: [0.0; NB],
        }
    }
}

/// Joint placements `li_mi` from `q` (the first step of every algorithm; Featherstone §4.4,
/// `X_J` of a spherical joint is a pure rotation, the free-flyer's a full placement).
#[inline(always)]
pub(crate) fn joint_placements(model: &Model, data: &mut Data, q: &[f64; NQ]) {
    data.li_mi[0] = Transform {
        rot: DMat3::from_quat(joint_quat(q, 0)),
        trans: DVec3::new(q[0], q[1], q[2]),
    };
    for b in 1..NB {
        data.li_mi[b] = Transform {
            rot: DMat3::from_quat(joint_quat(q, b)),
            trans: model.placements[b],
        };
    }
}
