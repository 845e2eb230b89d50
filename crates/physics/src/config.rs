//! Parameters of the physics optimiser. Defaults are PIP's (Yi et al., "Physical Inertial Poser",
//! CVPR 2022) where PIP states them (gains, friction, torque weights, 60 Hz); the rest are ours and
//! say why.
use crate::PhysicsError;

/// Gains of the dual PD controller (paper eqs. 10–11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdGains {
    /// Angular stiffness `k_pθ`, 1/s² (PIP: 2400).
    pub kp_angular: f64,
    /// Angular damping `k_dθ`, 1/s (PIP: 60).
    pub kd_angular: f64,
    /// Positional stiffness `k_pr`, 1/s² (PIP: 3600; with `r_ref = r + v̂ dt` the positional PD
    /// is a velocity tracker of gain `k_pr dt` = 60/s at 60 Hz).
    pub kp_positional: f64,
    /// Positional damping `k_dr`, 1/s (PIP: 60).
    pub kd_positional: f64,
}

impl Default for PdGains {
    fn default() -> Self {
        PdGains {
            kp_angular: 2400.0,
            kd_angular: 60.0,
            kp_positional: 3600.0,
            kd_positional: 60.0,
        }
    }
}

/// Weights of the least-squares objective (eq. 12: `E_PD + E_reg`). Each term is
/// `½ w ‖residual‖²` with the residual in SI units (rad/s², m/s², N·m, N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// Angular PD residual `q̈_j − q̈_des,j` of every rotational DoF (root orientation and the 23
    /// joints), per DoF.
    pub angular: f64,
    /// Positional PD residual `J_j q̈ + J̇_j v − r̈_des,j` of every joint position, per joint.
    pub positional: f64,
    /// Actuated joint torques (the 69 rows of `τ = M q̈ + h − J_cᵀ λ`). The 6 root rows are not
    /// regularised but constrained to zero (unactuated floating base). PIP uses 0.01; ours is 10×
    /// smaller because every regulariser shifts the standing equilibrium away from the reference
    /// (the torque term prefers leaning back over the ankles): with 0.01 a still standing body
    /// settles 3–6 mm off its reference, with 0.001 about 0.5 mm (`tests/physical.rs`).
    pub torque: f64,
    /// Contact force, per component, N⁻² (spreads the load over the contact points; small for the
    /// same reason as `torque`).
    pub force: f64,
    /// Extra force weight per metre of the point's height above the floor (PIP penalises forces by
    /// height). Off by default: points above `max_contact_height` get no force at all, and the term
    /// feeds back (a lifted toe loses load, so it lifts further).
    pub force_height: f64,
    /// Residual root wrench (force and moment on the floating base), per component, while some
    /// point is labelled in contact: PIP leaves the root "torques" free but penalised (0.1), which
    /// is what keeps a body whose mass distribution is not the performer's from falling over. In
    /// flight the residual is pinned to zero (the body falls with g).
    pub root_residual: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            angular: 1.0,
            positional: 1.0,
            torque: 1e-3,
            force: 1e-5,
            force_height: 0.0,
            root_residual: 0.1,
        }
    }
}

/// All parameters. Build with `PhysicsConfig::default()` and change fields; [`PhysicsConfig::validate`]
/// is called by the optimiser's constructor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsConfig {
    /// Time step, s (60 Hz).
    pub dt: f64,
    /// Floor height (world y of the ground plane), m: a calibration result.
    pub floor_height: f64,
    pub gains: PdGains,
    pub weights: Weights,
    /// Coulomb friction coefficient (PIP: 0.6).
    pub mu: f64,
    /// A foot's contact probability at or above which its points may carry force.
    pub contact_threshold: f64,
    /// A labelled point may carry force only when at most this far above the floor, m.
    pub max_contact_height: f64,
    /// Points of a contacting foot that the reference pose has within this height of the foot's
    /// lowest point are the ones down (the others, e.g. the heel at heel-off, are free), m.
    pub contact_point_tolerance: f64,
    /// A labelled point above the floor is brought down at this speed at most, m/s, and a labelled
    /// point on the floor may not lift (more than the sliding bound); 0 (default) turns this off:
    /// with several points per rigid foot it can make the QP infeasible.
    pub pull_speed: f64,
    /// A point this close to the floor (or below it) may carry force whatever its label, m: the
    /// floor pushes back on whatever touches it (otherwise a missed contact label makes the
    /// no-penetration bound crumple the legs). It is not held by the no-slide bound.
    pub touch_height: f64,
    /// Scale of PIP's sliding bound: a contacting point's tangential velocity after the step is
    /// bounded by `−ln(min(c, 0.85) / 0.85) · sliding_scale` (m/s), i.e. zero for c ≥ 0.85.
    pub sliding_scale: f64,
    /// Smallest sliding bound, m/s: keeps the no-slide box of a confident contact from collapsing to
    /// an equality (an interior-point method wants a non-empty interior); 1 mm/s is invisible.
    pub min_sliding_bound: f64,
    /// Half the width of the foot's contact patch, m: heel and toe are each widened into a medial and
    /// a lateral point so that a single foot can resist a moment about its long axis (a heel–toe line
    /// alone cannot, and balance in single stance needs it).
    pub foot_half_width: f64,
    /// Predicted joint velocities are clamped to this speed, m/s (no human joint moves faster).
    pub max_reference_speed: f64,
    /// Health: a root speed above this after a step resets the state, m/s.
    pub max_linear_speed: f64,
    /// Health: a joint (or root) angular speed above this resets the state, rad/s.
    pub max_angular_speed: f64,
    /// Health: a generalised acceleration above this is treated as a failed solve, rad/s² or m/s².
    pub max_acceleration: f64,
    /// Clarabel: iteration limit.
    pub qp_max_iter: u32,
    /// Clarabel: duality-gap and feasibility tolerance.
    pub qp_tolerance: f64,
    /// Clarabel: iterative refinement of the KKT solves (off: ~40 % faster on the walking clip,
    /// same results within the tolerance).
    pub qp_refinement: bool,
    /// QP solver tried first: the dense interior-point method (default) with Clarabel as the
    /// fallback when it does not converge (counted in [`crate::Health::dense_fallbacks`]), or
    /// Clarabel only.
    pub qp_solver: crate::qp::QpSolver,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            dt: 1.0 / 60.0,
            floor_height: 0.0,
            gains: PdGains::default(),
            weights: Weights::default(),
            mu: 0.6,
            contact_threshold: 0.5,
            max_contact_height: 0.08,
            touch_height: 0.005,
            contact_point_tolerance: 0.01,
            pull_speed: 0.0,
            sliding_scale: 1.0,
            min_sliding_bound: 1e-5,
            foot_half_width: 0.04,
            max_reference_speed: 20.0,
            max_linear_speed: 50.0,
            max_angular_speed: 100.0,
            max_acceleration: 1.0e5,
            qp_max_iter: 60,
            qp_tolerance: 1e-7,
            qp_refinement: false,
            qp_solver: crate::qp::QpSolver::Dense,
        }
    }
}

impl PhysicsConfig {
    /// Check every parameter (finite, in range).
    pub fn validate(&self) -> Result<(), PhysicsError> {
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(PhysicsError::Config { name, value: v })
            }
        };
        let nonneg = |name: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(PhysicsError::Config { name, value: v })
            }
        };
        pos("dt", self.dt)?;
        if !self.floor_height.is_finite() {
            return Err(PhysicsError::Config {
                name: "floor_height",
                value: self.floor_height,
            });
        }
        nonneg("gains.kp_angular", self.gains.kp_angular)?;
        nonneg("gains.kd_angular", self.gains.kd_angular)?;
        nonneg("gains.kp_positional", self.gains.kp_positional)?;
        nonneg("gains.kd_positional", self.gains.kd_positional)?;
        pos("weights.angular", self.weights.angular)?;
        pos("weights.positional", self.weights.positional)?;
        nonneg("weights.torque", self.weights.torque)?;
        pos("weights.force", self.weights.force)?;
        nonneg("weights.force_height", self.weights.force_height)?;
        pos("weights.root_residual", self.weights.root_residual)?;
        pos("mu", self.mu)?;
        if !(self.contact_threshold.is_finite()
            && self.contact_threshold > 0.0
            && self.contact_threshold <= 1.0)
        {
            return Err(PhysicsError::Config {
                name: "contact_threshold",
                value: self.contact_threshold,
            });
        }
        nonneg("max_contact_height", self.max_contact_height)?;
        nonneg("touch_height", self.touch_height)?;
        nonneg("contact_point_tolerance", self.contact_point_tolerance)?;
        nonneg("pull_speed", self.pull_speed)?;
        nonneg("sliding_scale", self.sliding_scale)?;
        nonneg("min_sliding_bound", self.min_sliding_bound)?;
        nonneg("foot_half_width", self.foot_half_width)?;
        pos("max_reference_speed", self.max_reference_speed)?;
        pos("max_linear_speed", self.max_linear_speed)?;
        pos("max_angular_speed", self.max_angular_speed)?;
        pos("max_acceleration", self.max_acceleration)?;
        pos("qp_tolerance", self.qp_tolerance)?;
        if self.qp_max_iter == 0 {
            return Err(PhysicsError::Config {
                name: "qp_max_iter",
                value: 0.0,
            });
        }
        Ok(())
    }

    /// PIP's sliding bound for a contact probability `c`, m/s: `−ln(min(c, 0.85)/0.85) · scale`
    /// (zero for a confident contact, growing as the contact becomes doubtful).
    pub fn sliding_bound(&self, c: f64) -> f64 {
        let c = c.clamp(1e-6, 1.0);
        -(c.min(0.85) / 0.85).ln() * self.sliding_scale
    }
}
