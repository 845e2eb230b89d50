//! simucap's physics optimiser (SIMU-Cap §2.4, eqs. 9–15; PIP's design, Yi et al. CVPR 2022):
//! per frame, `(kinematic estimate, simulated state) => (physically plausible pose, contact forces,
//! next state)`.
//!
//! # Per frame
//!
//! 1. **Dynamics** (`simucap_dynamics`, Featherstone 2008): `M(q)` (CRBA), `h(q, v)` (RNEA with
//!    q̈ = 0), world-aligned Jacobians of the 24 joints and the two ankle frames, `J̇ v`.
//! 2. **Dual PD** (eqs. 10–11). Angular, for the root orientation and each spherical joint, on the
//!    manifold: `q̈_des = kp log(q⁻¹ q_ref) − kd θ̇` (the error is the rotation vector of the
//!    relative quaternion, in the joint's frame, where `θ̇` lives). Positional, for every joint
//!    position, in PIP's form `r_ref = r + v̂ dt` (v̂: the predicted joint velocity):
//!    `r̈_des = kp v̂ dt − kd ṙ`. Gains default to PIP's (2400/60 angular, 3600/60 positional).
//! 3. **QP** (eqs. 12–13), reduced as below, solved by a dense interior-point method
//!    ([`ipm`]) with Clarabel as the reference and fallback.
//! 4. **State update** (eqs. 14–15), semi-implicit Euler on the manifold:
//!    `v ← v + q̈ dt`, `q ← q ⊕ v dt` (`simucap_dynamics::integrate`: SE(3) / S³ exponentials).
//! 5. **Health** (MuJoCo-style): non-finite inputs are replaced and counted; a failed or unhealthy
//!    QP is retried without the no-slide / no-penetration bounds, then replaced by the kinematic pose
//!    with a state reset; an unhealthy state after the step (non-finite, speeds beyond limits) is
//!    reset. Every event is counted in [`Health`]; the output is never NaN.
//!
//! # The QP (eqs. 12–13) and why it is reduced
//!
//! Unknowns of the paper's QP: q̈ (75), τ (75), λ (3 per contact point). Eq. 9,
//! `τ + J_cᵀ λ = M q̈ + h`, has two parts:
//!
//! - the 69 **actuated** rows define τ_a = (M q̈ + h − J_cᵀ λ)_a: τ is eliminated (substituted
//!   into its regulariser), it is never a variable;
//! - the 6 **unactuated** floating-base rows are an equality `(M q̈ + h − J_cᵀ λ)_root = r` with
//!   a residual root wrench `r` that is **pinned to zero in flight** (no labelled contact: the body
//!   falls with exactly g) and **penalised** (weight 0.1, [`Weights::root_residual`]) while a foot
//!   is labelled in contact. PIP leaves root torques free but penalised all the time; we tried the
//!   strict `r = 0` first: a standing body is fine, but tracking a real walk with a body model whose
//!   mass distribution is not the performer's fell over within a second (there is no balance
//!   controller in a per-frame tracking QP). The residual actually used is an output
//!   ([`StepOutput::residual_force`], [`StepOutput::residual_moment`]) so its size is visible.
//!
//! Objective, all least squares (`½ w ‖·‖²` in SI units, [`Weights`]): the angular PD residual of
//! the 72 rotational DoFs, the positional PD residual `J_j q̈ + J̇_j v − r̈_des,j` of the 24 joints,
//! the actuated torques (0.01), and the contact forces (plus a small height-proportional term).
//!
//! Constraints, per contact point `i` (4 per foot: heel and toe, each widened into a medial and a
//! lateral point so a single foot can resist a moment about its long axis):
//!
//! - **friction cone**, exact: `‖(λx, λz)‖ ≤ μ λy` as a second-order cone (Clarabel handles SOCs
//!   natively, so the exact cone costs no more than a pyramid and has no direction bias);
//! - **no sliding** (for active points): `|v_t'| ≤ −ln(min(c, 0.85)/0.85) · s` for both tangential
//!   components of the point's velocity after the step, `v' = v + dt (J q̈ + J̇ v)`;
//! - **no penetration** (every point): `y + dt v_y' ≥ floor`;
//! - optionally ([`PhysicsConfig::pull_speed`] > 0, off by default) a labelled point is brought down
//!   onto the floor and kept from lifting.
//!
//! Point velocities after the step use the foot's rigid motion, `v_p' = v_o' + ω' × r`, so the four
//! points of a foot give consistent rows (the points' classical accelerations would add
//! `ω × (ω × r)`, which is not a rigid velocity field and made the rows infeasible when a foot
//! rotates).
//!
//! A point is *labelled* when its foot's contact probability is at least
//! [`PhysicsConfig::contact_threshold`] and it is at most [`PhysicsConfig::max_contact_height`]
//! above the floor: it may carry force and must not slide. A point within
//! [`PhysicsConfig::touch_height`] of the floor may carry force whatever its label (the floor pushes
//! back on whatever touches it). Other points are inactive: their force is decoupled from the
//! dynamics (and pinned to 0).
//!
//! **Reduction.** All constraints touch q̈ only through `z = J_f q̈` (the two ankle frames' 6D
//! accelerations: a contact point's acceleration is `z_lin + z_ang × r + J̇ v`) and the 6 root rows
//! `M_u q̈`. So q̈ is minimised out in closed form: with `P = [M_u; J_L; J_R]` (18 × 75),
//! `ζ = [(J_fᵀ w)_root − h_root; z]` (w: the two foot wrenches `[f; r × f]` of the point forces) and
//! `H = L Lᵀ`, the minimiser of `½ q̈ᵀ H q̈ + q̈ᵀ (g + B w)` subject to `P q̈ = ζ` is
//! `q̈ = L⁻ᵀ (−r + Q η)` with `Y = L⁻¹ Pᵀ`, `S = YᵀY = L_S L_Sᵀ`, `Q = Y L_S⁻ᵀ`,
//! `r = L⁻¹ (g + B w)` and `η = L_S⁻¹ ζ + Qᵀ r`, and its value is `½ ‖η‖² − ½ ‖r‖²` (affine in
//! the remaining unknowns). What Clarabel solves is therefore a **42-variable** QP in
//! `x = (z_L, z_R, λ̃, r̃)` with `λ = σ λ̃`, `r = σ r̃` (σ = a quarter of the body weight): a dense
//! 42 × 42 Hessian `A_ηᵀ A_η + Γᵀ (C_w − R_wᵀ R_w) Γ + σ² diag(w_λ, w_r)` (both parts positive
//! semidefinite: the second is the Schur complement `C_w − Bᵀ H⁻¹ B`), 48 linear inequality rows
//! and 8 three-dimensional second-order cones, instead of the 174-variable, 75-equality problem.
//! The reduction is exact (`optimiser::tests` solve the unreduced QP with Clarabel and compare),
//! and always feasible (z is free) unless the optional pull-down rows are on, so the QP can fail
//! only numerically. The equation-of-motion residual of the recovered q̈ is checked every frame
//! ([`StepOutput::eom_residual`]).
//!
//! # Solver choice
//!
//! [`PhysicsConfig::qp_solver`] (default [`QpSolver::Dense`]) picks the solver tried first. The
//! dense solver ([`ipm`]) is a Mehrotra predictor–corrector with Nesterov–Todd scaling (CVXOPT's
//! `coneqp` scheme) that solves the 42 × 42 normal equations `P + Aᵀ W⁻² A` by a dense Cholesky
//! factorisation, with one step of iterative refinement per Newton solve, and handles the eight
//! friction cones exactly (second-order cones, closed-form NT scaling and step lengths). It starts
//! cold every frame (interior-point methods do not warm-start well). When it does not converge
//! (iteration limit, stall, breakdown) the frame is solved again by Clarabel, counted in
//! [`Health::dense_fallbacks`]. `optimiser::tests` compare the two solvers on every frame of the
//! walking clip and on 40 random perturbed frames: objective within 1e-5 relative (measured worst:
//! 4.2e-6 on the clip, 2.9e-8 on the random frames), constraint violation within 1e-5 scaled by
//! `max(1, ‖b‖∞)` (measured worst 1.4e-6, random frames). On the clip the dense solver converges
//! on 495 of 496 frames (median 10 iterations); the remaining frame falls back to Clarabel.
//! `QpSolver::Clarabel` uses Clarabel only.
//!
//! # Cost of a step
//!
//! `cargo bench -p simucap-physics --bench physics` runs the walking clip with both solvers in
//! the same run (release, single thread, on the 2-core development machine under load from other
//! jobs, so absolute times are inflated and noisy; compare within a run). Two runs (2026-12-17,
//! load average 2–3): criterion median step 467 / 618 µs with the dense solver vs 1248 / 1311 µs
//! with Clarabel only (2.7× / 2.1×); the step's own timers: QP median 253 / 299 µs (10
//! iterations) vs 814 / 1015 µs (11 iterations), dynamics + PD + condensation 170–245 µs either
//! way. Instruction counts (callgrind on the bench with
//! `PHYSICS_BENCH_QUICK=1`, stable under load) per step: dense QP ≈ 1.8 M (of which its 42 × 42
//! Cholesky factorisations ≈ 1.0 M), Clarabel ≈ 7.0 M, dynamics terms + Jacobians + 75 × 75
//! Cholesky + condensation ≈ 1.6 M. The goal, 0.1 ms per step, is not reached: the QP and
//! the condensation now cost about the same and both would have to shrink several-fold.
//!
//! # Allocation
//!
//! [`PhysicsOptimiser::new`] allocates (model, boxed workspace, the dense solver's boxed
//! workspace, Clarabel's solver with its KKT pattern and factorisation). [`PhysicsOptimiser::step`]
//! writes into preallocated arrays and Clarabel's data in place (`update_P/q/A/b`, presolve off,
//! structural zeros kept): our code, the dense solver included, allocates nothing per frame.
//! Clarabel 0.11's `solve` makes one small allocation per call (its internal timer map, which
//! cannot be switched off), so only a frame that falls back to Clarabel allocates;
//! `tests/allocation.rs` counts it.
//!
//! # Time
//!
//! The optimiser never reads the clock to decide anything (Clarabel's time limit is off).
//! [`StepOutput::qp_time`] and [`StepOutput::step_time`] are measured with `std::time::Instant`
//! as diagnostics only.
#![forbid(unsafe_code)]

mod config;
mod contact;
pub mod dense;
pub mod ipm;
mod optimiser;
pub mod qp;
pub mod reference;

pub use config::{PdGains, PhysicsConfig, Weights};
pub use contact::{contact_points, ContactPoint, Foot};
pub use optimiser::{
    ContactOutput, Health, KinematicFrame, PhysicsOptimiser, StepOutput, StepStatus,
};
pub use qp::{QpSolver, NP as NUM_CONTACT_POINTS, NP_FOOT as CONTACT_POINTS_PER_FOOT};

/// Why the optimiser could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    #[error("physics parameter `{name}` is out of range: {value}")]
    Config { name: &'static str, value: f64 },
    #[error("QP solver: {0}")]
    Solver(String),
}
