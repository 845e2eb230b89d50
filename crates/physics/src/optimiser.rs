//! The per-frame physics optimiser: `(kinematic estimate, simulated state) => (physical pose,
//! contact forces, next state)`. See the crate docs for the formulation; each stage below names the
//! equation it implements.
use crate::config::PhysicsConfig;
use crate::contact::{contact_points, ContactPoint, Foot};
use crate::dense::{axpy, backward_solve, cholesky_in_place, dot, forward_solve};
use crate::qp::{lam, res, BoxRow, ContactQp, NP, NP_FOOT, NRES, NX, NZ};
use crate::PhysicsError;
use glam::{DMat3, DQuat, DVec3, Quat, Vec3};
use simucap_body::{forward_kinematics, Body, Joint, Pose, NUM_JOINTS};
use simucap_dynamics::{
    compute_all_terms, frame_classical_acceleration, frame_jacobian, frame_velocity, idx_v,
    integrate, joint_quat, point_jacobian, Data, Model, NB, NQ, NV,
};
use std::time::{Duration, Instant};

/// Rows of the equality block `P q̈ = ζ` of the condensation: 6 unactuated root rows + 2 × 6 foot
/// frame rows.
const NE: usize = 6 + NZ;
/// Number of λ̃ variables.
const NL: usize = 3 * NP;

/// What the pose networks, the velocity network and the contact network estimated for one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KinematicFrame {
    /// Local joint rotations (joint → parent; the root's is global), [`Joint`] order.
    pub local: [Quat; NUM_JOINTS],
    /// Predicted joint velocities in the world frame, m/s ([`Joint`] order).
    pub joint_velocity: [Vec3; NUM_JOINTS],
    /// Foot contact probabilities, `[left, right]`, in [0, 1].
    pub contact: [f32; 2],
}

impl KinematicFrame {
    /// A frame holding `pose`'s rotations still, both feet in contact.
    pub fn still(pose: &Pose) -> KinematicFrame {
        KinematicFrame {
            local: pose.local,
            joint_velocity: [Vec3::ZERO; NUM_JOINTS],
            contact: [1.0, 1.0],
        }
    }
}

/// How the frame's output was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum StepStatus {
    /// The full QP (with no-slide and no-penetration bounds) was solved.
    #[default]
    Solved,
    /// The full QP failed; the QP without the no-slide / no-penetration bounds was solved.
    Relaxed,
    /// Both QPs failed (or the result was unhealthy): the kinematic pose was output and the simulated
    /// state was reset to it.
    Kinematic,
}

/// One contact point's result.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ContactOutput {
    /// World position of the point at the start of the step, m.
    pub position: Vec3,
    /// Contact force on the body (world), N. Zero when not active.
    pub force: Vec3,
    /// Whether the point could carry force this frame (contact probability and height).
    pub active: bool,
}

/// Result of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput {
    /// The simulated pose after the step: local rotations and root position.
    pub pose: Pose,
    /// Root linear velocity (world), m/s.
    pub root_velocity: Vec3,
    /// Per contact point ([`crate::contact_points`] order: left heel medial, left heel lateral, left
    /// toe medial, left toe lateral, then the right foot).
    pub contacts: [ContactOutput; NP],
    pub status: StepStatus,
    /// Whether the simulated state was reset this frame (kinematic fallback or unhealthy state).
    pub reset: bool,
    /// Clarabel iterations (all solves of the frame).
    pub qp_iterations: u32,
    /// Wall time of the QP solves (diagnostic only; nothing depends on it).
    pub qp_time: Duration,
    /// Wall time of the dynamics terms, PD targets and the condensation into the reduced QP
    /// (diagnostic only).
    pub prepare_time: Duration,
    /// Wall time of the whole step (diagnostic only).
    pub step_time: Duration,
    /// `‖M_u q̈ + h_u − (J_cᵀ λ)_u − r‖`, N: numerical residual of the floating-base rows of the
    /// equation of motion (with the residual wrench `r`).
    pub eom_residual: f64,
    /// Residual root force (root frame), N: what the root rows needed beyond gravity and contact
    /// (PIP's root "torque"; zero in flight). Its size says how far from physical the frame was.
    pub residual_force: Vec3,
    /// Residual root moment (root frame), N·m.
    pub residual_moment: Vec3,
}

/// Counters of everything that went wrong (MuJoCo-style warnings: counted, never propagated).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Health {
    /// Frames stepped.
    pub frames: u64,
    /// Frames whose full QP failed (not solved, non-finite, or an unhealthy result).
    pub qp_failures: u64,
    /// Frames solved by the relaxed QP.
    pub relaxed_solves: u64,
    /// Frames that fell back to the kinematic pose.
    pub kinematic_fallbacks: u64,
    /// Resets of the simulated state (kinematic fallbacks and unhealthy states after a step).
    pub state_resets: u64,
    /// Input values replaced because they were not finite (or a zero quaternion).
    pub bad_inputs: u64,
    /// Input values clamped into range (speeds, contact probabilities).
    pub clamped_inputs: u64,
    /// QP solves where the dense interior-point solver did not converge (or its solution failed the
    /// q̈ health checks) and Clarabel solved the QP again.
    pub dense_fallbacks: u64,
}

/// H, B columns, C_w, c_w as assembled (tests compare the reduction against them).
#[cfg(test)]
type RawCopies = ([[f64; NV]; NV], [[f64; NV]; NZ], [[f64; NZ]; NZ], [f64; NZ]);

/// Preallocated per-frame workspace (boxed once: about 180 KB).
struct Work {
    /// World-aligned linear Jacobian of every joint origin (3 × NV each).
    jp: [[[f64; NV]; 3]; NB],
    /// World-aligned frame Jacobian of each ankle (6 × NV: linear, angular).
    jf: [[[f64; NV]; 6]; 2],
    /// Hessian of the q̈ objective (lower triangle), then its Cholesky factor L.
    h: [[f64; NV]; NV],
    /// Gradient of the q̈ objective at q̈ = 0.
    g: [f64; NV],
    /// Rows of `P = [M_u; J_L; J_R]`, then `Y = L⁻¹ Pᵀ` (row i = column i of Y).
    y: [[f64; NV]; NE],
    /// Columns of `B` (coupling q̈ – foot wrench through the torque term), then `R_w = L⁻¹ B`.
    rw: [[f64; NV]; NZ],
    /// `r0 = L⁻¹ g`.
    r0: [f64; NV],
    /// `Q = Y L_S⁻ᵀ` (orthonormal columns), stored by columns.
    qc: [[f64; NV]; NE],
    /// `S = Y Yᵀ`, then its Cholesky factor `L_S`.
    ls: [[f64; NE]; NE],
    /// `T = L_S⁻¹`.
    t: [[f64; NE]; NE],
    /// `Qᵀ R_w`.
    qr: [[f64; NZ]; NE],
    /// `Qᵀ r0`.
    qr0: [f64; NE],
    /// Reduced Hessian block of the foot wrench: `C_w − R_wᵀ R_w`.
    dw: [[f64; NZ]; NZ],
    /// Reduced gradient of the foot wrench.
    dwv: [f64; NZ],
    /// `A_η` (NE × NX): `η = A_η x + η0`.
    aeta: [[f64; NX]; NE],
    eta0: [f64; NE],
    /// Γ: foot wrenches from the scaled point forces (12 × 24).
    gamma: [[f64; NL]; NZ],
    /// Desired accelerations of the rotational DoFs (eq. 10), index = DoF.
    d_ang: [f64; NV],
    /// Positional PD targets minus `J̇ v` per joint (eq. 11).
    e_pos: [DVec3; NB],
    ddq: [f64; NV],
    u: [f64; NV],
    r: [f64; NV],
    vnew: [f64; NV],
    vdt: [f64; NV],
    qnew: [f64; NQ],
    // Contact points at the start of the step (world).
    p_world: [DVec3; NP],
    p_vel: [DVec3; NP],
    p_jdv: [DVec3; NP],
    p_lever: [DVec3; NP],
    /// Labelled contact (probability and height): may carry force and must not slide.
    labelled: [bool; NP],
    /// Residual root wrench of the last solve (force, moment; root frame), N and N·m.
    residual: [f64; NRES],
    /// May carry force: labelled, or touching the floor.
    active: [bool; NP],
    force: [DVec3; NP],
    /// Copies of H, B, C_w, c_w before the condensation overwrites them (tests only).
    #[cfg(test)]
    raw: Box<RawCopies>,
}

impl Work {
    fn new() -> Box<Work> {
        Box::new(Work {
            jp: [[[0.0; NV]; 3]; NB],
            jf: [[[0.0; NV]; 6]; 2],
            h: [[0.0; NV]; NV],
            g: [0.0; NV],
            y: [[0.0; NV]; NE],
            rw: [[0.0; NV]; NZ],
            r0: [0.0; NV],
            qc: [[0.0; NV]; NE],
            ls: [[0.0; NE]; NE],
            t: [[0.0; NE]; NE],
            qr: [[0.0; NZ]; NE],
            qr0: [0.0; NE],
            dw: [[0.0; NZ]; NZ],
            dwv: [0.0; NZ],
            aeta: [[0.0; NX]; NE],
            eta0: [0.0; NE],
            gamma: [[0.0; NL]; NZ],
            d_ang: [0.0; NV],
            e_pos: [DVec3::ZERO; NB],
            ddq: [0.0; NV],
            u: [0.0; NV],
            r: [0.0; NV],
            vnew: [0.0; NV],
            vdt: [0.0; NV],
            qnew: [0.0; NQ],
            p_world: [DVec3::ZERO; NP],
            p_vel: [DVec3::ZERO; NP],
            p_jdv: [DVec3::ZERO; NP],
            p_lever: [DVec3::ZERO; NP],
            labelled: [false; NP],
            residual: [0.0; NRES],
            active: [false; NP],
            force: [DVec3::ZERO; NP],
            #[cfg(test)]
            raw: Box::new(([[0.0; NV]; NV], [[0.0; NV]; NZ], [[0.0; NZ]; NZ], [0.0; NZ])),
        })
    }
}

/// Sparsity of the tree: DoF index lists per body, ascending.
struct Sparsity {
    /// DoFs that move body b (root, ancestors, itself): the non-zero columns of its Jacobian.
    support: [[u8; NV]; NB],
    support_len: [usize; NB],
    /// DoFs whose body is an ancestor, b itself or a descendant (plus the root's): the non-zero
    /// columns of M's rows of body b.
    related: [[u8; NV]; NB],
    related_len: [usize; NB],
}

impl Sparsity {
    fn new(model: &Model) -> Sparsity {
        let is_ancestor = |a: usize, mut b: usize| {
            // a is an ancestor of (or equal to) b
            loop {
                if a == b {
                    return true;
                }
                if b == 0 {
                    return false;
                }
                b = model.parents[b];
            }
        };
        let mut s = Sparsity {
            support: [[0; NV]; NB],
            support_len: [0; NB],
            related: [[0; NV]; NB],
            related_len: [0; NB],
        };
        for b in 0..NB {
            let (mut ns, mut nr) = (0, 0);
            for k in 0..6 {
                s.support[b][ns] = k as u8;
                s.related[b][nr] = k as u8;
                ns += 1;
                nr += 1;
            }
            for c in 1..NB {
                let anc = is_ancestor(c, b);
                let rel = anc || is_ancestor(b, c);
                for k in 0..3 {
                    let dof = (idx_v(c) + k) as u8;
                    if anc {
                        s.support[b][ns] = dof;
                        ns += 1;
                    }
                    if rel {
                        s.related[b][nr] = dof;
                        nr += 1;
                    }
                }
            }
            s.support_len[b] = ns;
            s.related_len[b] = nr;
        }
        s
    }

    fn support(&self, b: usize) -> &[u8] {
        &self.support[b][..self.support_len[b]]
    }

    fn related(&self, b: usize) -> &[u8] {
        &self.related[b][..self.related_len[b]]
    }
}

/// Body (joint) moved by DoF `k`.
#[inline(always)]
fn body_of_dof(k: usize) -> usize {
    if k < 6 {
        0
    } else {
        1 + (k - 6) / 3
    }
}

/// Rotation vector of a unit quaternion, angle in [0, π] (the manifold error `log(q⁻¹ q_ref)`).
#[inline]
fn quat_log(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let xyz = DVec3::new(q.x, q.y, q.z);
    let s = xyz.length();
    if s < 1e-9 {
        return xyz * 2.0;
    }
    xyz * (2.0 * s.atan2(q.w) / s)
}

#[inline(always)]
fn skew(a: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, a.z, -a.y),
        DVec3::new(-a.z, 0.0, a.x),
        DVec3::new(a.y, -a.x, 0.0),
    )
}

/// The physics optimiser (one per tracked person). Construction allocates; [`PhysicsOptimiser::step`]
/// does not (see the crate docs for what Clarabel does inside its solve).
pub struct PhysicsOptimiser {
    cfg: PhysicsConfig,
    body: Body,
    model: Model,
    data: Data,
    points: [ContactPoint; NP],
    sparsity: Box<Sparsity>,
    /// Simulated configuration and velocity.
    q: [f64; NQ],
    v: [f64; NV],
    /// Last sanitised kinematic frame (replaces non-finite inputs).
    reference: KinematicFrame,
    last_good_root: DVec3,
    /// Force scale σ: λ = σ λ̃ (a quarter of the body weight per unit), for a well-scaled QP.
    sigma: f64,
    qp: ContactQp,
    w: Box<Work>,
    out: StepOutput,
    health: Health,
}

impl std::fmt::Debug for PhysicsOptimiser {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhysicsOptimiser")
            .field("cfg", &self.cfg)
            .field("health", &self.health)
            .finish_non_exhaustive()
    }
}

impl PhysicsOptimiser {
    /// An optimiser for `body`, its state at rest with the feet on the floor (`config.floor_height`).
    pub fn new(body: &Body, config: PhysicsConfig) -> Result<PhysicsOptimiser, PhysicsError> {
        config.validate()?;
        let model = Model::from_body(body);
        let data = Data::new(&model);
        let points = contact_points(body, config.foot_half_width);
        let sparsity = Box::new(Sparsity::new(&model));
        let root = body.offsets[0].as_dvec3() + DVec3::Y * config.floor_height;
        let q = model.neutral(root);
        let sigma = (model.total_mass * model.gravity.length() / 4.0).max(1.0);
        let mut qp = ContactQp::new(
            config.mu,
            config.qp_max_iter,
            config.qp_tolerance,
            config.qp_refinement,
        )?;
        qp.set_solver(config.qp_solver);
        let pose = Pose::rest(root.as_vec3());
        let reference = KinematicFrame::still(&pose);
        let out = StepOutput {
            pose,
            root_velocity: Vec3::ZERO,
            contacts: [ContactOutput::default(); NP],
            status: StepStatus::Solved,
            reset: false,
            qp_iterations: 0,
            qp_time: Duration::ZERO,
            prepare_time: Duration::ZERO,
            step_time: Duration::ZERO,
            eom_residual: 0.0,
            residual_force: Vec3::ZERO,
            residual_moment: Vec3::ZERO,
        };
        Ok(PhysicsOptimiser {
            cfg: config,
            body: body.clone(),
            model,
            data,
            points,
            sparsity,
            q,
            v: [0.0; NV],
            reference,
            last_good_root: root,
            sigma,
            qp,
            w: Work::new(),
            out,
            health: Health::default(),
        })
    }

    /// The parameters.
    pub fn config(&self) -> &PhysicsConfig {
        &self.cfg
    }

    /// Change the floor height (a calibration result), m.
    pub fn set_floor_height(&mut self, y: f64) {
        if y.is_finite() {
            self.cfg.floor_height = y;
        }
    }

    /// The dynamics model (masses, placements).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The contact points (QP order).
    pub fn contact_points(&self) -> &[ContactPoint; NP] {
        &self.points
    }

    /// The counters.
    pub fn health(&self) -> &Health {
        &self.health
    }

    /// The last step's output.
    pub fn output(&self) -> &StepOutput {
        &self.out
    }

    /// Simulated configuration `q` (NQ = 99, layout of `simucap_dynamics`).
    pub fn q(&self) -> &[f64; NQ] {
        &self.q
    }

    /// Simulated velocity `v` (NV = 75, layout of `simucap_dynamics`).
    pub fn v(&self) -> &[f64; NV] {
        &self.v
    }

    /// Reset the simulated state to `pose` with root velocity `root_velocity` (world, m/s) and
    /// joint velocities zero. Non-finite values are replaced (identity rotations, zero velocity).
    pub fn reset(&mut self, pose: &Pose, root_velocity: Vec3) {
        let mut p = *pose;
        for r in p.local.iter_mut() {
            *r = sanitize_quat(*r).unwrap_or(Quat::IDENTITY);
        }
        if !p.root.is_finite() {
            p.root = self.last_good_root.as_vec3();
        }
        self.q = self.model.q_from_pose(&p);
        self.v = [0.0; NV];
        let rv = if root_velocity.is_finite() {
            root_velocity.as_dvec3()
        } else {
            DVec3::ZERO
        };
        let lin = joint_quat(&self.q, 0).inverse() * rv;
        self.v[0] = lin.x;
        self.v[1] = lin.y;
        self.v[2] = lin.z;
        self.last_good_root = p.root.as_dvec3();
        self.reference.local = p.local;
        self.write_pose_output();
    }

    /// One physics step (1/60 s by default): `(frame, state) => (output, next state)`.
    pub fn step(&mut self, frame: &KinematicFrame) -> &StepOutput {
        let t_step = Instant::now();
        self.health.frames += 1;
        self.sanitize(frame);
        self.out.reset = false;
        self.out.qp_iterations = 0;
        self.out.qp_time = Duration::ZERO;
        self.out.eom_residual = 0.0;

        let mut solved = false;
        let t_prep = Instant::now();
        let prepared = self.prepare();
        self.out.prepare_time = t_prep.elapsed();
        if prepared {
            if self.solve_qp(false) {
                self.out.status = StepStatus::Solved;
                solved = true;
            } else {
                self.health.qp_failures += 1;
                if self.solve_qp(true) {
                    self.health.relaxed_solves += 1;
                    self.out.status = StepStatus::Relaxed;
                    solved = true;
                }
            }
        } else {
            // Non-SPD Hessian or non-finite reduction: the QP could not even be posed.
            self.health.qp_failures += 1;
        }
        if solved {
            self.integrate_state();
        } else {
            self.kinematic_fallback();
        }
        self.out.step_time = t_step.elapsed();
        &self.out
    }

    /// Replace non-finite inputs by the last good ones; clamp speeds and probabilities.
    fn sanitize(&mut self, f: &KinematicFrame) {
        for j in 0..NUM_JOINTS {
            match sanitize_quat(f.local[j]) {
                Some(r) => self.reference.local[j] = r,
                None => self.health.bad_inputs += 1,
            }
            let v = f.joint_velocity[j];
            if v.is_finite() {
                let s = v.length();
                let m = self.cfg.max_reference_speed as f32;
                if s > m {
                    self.health.clamped_inputs += 1;
                    self.reference.joint_velocity[j] = v * (m / s);
                } else {
                    self.reference.joint_velocity[j] = v;
                }
            } else {
                self.health.bad_inputs += 1;
                self.reference.joint_velocity[j] = Vec3::ZERO;
            }
        }
        for k in 0..2 {
            let c = f.contact[k];
            if c.is_finite() {
                if !(0.0..=1.0).contains(&c) {
                    self.health.clamped_inputs += 1;
                }
                self.reference.contact[k] = c.clamp(0.0, 1.0);
            } else {
                self.health.bad_inputs += 1;
                self.reference.contact[k] = 0.0;
            }
        }
    }

    /// Dynamics terms, PD targets, condensation and the reduced QP data. Returns `false` when the
    /// Hessian or the Schur complement is not positive definite (or anything is non-finite).
    fn prepare(&mut self) -> bool {
        let cfg = self.cfg;
        let (model, data, w, sp) = (&self.model, &mut self.data, &mut *self.w, &*self.sparsity);
        let (q, v) = (&self.q, &self.v);

        // (q, v) => M (CRBA), h (RNEA with q̈ = 0), placements, velocities, J̇v bias (eq. 9 terms).
        compute_all_terms(model, data, q, v);
        for b in 0..NB {
            point_jacobian(model, data, Joint::ALL[b], DVec3::ZERO, &mut w.jp[b]);
        }
        for f in 0..2 {
            let ankle = if f == 0 { Foot::Left } else { Foot::Right }.ankle();
            frame_jacobian(model, data, ankle, DVec3::ZERO, &mut w.jf[f]);
        }
        let m = &*data.m;
        let h = &data.nle;

        // Eq. 10 (dual PD, angular half): q̈_des = kp log(q⁻¹ q_ref) − kd θ̇ for the root orientation
        // and every spherical joint, in the joint's own frame (where its velocity lives).
        let g = cfg.gains;
        for b in 0..NB {
            let cur = joint_quat(q, b);
            let target = self.reference.local[b].as_dquat();
            let err = quat_log(cur.conjugate() * target);
            let iv = if b == 0 { 3 } else { idx_v(b) };
            for k in 0..3 {
                w.d_ang[iv + k] = g.kp_angular * err[k] - g.kd_angular * v[iv + k];
            }
        }
        // Eq. 11 (positional half), PIP's form: r_ref = r + v̂ dt, so r̈_des = kp v̂ dt − kd ṙ;
        // the residual is J q̈ − (r̈_des − J̇ v).
        for b in 0..NB {
            let joint = Joint::ALL[b];
            let rd = frame_velocity(data, joint, DVec3::ZERO).lin;
            let jdv = frame_classical_acceleration(data, joint, DVec3::ZERO).lin;
            let vref = self.reference.joint_velocity[b].as_dvec3();
            let target = vref * (g.kp_positional * cfg.dt) - rd * g.kd_positional;
            w.e_pos[b] = target - jdv;
        }

        // Objective in q̈ (lower triangle of H, gradient g):
        //   ½ w_a ‖q̈_rot − q̈_des‖² + ½ w_p Σ_j ‖J_j q̈ − e_j‖² + ½ w_τ ‖S_a (M q̈ + h − J_fᵀ w)‖²
        // (the wrench part of the torque term is carried separately in B, C_w, c_w).
        let wt = cfg.weights;
        for row in w.h.iter_mut() {
            row.fill(0.0);
        }
        w.g.fill(0.0);
        for k in 3..NV {
            w.h[k][k] += wt.angular;
            w.g[k] -= wt.angular * w.d_ang[k];
        }
        for b in 0..NB {
            let s = sp.support(b);
            for r in 0..3 {
                let jr = &w.jp[b][r];
                let e = w.e_pos[b][r];
                for (ia, &a) in s.iter().enumerate() {
                    let a = a as usize;
                    let ja = wt.positional * jr[a];
                    if ja == 0.0 {
                        continue;
                    }
                    w.g[a] -= ja * e;
                    let ha = &mut w.h[a];
                    for &c in &s[..=ia] {
                        ha[c as usize] += ja * jr[c as usize];
                    }
                }
            }
        }
        if wt.torque > 0.0 {
            for k in 6..NV {
                let s = sp.related(body_of_dof(k));
                let mk = &m[k];
                for (ia, &a) in s.iter().enumerate() {
                    let a = a as usize;
                    let ma = wt.torque * mk[a];
                    w.g[a] += ma * h[k];
                    let ha = &mut w.h[a];
                    for &c in &s[..=ia] {
                        ha[c as usize] += ma * mk[c as usize];
                    }
                }
            }
        }
        // B columns (75 × 12): −w_τ M S_aᵀ S_a J_fᵀ; C_w = w_τ J_f S_aᵀ S_a J_fᵀ; c_w = −w_τ J_f S_a h.
        for c in 0..NZ {
            w.rw[c].fill(0.0);
        }
        for f in 0..2 {
            let ankle = if f == 0 { Joint::LAnkle } else { Joint::RAnkle }.index();
            for &k in sp.support(ankle).iter().filter(|&&k| k >= 6) {
                let k = k as usize;
                for rr in 0..6 {
                    let jk = w.jf[f][rr][k];
                    if jk != 0.0 {
                        axpy(-wt.torque * jk, &m[k], &mut w.rw[6 * f + rr]);
                    }
                }
            }
        }
        for c in 0..NZ {
            let (fc, rc) = (c / 6, c % 6);
            let mut cv = 0.0;
            for k in 6..NV {
                cv += w.jf[fc][rc][k] * h[k];
            }
            w.dwv[c] = -wt.torque * cv;
            for d in 0..=c {
                let (fd, rd) = (d / 6, d % 6);
                let s = wt.torque * dot(&w.jf[fc][rc][6..], &w.jf[fd][rd][6..]);
                w.dw[c][d] = s;
                w.dw[d][c] = s;
            }
        }

        #[cfg(test)]
        {
            w.raw.0 = w.h;
            w.raw.1 = w.rw;
            w.raw.2 = w.dw;
            w.raw.3 = w.dwv;
        }
        // H = L Lᵀ.
        if !cholesky_in_place(&mut w.h) {
            return false;
        }
        // Condensation (crate docs, "Reduction"): Y = L⁻¹ Pᵀ, R_w = L⁻¹ B, r0 = L⁻¹ g.
        w.y[..6].copy_from_slice(&m[..6]);
        for f in 0..2 {
            for rr in 0..6 {
                w.y[6 + 6 * f + rr] = w.jf[f][rr];
            }
        }
        for i in 0..NE {
            forward_solve(&w.h, &mut w.y[i]);
        }
        for c in 0..NZ {
            forward_solve(&w.h, &mut w.rw[c]);
        }
        w.r0 = w.g;
        forward_solve(&w.h, &mut w.r0);
        // S = Y Yᵀ = P H⁻¹ Pᵀ (with a tiny ridge against near-singular legs), L_S, T = L_S⁻¹,
        // Q = Y L_S⁻ᵀ.
        let mut tr = 0.0;
        for i in 0..NE {
            for j in 0..=i {
                let s = dot(&w.y[i], &w.y[j]);
                w.ls[i][j] = s;
            }
            tr += w.ls[i][i];
        }
        let ridge = 1e-12 * tr / NE as f64;
        for i in 0..NE {
            w.ls[i][i] += ridge;
        }
        if !cholesky_in_place(&mut w.ls) {
            return false;
        }
        for i in 0..NE {
            let mut e = [0.0; NE];
            e[i] = 1.0;
            forward_solve(&w.ls, &mut e);
            for (k, ek) in e.iter().enumerate() {
                w.t[k][i] = *ek;
            }
        }
        for i in 0..NE {
            let (done, rest) = w.qc.split_at_mut(i);
            let qi = &mut rest[0];
            *qi = w.y[i];
            for (k, qk) in done.iter().enumerate() {
                axpy(-w.ls[i][k], qk, qi);
            }
            let d = 1.0 / w.ls[i][i];
            for x in qi.iter_mut() {
                *x *= d;
            }
        }
        for i in 0..NE {
            w.qr0[i] = dot(&w.qc[i], &w.r0);
            for c in 0..NZ {
                w.qr[i][c] = dot(&w.qc[i], &w.rw[c]);
            }
        }
        // D_w = C_w − R_wᵀ R_w (= C_w − Bᵀ H⁻¹ B ⪰ 0, a Schur complement), d_w = c_w − R_wᵀ r0.
        for c in 0..NZ {
            w.dwv[c] -= dot(&w.rw[c], &w.r0);
            for d in 0..=c {
                let s = dot(&w.rw[c], &w.rw[d]);
                w.dw[c][d] -= s;
                if d != c {
                    w.dw[d][c] -= s;
                }
            }
        }

        // Contact points of the reference pose (root at the origin: only their relative heights
        // matter).
        let gref = forward_kinematics(
            &self.body,
            &Pose {
                local: self.reference.local,
                root: Vec3::ZERO,
            },
        );
        let mut ref_pts = [DVec3::ZERO; NP];
        for (i, p) in self.points.iter().enumerate() {
            let a = p.foot.ankle().index();
            ref_pts[i] = (gref.positions[a] + gref.rotations[a] * p.offset.as_vec3()).as_dvec3();
        }
        // Contact points at the start of the step.
        for (i, p) in self.points.iter().enumerate() {
            let ankle = p.foot.ankle();
            let x = &data.o_mi[ankle.index()];
            let pw = x.act_point(p.offset);
            w.p_world[i] = pw;
            w.p_lever[i] = pw - x.trans;
            w.p_vel[i] = frame_velocity(data, ankle, p.offset).lin;
            // Velocity-product term of the point's velocity *update*, from the foot's rigid motion:
            // v_p' = v_o' + ω' × r with v_o' = v_o + dt (z_lin + (J̇v)_o) and ω' = ω + dt (z_ang +
            // (J̇v)_ω). (The point's classical acceleration would add ω × (ω × r), which is not a
            // rigid velocity field: with four no-slide points per foot the rows would then be
            // inconsistent whenever the foot rotates.)
            let jo = frame_classical_acceleration(data, ankle, DVec3::ZERO);
            w.p_jdv[i] = jo.lin + jo.ang.cross(w.p_lever[i]);
            let c = f64::from(self.reference.contact[p.foot as usize]);
            let height = pw.y - cfg.floor_height;
            // Which points of a contacting foot are down: those the reference pose has within
            // `contact_point_tolerance` of its foot's lowest point (heel-off leaves only the toes).
            let fo = p.foot as usize * NP_FOOT;
            let ref_low = ref_pts[fo..fo + NP_FOOT]
                .iter()
                .map(|q| q.y)
                .fold(f64::INFINITY, f64::min);
            let down = ref_pts[i].y - ref_low <= cfg.contact_point_tolerance;
            // ... or that touch the floor in the simulation.
            let touching = height <= cfg.touch_height;
            w.labelled[i] = c >= cfg.contact_threshold
                && (down || touching)
                && height <= cfg.max_contact_height;
            // The floor pushes back on whatever touches it, labelled or not (unilateral contact).
            w.active[i] = w.labelled[i] || touching;
        }
        // Γ (12 × 24): foot wrench [f; r × f] about the ankle origin from the scaled point forces.
        for row in w.gamma.iter_mut() {
            row.fill(0.0);
        }
        for i in 0..NP {
            if !w.active[i] {
                continue;
            }
            let f = i / NP_FOOT;
            let sx = skew(w.p_lever[i]);
            for c in 0..3 {
                w.gamma[6 * f + c][3 * i + c] = self.sigma;
                for r in 0..3 {
                    w.gamma[6 * f + 3 + r][3 * i + c] = self.sigma * sx.col(c)[r];
                }
            }
        }
        // η = A_η x + η0 with ζ = [J_f[:, :6]ᵀ w − h_u; z]: A_η = [T E_z, (T E_w + QᵀR_w) Γ],
        // η0 = T ζ0 + Qᵀ r0.
        for i in 0..NE {
            let ti = &w.t[i];
            let row = &mut w.aeta[i];
            row.fill(0.0);
            row[..NZ].copy_from_slice(&ti[6..6 + NZ]);
            let mut aw = [0.0; NZ];
            for (c, awc) in aw.iter_mut().enumerate() {
                let (fc, rc) = (c / 6, c % 6);
                let mut s = w.qr[i][c];
                for k in 0..6 {
                    s += ti[k] * w.jf[fc][rc][k];
                }
                *awc = s;
            }
            for l in 0..NL {
                let mut s = 0.0;
                for c in 0..NZ {
                    s += aw[c] * w.gamma[c][l];
                }
                row[NZ + l] = s;
            }
            // The residual root wrench enters ζ_root directly: ∂η/∂t̃ = σ T[:, 0..6].
            for k in 0..NRES {
                row[res(k)] = self.sigma * ti[k];
            }
            let mut e0 = w.qr0[i];
            for k in 0..6 {
                e0 -= ti[k] * h[k];
            }
            w.eta0[i] = e0;
        }
        if !(w.eta0.iter().all(|x| x.is_finite()) && w.dw.iter().flatten().all(|x| x.is_finite())) {
            return false;
        }

        // Reduced QP data: P = A_ηᵀ A_η + [0 0; 0 Γᵀ D_w Γ + σ² diag(w_λ)], q = A_ηᵀ η0 + [0; Γᵀ d_w].
        let qp = &mut self.qp;
        qp.clear();
        for j in 0..NX {
            for i in 0..=j {
                let mut s = 0.0;
                for r in 0..NE {
                    s += w.aeta[r][i] * w.aeta[r][j];
                }
                qp.set_p(i, j, s);
            }
            let mut s = 0.0;
            for r in 0..NE {
                s += w.aeta[r][j] * w.eta0[r];
            }
            qp.q_mut()[j] = s;
        }
        let mut dg = [[0.0; NL]; NZ];
        for c in 0..NZ {
            for l in 0..NL {
                let mut s = 0.0;
                for d in 0..NZ {
                    s += w.dw[c][d] * w.gamma[d][l];
                }
                dg[c][l] = s;
            }
        }
        for l in 0..NL {
            for k in 0..=l {
                let mut s = 0.0;
                for c in 0..NZ {
                    s += w.gamma[c][k] * dg[c][l];
                }
                if s != 0.0 {
                    qp.add_p(NZ + k, NZ + l, s);
                }
            }
            let mut s = 0.0;
            for c in 0..NZ {
                s += w.gamma[c][l] * w.dwv[c];
            }
            qp.q_mut()[NZ + l] += s;
        }
        let s2 = self.sigma * self.sigma;
        for i in 0..NP {
            let height = (w.p_world[i].y - cfg.floor_height).max(0.0);
            let wf = (wt.force + wt.force_height * height) * s2;
            for c in 0..3 {
                qp.add_p(lam(i, c), lam(i, c), wf);
            }
            if !w.active[i] {
                // Decoupled point: a linear cost keeps its (unused) force strictly complementary at 0.
                qp.q_mut()[lam(i, 1)] += 1.0;
            }
        }
        for c in 0..NZ {
            qp.add_p(c, c, 1e-9);
        }
        // Residual root wrench: penalised while some point is labelled (it absorbs the mismatch
        // between our body model and the performer's, as PIP's free root torques do), pinned to
        // zero otherwise (a body in flight obeys the unactuated root rows exactly).
        let any = w.labelled.iter().any(|l| *l);
        let wr = if any { wt.root_residual } else { 1e8 } * s2;
        for k in 0..NRES {
            qp.add_p(res(k), res(k), wr);
        }
        true
    }

    /// Write the box rows (no slide, no penetration) unless `relaxed`, solve, recover q̈ and check
    /// it. Returns whether a healthy q̈ is in `self.w.ddq`.
    fn solve_qp(&mut self, relaxed: bool) -> bool {
        let cfg = self.cfg;
        let w = &mut *self.w;
        let qp = &mut self.qp;
        let dt = cfg.dt;
        // Box rows in acceleration form: a_p = z_lin + (−[r]×) z_ang + J̇_p v, v_p' = v_p + dt a_p.
        for i in 0..NP {
            for row in BoxRow::ALL {
                for c in 0..6 {
                    qp.set_box_coef(i, row, c, 0.0);
                }
                qp.set_box_rhs(i, row, 1.0);
            }
            if relaxed {
                continue;
            }
            let r = w.p_lever[i];
            // Rows of G = [I, −[r]×] for the x, y, z components.
            let gx = [1.0, 0.0, 0.0, 0.0, r.z, -r.y];
            let gy = [0.0, 1.0, 0.0, -r.z, 0.0, r.x];
            let gz = [0.0, 0.0, 1.0, r.y, -r.x, 0.0];
            let (pv, jdv, pw) = (w.p_vel[i], w.p_jdv[i], w.p_world[i]);
            // No penetration for every point: y + dt v_y' ≥ floor.
            let vmin = (cfg.floor_height - pw.y) / dt;
            for c in 0..6 {
                qp.set_box_coef(i, BoxRow::YLower, c, -gy[c]);
            }
            qp.set_box_rhs(i, BoxRow::YLower, -((vmin - pv.y) / dt) + jdv.y);
            if w.labelled[i] {
                // No slide: |v_x'|, |v_z'| ≤ b(c) (PIP's bound from the contact probability).
                let cprob = f64::from(self.reference.contact[self.points[i].foot as usize]);
                let b = cfg.sliding_bound(cprob).max(cfg.min_sliding_bound);
                for c in 0..6 {
                    qp.set_box_coef(i, BoxRow::XUpper, c, gx[c]);
                    qp.set_box_coef(i, BoxRow::XLower, c, -gx[c]);
                    qp.set_box_coef(i, BoxRow::ZUpper, c, gz[c]);
                    qp.set_box_coef(i, BoxRow::ZLower, c, -gz[c]);
                }
                qp.set_box_rhs(i, BoxRow::XUpper, (b - pv.x) / dt - jdv.x);
                qp.set_box_rhs(i, BoxRow::XLower, (b + pv.x) / dt + jdv.x);
                qp.set_box_rhs(i, BoxRow::ZUpper, (b - pv.z) / dt - jdv.z);
                qp.set_box_rhs(i, BoxRow::ZLower, (b + pv.z) / dt + jdv.z);
                // A labelled point is brought down onto the floor (at `pull_speed` at most), then
                // held there: v_y' ≤ max(−pull, (floor − y)/dt) + b.
                if cfg.pull_speed > 0.0 {
                    let vmax = ((cfg.floor_height - pw.y) / dt).max(-cfg.pull_speed) + b;
                    for c in 0..6 {
                        qp.set_box_coef(i, BoxRow::YUpper, c, gy[c]);
                    }
                    qp.set_box_rhs(i, BoxRow::YUpper, (vmax - pv.y) / dt - jdv.y);
                }
            }
        }
        let t = Instant::now();
        let outcome = qp.solve();
        self.out.qp_time += t.elapsed();
        self.out.qp_iterations += outcome.iterations.max(1);
        if outcome.fallback {
            self.health.dense_fallbacks += 1;
        }
        if !outcome.ok {
            return false;
        }
        if self.recover() {
            return true;
        }
        // A dense solution whose recovered q̈ fails the checks: solve again with Clarabel (the
        // reference) before giving up on this QP.
        if !self.qp.last_was_dense() {
            return false;
        }
        self.health.dense_fallbacks += 1;
        let t = Instant::now();
        let outcome = self.qp.solve_clarabel();
        self.out.qp_time += t.elapsed();
        self.out.qp_iterations += outcome.iterations.max(1);
        outcome.ok && self.recover()
    }

    /// Recover q̈ (and the forces, the residual wrench) from the QP solution and check its health.
    /// Returns whether a healthy q̈ is in `self.w.ddq`.
    fn recover(&mut self) -> bool {
        let cfg = self.cfg;
        let w = &mut *self.w;
        let x = self.qp.x();
        if x.len() != NX {
            return false;
        }
        // Recover: w = Γ λ̃, ζ, r = r0 + R_w w, η = T ζ + Qᵀ r, u = −r + Q η, q̈ = L⁻ᵀ u.
        let mut wr = [0.0; NZ];
        for (c, wc) in wr.iter_mut().enumerate() {
            *wc = (0..NL).map(|l| w.gamma[c][l] * x[NZ + l]).sum();
        }
        let h = &self.data.nle;
        let mut zeta = [0.0; NE];
        for k in 0..6 {
            let mut s = -h[k];
            for c in 0..NZ {
                s += w.jf[c / 6][c % 6][k] * wr[c];
            }
            zeta[k] = s;
        }
        for k in 0..NRES {
            w.residual[k] = self.sigma * x[res(k)];
            zeta[k] += w.residual[k];
        }
        zeta[6..].copy_from_slice(&x[..NZ]);
        w.r = w.r0;
        for c in 0..NZ {
            axpy(wr[c], &w.rw[c], &mut w.r);
        }
        w.u = w.r;
        for v in w.u.iter_mut() {
            *v = -*v;
        }
        for i in 0..NE {
            let eta = dot(&w.t[i][..=i], &zeta[..=i]) + dot(&w.qc[i], &w.r);
            axpy(eta, &w.qc[i], &mut w.u);
        }
        w.ddq = w.u;
        backward_solve(&w.h, &mut w.ddq);
        // Health of the solution: finite, bounded, and the floating-base rows of eq. 9 hold.
        if !w
            .ddq
            .iter()
            .all(|a| a.is_finite() && a.abs() <= cfg.max_acceleration)
        {
            return false;
        }
        let m = &*self.data.m;
        let mut res2 = 0.0;
        let mut hn2 = 0.0;
        for k in 0..6 {
            let r = dot(&m[k], &w.ddq) - zeta[k];
            res2 += r * r;
            hn2 += h[k] * h[k];
        }
        let res = res2.sqrt();
        self.out.eom_residual = res;
        // (NaN-safe: a NaN residual fails the test.)
        if res.is_nan() || res > 1e-6 * (1.0 + hn2.sqrt()) {
            return false;
        }
        for i in 0..NP {
            w.force[i] = if w.active[i] {
                DVec3::new(x[lam(i, 0)], x[lam(i, 1)], x[lam(i, 2)]) * self.sigma
            } else {
                DVec3::ZERO
            };
        }
        true
    }

    /// Eqs. 14–15 (semi-implicit Euler on the manifold): v ← v + q̈ dt, q ← q ⊕ v dt; then the
    /// state's health check.
    fn integrate_state(&mut self) {
        let dt = self.cfg.dt;
        let w = &mut *self.w;
        for k in 0..NV {
            w.vnew[k] = self.v[k] + w.ddq[k] * dt;
            w.vdt[k] = w.vnew[k] * dt;
        }
        integrate(&self.q, &w.vdt, &mut w.qnew);
        let healthy = w.qnew.iter().all(|x| x.is_finite())
            && w.vnew.iter().all(|x| x.is_finite())
            && DVec3::new(w.vnew[0], w.vnew[1], w.vnew[2]).length() <= self.cfg.max_linear_speed
            && (1..NB + 1).all(|b| {
                let i = if b == NB { 3 } else { idx_v(b) };
                DVec3::new(w.vnew[i], w.vnew[i + 1], w.vnew[i + 2]).length()
                    <= self.cfg.max_angular_speed
            })
            && DVec3::new(w.qnew[0], w.qnew[1], w.qnew[2]).length() < 1e4;
        self.out.residual_force = DVec3::new(w.residual[0], w.residual[1], w.residual[2]).as_vec3();
        self.out.residual_moment =
            DVec3::new(w.residual[3], w.residual[4], w.residual[5]).as_vec3();
        for i in 0..NP {
            self.out.contacts[i] = ContactOutput {
                position: w.p_world[i].as_vec3(),
                force: w.force[i].as_vec3(),
                active: w.active[i],
            };
        }
        if healthy {
            self.q = w.qnew;
            self.v = w.vnew;
            self.last_good_root = DVec3::new(self.q[0], self.q[1], self.q[2]);
            self.write_pose_output();
        } else {
            self.reset_to_reference();
        }
    }

    /// Output the kinematic pose and reset the simulated state to it.
    fn kinematic_fallback(&mut self) {
        self.health.kinematic_fallbacks += 1;
        self.out.status = StepStatus::Kinematic;
        for c in self.out.contacts.iter_mut() {
            *c = ContactOutput {
                position: c.position,
                force: Vec3::ZERO,
                active: false,
            };
        }
        self.out.residual_force = Vec3::ZERO;
        self.out.residual_moment = Vec3::ZERO;
        self.reset_to_reference();
    }

    /// Reset the state to the reference rotations at the current (or last good) root position,
    /// with the reference root velocity.
    fn reset_to_reference(&mut self) {
        self.health.state_resets += 1;
        self.out.reset = true;
        let root = DVec3::new(self.q[0], self.q[1], self.q[2]);
        let root = if root.is_finite() && root.length() < 1e4 {
            root
        } else {
            self.last_good_root
        };
        let pose = Pose {
            local: self.reference.local,
            root: root.as_vec3(),
        };
        let rv = self.reference.joint_velocity[0];
        self.reset(&pose, rv);
    }

    fn write_pose_output(&mut self) {
        let q = &self.q;
        let mut local = [Quat::IDENTITY; NUM_JOINTS];
        for (b, l) in local.iter_mut().enumerate() {
            let r = joint_quat(q, b);
            *l = Quat::from_xyzw(r.x as f32, r.y as f32, r.z as f32, r.w as f32).normalize();
        }
        self.out.pose = Pose {
            local,
            root: Vec3::new(q[0] as f32, q[1] as f32, q[2] as f32),
        };
        let lin = joint_quat(q, 0) * DVec3::new(self.v[0], self.v[1], self.v[2]);
        self.out.root_velocity = lin.as_vec3();
    }
}

/// A unit quaternion from an input one, or `None` when it is not finite or (nearly) zero.
fn sanitize_quat(q: Quat) -> Option<Quat> {
    if !q.is_finite() {
        return None;
    }
    let n = q.length();
    if n.is_finite() && n > 1e-6 {
        Some(q / n)
    } else {
        None
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
    use simucap_dynamics::idx_q;

    /// A slightly bent, moving state with both feet near the floor (deterministic).
    fn perturbed(opt: &mut PhysicsOptimiser) {
        let mut s: u64 = 99;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for b in 1..NB {
            let i = idx_q(b);
            let r = DQuat::from_scaled_axis(DVec3::new(rnd(), rnd(), rnd()) * 0.1);
            let qb = joint_quat(&opt.q, b) * r;
            opt.q[i] = qb.x;
            opt.q[i + 1] = qb.y;
            opt.q[i + 2] = qb.z;
            opt.q[i + 3] = qb.w;
        }
        for k in 0..NV {
            opt.v[k] = rnd() * 0.3;
        }
        opt.reference.joint_velocity[0] = Vec3::new(0.3, 0.0, 1.0);
        opt.reference.contact = [0.9, 0.6];
    }

    /// Solve the *unreduced* QP over (q̈, λ̃) with Clarabel (root rows as a zero cone) and compare
    /// with the reduced solution: the reduction must be exact.
    fn compare_with_full_qp(relaxed: bool) {
        let body = Body::default();
        let cfg = PhysicsConfig {
            qp_tolerance: 1e-10,
            ..PhysicsConfig::default()
        };
        let mut opt = PhysicsOptimiser::new(&body, cfg).unwrap();
        perturbed(&mut opt);
        // Feet exactly on the floor (move the root so the lowest point touches it).
        opt.cfg.floor_height = -10.0;
        assert!(opt.prepare());
        let low = opt
            .w
            .p_world
            .iter()
            .map(|p| p.y)
            .fold(f64::INFINITY, f64::min);
        opt.cfg.floor_height = low;
        assert!(opt.prepare());
        assert!(opt.w.active.iter().filter(|a| **a).count() >= 2);
        assert!(opt.solve_qp(relaxed), "reduced QP failed");
        let ddq_red = opt.w.ddq;
        let x_red: Vec<f64> = opt.qp.x().to_vec();

        let w = &opt.w;
        let (h_raw, b_raw, cw_raw, cwv_raw) = &*w.raw;
        let m = &*opt.data.m;
        let hv = &opt.data.nle;
        let n = NV + NL + NRES;
        let mut pd = vec![vec![0.0; n]; n];
        let mut q = vec![0.0; n];
        for i in 0..NV {
            for j in 0..=i {
                pd[i][j] = h_raw[i][j];
                pd[j][i] = h_raw[i][j];
            }
            q[i] = w.g[i];
        }
        // B Γ and Γᵀ C_w Γ.
        for i in 0..NV {
            for l in 0..NL {
                let s: f64 = (0..NZ).map(|c| b_raw[c][i] * w.gamma[c][l]).sum();
                pd[i][NV + l] = s;
                pd[NV + l][i] = s;
            }
        }
        let s2 = opt.sigma * opt.sigma;
        for k in 0..NL {
            for l in 0..NL {
                let mut s = 0.0;
                for c in 0..NZ {
                    for d in 0..NZ {
                        s += w.gamma[c][k] * cw_raw[c][d] * w.gamma[d][l];
                    }
                }
                pd[NV + k][NV + l] = s;
            }
            q[NV + k] = (0..NZ).map(|c| w.gamma[c][k] * cwv_raw[c]).sum();
        }
        for i in 0..NP {
            let height = (w.p_world[i].y - opt.cfg.floor_height).max(0.0);
            let wf = (opt.cfg.weights.force + opt.cfg.weights.force_height * height) * s2;
            for c in 0..3 {
                pd[NV + lam(i, c) - NZ][NV + lam(i, c) - NZ] += wf;
            }
            if !w.active[i] {
                q[NV + lam(i, 1) - NZ] += 1.0;
            }
        }
        let any = w.labelled.iter().any(|l| *l);
        for k in 0..NRES {
            pd[NV + NL + k][NV + NL + k] = if any {
                opt.cfg.weights.root_residual
            } else {
                1e8
            } * s2;
        }
        // Constraints: 6 root equalities, 40 box rows (through z = J_f q̈), 8 cones.
        let (az, bz) = opt.qp.box_rows_dense();
        let rows = 6 + az.len() + 3 * NP;
        let mut a = vec![vec![0.0; n]; rows];
        let mut b = vec![0.0; rows];
        for k in 0..6 {
            a[k][..NV].copy_from_slice(&m[k]);
            for l in 0..NL {
                a[k][NV + l] = -(0..NZ)
                    .map(|c| w.jf[c / 6][c % 6][k] * w.gamma[c][l])
                    .sum::<f64>();
            }
            a[k][NV + NL + k] = -opt.sigma;
            b[k] = -hv[k];
        }
        for (r, (coef, rhs)) in az.iter().zip(bz.iter()).enumerate() {
            for c in 0..NZ {
                for j in 0..NV {
                    a[6 + r][j] += coef[c] * w.jf[c / 6][c % 6][j];
                }
            }
            b[6 + r] = *rhs;
        }
        let r0 = 6 + az.len();
        for i in 0..NP {
            a[r0 + 3 * i][NV + 3 * i + 1] = -opt.cfg.mu;
            a[r0 + 3 * i + 1][NV + 3 * i] = -1.0;
            a[r0 + 3 * i + 2][NV + 3 * i + 2] = -1.0;
        }
        let mut pu = pd.clone();
        for i in 0..n {
            for j in 0..i {
                pu[i][j] = 0.0;
            }
        }
        let p = CscMatrix::from(&pu);
        let am = CscMatrix::from(&a);
        let mut cones = vec![
            SupportedConeT::ZeroConeT(6),
            SupportedConeT::NonnegativeConeT(az.len()),
        ];
        for _ in 0..NP {
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .build()
            .unwrap();
        let mut solver = DefaultSolver::new(&p, &q, &am, &b, &cones, settings).unwrap();
        solver.solve();
        let x = &solver.solution.x;
        let mut max_q = 0.0f64;
        let mut max_l = 0.0f64;
        let scale_q = ddq_red.iter().fold(1.0f64, |a, b| a.max(b.abs()));
        for k in 0..NV {
            max_q = max_q.max((x[k] - ddq_red[k]).abs());
        }
        for l in 0..NL {
            max_l = max_l.max((x[NV + l] - x_red[NZ + l]).abs());
        }
        println!("relaxed {relaxed}: full vs reduced: max |Δq̈| {max_q:.3e} (max |q̈| {scale_q:.3e}), max |Δλ̃| {max_l:.3e}, status {:?}", solver.solution.status);
        // Both are interior-point solutions to ~1e-8 relative accuracy of a well-conditioned QP.
        assert!(max_q < 1e-4 * scale_q, "q̈ differs by {max_q}");
        assert!(max_l < 1e-4, "λ̃ differs by {max_l}");
    }

    #[test]
    fn reduction_matches_full_qp_relaxed() {
        compare_with_full_qp(true);
    }

    #[test]
    fn reduction_matches_full_qp_with_bounds() {
        compare_with_full_qp(false);
    }

    /// Re-solve the QP the optimiser just solved with Clarabel and with the dense solver alone;
    /// returns (|Δobjective| / (1 + |objective|), dense violation, Clarabel violation, dense
    /// iterations), or `None` when the dense solver reported non-convergence (the optimiser then
    /// falls back to Clarabel).
    fn compare_solvers(opt: &mut PhysicsOptimiser) -> Option<(f64, f64, f64, u32)> {
        let qp = &mut opt.qp;
        let c = qp.solve_clarabel();
        assert!(c.ok, "Clarabel failed: {c:?}");
        let xc: [f64; NX] = qp.x().try_into().unwrap();
        let d = qp.solve_dense_only();
        if !d.converged {
            return None;
        }
        let xd: [f64; NX] = qp.x().try_into().unwrap();
        let (oc, vc) = qp.evaluate(&xc);
        let (od, vd) = qp.evaluate(&xd);
        Some(((od - oc).abs() / (1.0 + oc.abs()), vd, vc, d.iterations))
    }

    /// Tolerances of the comparison: objective relative to 1 + |objective|, constraint violation
    /// in the QP's scaled units (λ̃ = λ / σ; box rows in m/s²).
    const OBJ_TOL: f64 = 1e-5;
    const VIOL_TOL: f64 = 1e-5;

    /// The dense solver against Clarabel on random perturbed states (both feet near the floor,
    /// with and without the box rows).
    #[test]
    fn dense_solver_matches_clarabel_on_random_frames() {
        let body = Body::default();
        let mut worst = (0.0f64, 0.0f64, 0u32);
        let (mut solved, mut total) = (0, 0);
        for seed in 0..20u64 {
            let mut opt = PhysicsOptimiser::new(&body, PhysicsConfig::default()).unwrap();
            perturbed(&mut opt);
            let mut s = seed.wrapping_mul(2654435761).wrapping_add(7);
            for k in 0..NV {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                opt.v[k] += (((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5) * 0.4;
            }
            opt.cfg.floor_height = -10.0;
            assert!(opt.prepare());
            let low = opt
                .w
                .p_world
                .iter()
                .map(|p| p.y)
                .fold(f64::INFINITY, f64::min);
            opt.cfg.floor_height = low + 0.002 * (seed % 3) as f64;
            assert!(opt.prepare());
            for relaxed in [false, true] {
                assert!(opt.solve_qp(relaxed));
                total += 1;
                let Some((dobj, vd, vc, it)) = compare_solvers(&mut opt) else {
                    continue;
                };
                solved += 1;
                assert!(dobj < OBJ_TOL, "seed {seed}: objective differs by {dobj:e}");
                assert!(
                    vd < VIOL_TOL,
                    "seed {seed}: violation {vd:e} (Clarabel {vc:e})"
                );
                worst = (worst.0.max(dobj), worst.1.max(vd), worst.2.max(it));
            }
        }
        println!(
            "random frames: dense converged on {solved}/{total}; worst objective difference {:.2e}, worst violation {:.2e}, max iterations {}",
            worst.0, worst.1, worst.2
        );
        assert!(solved > 0);
    }

    /// The dense solver against Clarabel on every frame of the real walking clip (skips when the
    /// data is absent).
    #[test]
    fn dense_solver_matches_clarabel_on_walking_clip() {
        use crate::reference::{estimate_floor, frames_from_poses, ContactLabels};
        let path = simucap_motion::default_data_dir().join("motion/cmu_subject131_bvh/131_01.bvh");
        if !path.exists() {
            println!(
                "SKIP dense_solver_matches_clarabel_on_walking_clip: {} not found (set SIMUCAP_DATA)",
                path.display()
            );
            return;
        }
        let body = Body::default();
        let src = simucap_motion::import(&path).unwrap();
        let clip = simucap_motion::retarget(&src, &body, 60.0).unwrap();
        let floor = estimate_floor(&body, &clip.poses);
        let frames = frames_from_poses(
            &body,
            &clip.poses,
            clip.fps,
            floor,
            ContactLabels::default(),
        );
        let cfg = PhysicsConfig {
            floor_height: f64::from(floor),
            ..PhysicsConfig::default()
        };
        let mut opt = PhysicsOptimiser::new(&body, cfg).unwrap();
        opt.reset(&clip.poses[0], frames[1].joint_velocity[0]);
        let (mut worst_obj, mut worst_v, mut max_it, mut n) = (0.0f64, 0.0f64, 0u32, 0);
        let mut not_converged = 0;
        let mut iters = Vec::new();
        for f in &frames[1..] {
            let out = opt.step(f);
            if out.status == StepStatus::Kinematic {
                continue;
            }
            let Some((dobj, vd, vc, it)) = compare_solvers(&mut opt) else {
                not_converged += 1;
                continue;
            };
            assert!(dobj < OBJ_TOL, "frame {n}: objective differs by {dobj:e}");
            assert!(
                vd < VIOL_TOL,
                "frame {n}: violation {vd:e} (Clarabel {vc:e})"
            );
            worst_obj = worst_obj.max(dobj);
            worst_v = worst_v.max(vd);
            max_it = max_it.max(it);
            iters.push(it);
            n += 1;
        }
        iters.sort_unstable();
        println!(
            "walking clip: {n} frames compared ({not_converged} more where the dense solver did not converge), worst objective difference {worst_obj:.2e}, worst violation {worst_v:.2e}, dense iterations median {} max {max_it}; health {:?}",
            iters[iters.len() / 2],
            opt.health()
        );
        assert!(n > 100);
    }

    /// The sparse Hessian assembly equals a dense one from the same Jacobians.
    #[test]
    fn sparse_assembly_matches_dense() {
        let body = Body::default();
        let mut opt = PhysicsOptimiser::new(&body, PhysicsConfig::default()).unwrap();
        perturbed(&mut opt);
        assert!(opt.prepare());
        let w = &opt.w;
        let m = &*opt.data.m;
        let wt = opt.cfg.weights;
        let mut max = 0.0f64;
        for a in 0..NV {
            for c in 0..=a {
                let mut s = if a == c && a >= 3 { wt.angular } else { 0.0 };
                for b in 0..NB {
                    for r in 0..3 {
                        s += wt.positional * w.jp[b][r][a] * w.jp[b][r][c];
                    }
                }
                for k in 6..NV {
                    s += wt.torque * m[k][a] * m[k][c];
                }
                max = max.max((s - w.raw.0[a][c]).abs());
            }
        }
        assert!(max < 1e-9, "sparse vs dense H: {max}");
    }
}
