//! The reduced contact QP in Clarabel's conic form, with a sparsity pattern fixed at construction so
//! that every frame only overwrites values (`update_P/q/A/b`, presolve off, structural zeros kept:
//! no allocation by us, no re-analysis of the KKT pattern by Clarabel).
//!
//! The same data also feed the dense solver of [`crate::ipm`] (tried first by default,
//! [`QpSolver`]); Clarabel is the reference and the fallback.
//!
//! Clarabel solves `min ½ xᵀ P x + qᵀ x  s.t.  A x + s = b,  s ∈ K` (Goulart & Chen, "Clarabel: An
//! interior-point solver for conic programs with quadratic objectives", 2024).
//!
//! Layout (see the crate docs for what the variables mean):
//!
//! | variables `x` (42) | |
//! |---|---|
//! | `0..6`   | `z_L`: left-foot frame acceleration `J_L q̈` (linear, angular; world axes) |
//! | `6..12`  | `z_R`: the same for the right foot |
//! | `12..36` | `λ̃_i = λ_i / σ`, i = 0..8: contact forces (x, y, z; world), scaled by `σ` |
//! | `36..42` | residual root wrench / σ (force, moment; root frame), penalised |
//!
//! | rows of `A` (72) | cone |
//! |---|---|
//! | `6 i + k`, `k = 0..4` | non-negative: no slide (`±` tangential x, `±` tangential z) |
//! | `6 i + 4` | non-negative: no penetration (vertical velocity lower bound) |
//! | `6 i + 5` | non-negative: a labelled contact comes down to the floor (vertical upper bound) |
//! | `48 + 3 i .. 48 + 3 i + 3` | second-order cone `‖(λx, λz)‖ ≤ μ λy` (exact Coulomb cone) |
//!
//! Point `i` belongs to foot `i / 4`; its six box rows touch only that foot's six `z` columns.
use crate::ipm::DenseIpm;
use crate::PhysicsError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Contact points (4 per foot: heel and toe, each widened into a medial and a lateral point).
pub const NP: usize = 8;
/// Contact points per foot.
pub const NP_FOOT: usize = 4;
/// Foot-frame acceleration variables (6 per foot).
pub const NZ: usize = 12;
/// Scaled residual root wrench variables (force, moment; PIP's penalised root "torques").
pub const NRES: usize = 6;
/// QP variables.
pub const NX: usize = NZ + 3 * NP + NRES;
/// Box (non-negative cone) rows: 6 per point.
pub const NBOX: usize = NR * NP;
/// Box rows per point.
pub const NR: usize = 6;
/// All constraint rows.
pub const NROW: usize = NBOX + 3 * NP;
/// Stored entries of the dense upper triangle of `P`.
pub const NP_NNZ: usize = NX * (NX + 1) / 2;
/// Entries of `A` in the z columns (24 box rows per foot column).
const NA_Z: usize = NZ * NR * NP_FOOT;
/// Entries of `A`.
pub const NA_NNZ: usize = NA_Z + 3 * NP;

/// Index of the λ̃ variable of point `i`, component `c` (0 = x, 1 = y, 2 = z).
#[inline(always)]
pub const fn lam(i: usize, c: usize) -> usize {
    NZ + 3 * i + c
}

/// Index of the residual root wrench variable `k` (0..6).
#[inline(always)]
pub const fn res(k: usize) -> usize {
    NZ + 3 * NP + k
}

/// Which of the box rows of a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoxRow {
    /// `a_x ≤ b`.
    XUpper = 0,
    /// `−a_x ≤ b`.
    XLower = 1,
    /// `a_z ≤ b`.
    ZUpper = 2,
    /// `−a_z ≤ b`.
    ZLower = 3,
    /// `−a_y ≤ b` (no penetration).
    YLower = 4,
    /// `a_y ≤ b` (a labelled contact is brought down to the floor and held there).
    YUpper = 5,
}

impl BoxRow {
    pub const ALL: [BoxRow; 6] = [
        BoxRow::XUpper,
        BoxRow::XLower,
        BoxRow::ZUpper,
        BoxRow::ZLower,
        BoxRow::YLower,
        BoxRow::YUpper,
    ];
}

/// The dense solver runs to the configured tolerance times this (its dual residual may end up to
/// [`crate::ipm`]'s slack above it; the comparison tests hold it to Clarabel's objective). A
/// tighter tolerance is beyond the accuracy of its normal equations on this data.
const DENSE_TOL_FACTOR: f64 = 1.0;

/// Which solver [`ContactQp::solve`] tries first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum QpSolver {
    /// The dense interior-point method of [`crate::ipm`], falling back to Clarabel when it does
    /// not converge (default; on the walking clip it converges on 495 of 496 frames).
    #[default]
    Dense,
    /// Clarabel only (the reference).
    Clarabel,
}

/// What one solve returned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpOutcome {
    /// Clarabel's status, or `Solved` when the dense solver converged.
    pub status: SolverStatus,
    /// Iterations of all solvers tried.
    pub iterations: u32,
    /// `Solved` or `AlmostSolved` and a finite solution.
    pub ok: bool,
    /// The dense solver was tried and failed (Clarabel was used instead).
    pub fallback: bool,
}

/// The reduced QP with its persistent Clarabel solver and the dense solver.
pub struct ContactQp {
    solver: DefaultSolver<f64>,
    p_vals: Vec<f64>,
    q: Vec<f64>,
    a_vals: Vec<f64>,
    b: Vec<f64>,
    kind: QpSolver,
    dense: Box<DenseIpm>,
    /// The last solution came from the dense solver.
    used_dense: bool,
    max_iter: u32,
    tol: f64,
}

impl std::fmt::Debug for ContactQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContactQp")
            .field("nx", &NX)
            .field("rows", &NROW)
            .finish_non_exhaustive()
    }
}

/// Solver settings: presolve off and structural zeros kept (in-place updates), no equilibration
/// (its scaling would be frozen at the first frame's data; the variables are scaled by hand
/// instead), no time limit (the result must not depend on the clock), quiet; iterative refinement of
/// the KKT solves optional (off by default: it cost ~40 % of the solve time on the walking clip and
/// the reduced QP is well scaled; `tests` compare against the unreduced QP either way).
fn settings(max_iter: u32, tol: f64, refine: bool) -> Result<DefaultSettings<f64>, PhysicsError> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .equilibrate_enable(false)
        .max_iter(max_iter)
        .time_limit(f64::INFINITY)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .direct_solve_method("qdldl".to_string())
        .max_threads(1)
        .iterative_refinement_enable(refine)
        .build()
        .map_err(|e| PhysicsError::Solver(format!("settings: {e}")))
}

impl ContactQp {
    /// Build the pattern (all values zero except the cone rows and a unit diagonal of `P`) and the
    /// solver. `mu` is the friction coefficient, `max_iter` and `tol` Clarabel's iteration limit and
    /// gap / feasibility tolerances, `refine` turns on Clarabel's iterative refinement.
    pub fn new(mu: f64, max_iter: u32, tol: f64, refine: bool) -> Result<ContactQp, PhysicsError> {
        // P: dense upper triangle, column-major.
        let mut colptr = Vec::with_capacity(NX + 1);
        let mut rowval = Vec::with_capacity(NP_NNZ);
        colptr.push(0);
        for j in 0..NX {
            for i in 0..=j {
                rowval.push(i);
            }
            colptr.push(rowval.len());
        }
        let mut p_vals = vec![0.0; NP_NNZ];
        for j in 0..NX {
            p_vals[p_index(j, j)] = 1.0;
        }
        let p = CscMatrix::new(NX, NX, colptr, rowval, p_vals.clone());

        // A: z columns (20 box rows of the foot's four points), then one cone row per λ̃ column.
        let mut colptr = Vec::with_capacity(NX + 1);
        let mut rowval = Vec::with_capacity(NA_NNZ);
        colptr.push(0);
        for col in 0..NZ {
            let foot = col / 6;
            for r in 0..NR * NP_FOOT {
                rowval.push(NR * NP_FOOT * foot + r);
            }
            colptr.push(rowval.len());
        }
        for i in 0..NP {
            // x → cone row 1, y → cone row 0 (the cone's "t"), z → cone row 2.
            for c in 0..3 {
                let cone_row = match c {
                    0 => 1,
                    1 => 0,
                    _ => 2,
                };
                rowval.push(NBOX + 3 * i + cone_row);
                colptr.push(rowval.len());
            }
        }
        // Residual wrench columns: no constraint rows.
        for _ in 0..NRES {
            colptr.push(rowval.len());
        }
        let mut a_vals = vec![0.0; NA_NNZ];
        for i in 0..NP {
            for c in 0..3 {
                a_vals[NA_Z + 3 * i + c] = if c == 1 { -mu } else { -1.0 };
            }
        }
        let a = CscMatrix::new(NROW, NX, colptr, rowval, a_vals.clone());
        let mut b = vec![0.0; NROW];
        for r in b.iter_mut().take(NBOX) {
            *r = 1.0;
        }
        let q = vec![0.0; NX];
        let mut cones: Vec<SupportedConeT<f64>> = vec![SupportedConeT::NonnegativeConeT(NBOX)];
        for _ in 0..NP {
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings(max_iter, tol, refine)?)
            .map_err(|e| PhysicsError::Solver(format!("construction: {e}")))?;
        if !solver.is_data_update_allowed() {
            return Err(PhysicsError::Solver(
                "Clarabel refuses in-place data updates".into(),
            ));
        }
        Ok(ContactQp {
            solver,
            p_vals,
            q,
            a_vals,
            b,
            kind: QpSolver::Clarabel,
            dense: DenseIpm::new(mu),
            used_dense: false,
            max_iter,
            tol,
        })
    }

    /// Set `P[i][j]` (and by symmetry `P[j][i]`).
    #[inline(always)]
    pub fn set_p(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        self.p_vals[p_index(i, j)] = v;
    }

    /// Add to `P[i][j]` (and by symmetry `P[j][i]`; call once per unordered pair).
    #[inline(always)]
    pub fn add_p(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        self.p_vals[p_index(i, j)] += v;
    }

    /// Zero `P`, `q` and the box rows (coefficients and right-hand sides) before a new frame.
    pub fn clear(&mut self) {
        self.p_vals.fill(0.0);
        self.q.fill(0.0);
        self.a_vals[..NA_Z].fill(0.0);
        self.b[..NBOX].fill(1.0);
    }

    /// The linear cost `q` (NX).
    #[inline(always)]
    pub fn q_mut(&mut self) -> &mut [f64] {
        &mut self.q
    }

    /// Coefficient of foot-acceleration component `c` (0..6, of the point's own foot) in box row
    /// `row` of point `i`.
    #[inline(always)]
    pub fn set_box_coef(&mut self, i: usize, row: BoxRow, c: usize, v: f64) {
        let foot = i / NP_FOOT;
        let k = (6 * foot + c) * NR * NP_FOOT + (i % NP_FOOT) * NR + row as usize;
        self.a_vals[k] = v;
    }

    /// Right-hand side of box row `row` of point `i` (`coef · z ≤ rhs`).
    #[inline(always)]
    pub fn set_box_rhs(&mut self, i: usize, row: BoxRow, v: f64) {
        self.b[NR * i + row as usize] = v;
    }

    /// Change the friction coefficient (cone rows).
    pub fn set_mu(&mut self, mu: f64) {
        for i in 0..NP {
            self.a_vals[NA_Z + 3 * i + 1] = -mu;
        }
    }

    /// Whether the last solution came from the dense solver.
    pub fn last_was_dense(&self) -> bool {
        self.used_dense
    }

    /// Choose the solver tried first (the constructor picks Clarabel).
    pub fn set_solver(&mut self, kind: QpSolver) {
        self.kind = kind;
    }

    /// Copy the values into the dense solver's layout.
    fn load_dense(&mut self) {
        let d = &mut *self.dense;
        for j in 0..NX {
            for i in 0..=j {
                let v = self.p_vals[p_index(i, j)];
                d.p[i][j] = v;
                d.p[j][i] = v;
            }
        }
        d.q.copy_from_slice(&self.q);
        for i in 0..NP {
            let foot = i / NP_FOOT;
            for k in 0..NR {
                for c in 0..6 {
                    d.box_a[NR * i + k][c] =
                        self.a_vals[(6 * foot + c) * NR * NP_FOOT + (i % NP_FOOT) * NR + k];
                }
                d.box_b[NR * i + k] = self.b[NR * i + k];
            }
        }
        d.mu = -self.a_vals[NA_Z + 1];
    }

    /// Solve with the dense solver first (when chosen), falling back to Clarabel.
    pub fn solve(&mut self) -> QpOutcome {
        let mut iterations = 0;
        let mut fallback = false;
        if self.kind == QpSolver::Dense {
            self.load_dense();
            let out = self.dense.solve(self.max_iter, DENSE_TOL_FACTOR * self.tol);
            iterations = out.iterations;
            if out.converged && self.dense.x().iter().all(|x| x.is_finite()) {
                self.used_dense = true;
                return QpOutcome {
                    status: SolverStatus::Solved,
                    iterations,
                    ok: true,
                    fallback: false,
                };
            }
            fallback = true;
        }
        let mut out = self.solve_clarabel();
        out.iterations += iterations;
        out.fallback = fallback;
        out
    }

    /// Copy the values into Clarabel and solve.
    pub fn solve_clarabel(&mut self) -> QpOutcome {
        self.used_dense = false;
        let up = self
            .solver
            .update_P(&self.p_vals)
            .and_then(|_| self.solver.update_q(&self.q))
            .and_then(|_| self.solver.update_A(&self.a_vals))
            .and_then(|_| self.solver.update_b(&self.b));
        if up.is_err() {
            return QpOutcome {
                status: SolverStatus::NumericalError,
                iterations: 0,
                ok: false,
                fallback: false,
            };
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        let ok = matches!(
            sol.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) && sol.x.iter().all(|x| x.is_finite());
        QpOutcome {
            status: sol.status,
            iterations: sol.iterations,
            ok,
            fallback: false,
        }
    }

    /// Solve with the dense solver only (no fallback; tests and comparisons).
    pub fn solve_dense_only(&mut self) -> crate::ipm::IpmOutcome {
        self.load_dense();
        let out = self.dense.solve(self.max_iter, DENSE_TOL_FACTOR * self.tol);
        self.used_dense = true;
        out
    }

    /// Objective `½ xᵀ P x + qᵀ x` and largest constraint violation (box rows, cones) of `x`
    /// for the current data.
    pub fn evaluate(&mut self, x: &[f64; NX]) -> (f64, f64) {
        self.load_dense();
        (self.dense.objective(x), self.dense.violation(x))
    }

    /// The box rows as dense `(coefficients on z, right-hand sides)` (tests).
    #[cfg(test)]
    pub(crate) fn box_rows_dense(&self) -> (Vec<[f64; NZ]>, Vec<f64>) {
        let mut a = vec![[0.0; NZ]; NBOX];
        for i in 0..NP {
            let foot = i / NP_FOOT;
            for k in 0..NR {
                for c in 0..6 {
                    a[NR * i + k][6 * foot + c] =
                        self.a_vals[(6 * foot + c) * NR * NP_FOOT + (i % NP_FOOT) * NR + k];
                }
            }
        }
        (a, self.b[..NBOX].to_vec())
    }

    /// The last solution (NX).
    #[inline(always)]
    pub fn x(&self) -> &[f64] {
        if self.used_dense {
            self.dense.x()
        } else {
            &self.solver.solution.x
        }
    }
}

/// Position of `P[i][j]`, `i ≤ j`, in the dense upper-triangular CSC value array.
#[inline(always)]
pub const fn p_index(i: usize, j: usize) -> usize {
    j * (j + 1) / 2 + i
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    /// Minimise ½‖λ − t‖² over the cone: the result is the Euclidean projection onto the Lorentz
    /// cone `{‖(x, z)‖ ≤ μ y}`, known in closed form (Boyd & Vandenberghe, ex. 8.3(c), rescaled).
    #[test]
    fn projection_onto_friction_cone() {
        let mu = 0.6;
        let mut qp = ContactQp::new(mu, 50, 1e-9, true).unwrap();
        qp.clear();
        for j in 0..NX {
            qp.set_p(j, j, 1.0);
        }
        // Target tangential force too large for its normal force: (3, 2, 4) → ‖t‖ = 5 > 0.6·2.
        let t = [3.0, 2.0, 4.0];
        for c in 0..3 {
            qp.q_mut()[lam(0, c)] = -t[c];
        }
        // Other points: target inside the cone (stays), z: targets 0.
        qp.q_mut()[lam(1, 1)] = -1.0;
        let out = qp.solve();
        assert!(out.ok, "{out:?}");
        // Projection of (s, v) = (μ y, (x, z)) onto the standard cone ‖v‖ ≤ s, in the scaled
        // coordinates u = (y, x, z) with weights: minimise (y−ty)² + |v−tv|² s.t. |v| ≤ μ y.
        // Closed form: on the boundary, v = ρ tv/|tv|, y = ρ/μ with ρ minimising
        // (ρ/μ − ty)² + (ρ − |tv|)²  =>  ρ = (ty/μ + |tv|) / (1/μ² + 1).
        let tv = (t[0] * t[0] + t[2] * t[2]).sqrt();
        let rho = (t[1] / mu + tv) / (1.0 / (mu * mu) + 1.0);
        let expect = [rho * t[0] / tv, rho / mu, rho * t[2] / tv];
        let x = qp.x();
        for c in 0..3 {
            assert!(
                (x[lam(0, c)] - expect[c]).abs() < 1e-6,
                "{c}: {} vs {}",
                x[lam(0, c)],
                expect[c]
            );
        }
        assert!((x[lam(1, 1)] - 1.0).abs() < 1e-6);
        assert!(x[lam(1, 0)].abs() < 1e-6);
    }

    /// Box rows clip the foot accelerations: minimise ½‖z − t‖² with `z_lin,x ≤ 1`, and a row
    /// mixing linear and angular parts (`a_x = z_lin,x + (ω̇ × r)_x`).
    #[test]
    fn box_rows_clip_accelerations() {
        let mut qp = ContactQp::new(0.6, 50, 1e-9, true).unwrap();
        qp.clear();
        for j in 0..NX {
            qp.set_p(j, j, 1.0);
        }
        qp.q_mut()[0] = -5.0; // target z_L,lin,x = 5
        qp.q_mut()[6 + 1] = 3.0; // target z_R,lin,y = −3
        qp.set_box_coef(0, BoxRow::XUpper, 0, 1.0);
        qp.set_box_rhs(0, BoxRow::XUpper, 1.0);
        // Right foot point 4: −a_y ≤ 2 with a_y = z_lin,y  =>  z_lin,y ≥ −2.
        qp.set_box_coef(4, BoxRow::YLower, 1, -1.0);
        qp.set_box_rhs(4, BoxRow::YLower, 2.0);
        let out = qp.solve();
        assert!(out.ok, "{out:?}");
        assert!((qp.x()[0] - 1.0).abs() < 1e-6, "{}", qp.x()[0]);
        assert!((qp.x()[7] + 2.0).abs() < 1e-6, "{}", qp.x()[7]);
        // Re-solve with new values in place: the bound moves.
        qp.set_box_rhs(0, BoxRow::XUpper, 2.5);
        let out = qp.solve();
        assert!(out.ok);
        assert!((qp.x()[0] - 2.5).abs() < 1e-6);
    }

    /// Coupled objective (off-diagonal P) with a cone: λ pushes against an acceleration variable.
    #[test]
    fn coupled_objective_matches_kkt() {
        // minimise ½ (z0 − λ0y)² + ½ ε (z0² + λ̃²) − 10 z0: unconstrained optimum inside the cone.
        let mut qp = ContactQp::new(0.6, 50, 1e-10, true).unwrap();
        qp.clear();
        let eps = 0.1;
        for j in 0..NX {
            qp.set_p(j, j, eps);
        }
        let y = lam(0, 1);
        qp.add_p(0, 0, 1.0);
        qp.add_p(y, y, 1.0);
        qp.add_p(0, y, -1.0);
        qp.q_mut()[0] = -10.0;
        let out = qp.solve();
        assert!(out.ok);
        // Stationarity: (1+ε) z − λ = 10, −z + (1+ε) λ = 0  =>  z = 10 (1+ε) / ((1+ε)² − 1).
        let z = 10.0 * (1.0 + eps) / ((1.0 + eps) * (1.0 + eps) - 1.0);
        let l = z / (1.0 + eps);
        assert!((qp.x()[0] - z).abs() < 1e-5 * z, "{} vs {z}", qp.x()[0]);
        assert!((qp.x()[y] - l).abs() < 1e-5 * z);
    }
}
