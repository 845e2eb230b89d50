//! A dense primal-dual interior-point solver specialised to the reduced contact QP (42 variables,
//! 48 non-negative rows, 8 three-dimensional second-order cones), allocation-free.
//!
//! Problem (Clarabel's form, see [`crate::qp`]): `min ½ xᵀ P x + qᵀ x  s.t.  A x + s = b, s ∈ K`,
//! `K = R₊⁴⁸ × (SOC₃)⁸`. The structure of `A` is fixed: box row `6 i + k` touches only the six `z`
//! columns of point `i`'s foot; cone `i` is `s = (μ λ̃_y, λ̃_x, λ̃_z)` (`b = 0`).
//!
//! Method: Mehrotra predictor–corrector with Nesterov–Todd scaling, as in CVXOPT's `coneqp`
//! (Vandenberghe, "The CVXOPT linear and quadratic cone program solvers", 2010, §§ 1–4; the NT
//! scaling of a second-order cone is § 4.2 there, or Nesterov & Todd 1998). Each iteration
//! eliminates `s` and `z` and solves the 42 × 42 normal equations
//! `(P + Aᵀ W⁻² A) Δx = r` by a dense Cholesky factorisation (Golub & Van Loan § 4.2), which the
//! problem's size makes cheaper than Clarabel's sparse LDLᵀ of the 114 × 114 quasi-definite KKT
//! system with its generic bookkeeping. The one factorisation serves both the affine and the
//! corrector solve. The starting point is CVXOPT's (least-squares point, shifted into the cone).
//!
//! The solver reports failure (not converged in `max_iter`, non-finite, Cholesky breakdown) and
//! the caller falls back to Clarabel; `optimiser::tests` compare both on the walking clip.
use crate::dense::{backward_solve, cholesky_in_place, forward_solve};
use crate::qp::{lam, NBOX, NP, NP_FOOT, NR, NROW, NX};

/// How far (× the tolerance) the scaled dual residual may be when the primal residual and the gap
/// meet the tolerance (Clarabel's "almost solved" allows 500 ×).
const DUAL_SLACK: f64 = 100.0;

/// Degree of the cone (each non-negative row counts 1, each second-order cone 1).
const DEGREE: f64 = (NBOX + NP) as f64;

/// Problem data and workspace of the dense solver.
#[derive(Clone)]
pub struct DenseIpm {
    /// Full symmetric `P` (both triangles).
    pub p: [[f64; NX]; NX],
    pub q: [f64; NX],
    /// Box rows: coefficients on the six `z` columns of the row's foot.
    pub box_a: [[f64; 6]; NBOX],
    /// Right-hand sides of the box rows.
    pub box_b: [f64; NBOX],
    /// Friction coefficient (cone rows).
    pub mu: f64,
    x: [f64; NX],
    s: [f64; NROW],
    z: [f64; NROW],
    h: [[f64; NX]; NX],
    /// Scaling of the non-negative rows: `w_r = sqrt(s_r / z_r)`.
    wnn: [f64; NBOX],
    /// Scaling of each second-order cone: `W`, `W⁻¹`, `W²`, `W⁻²` (3 × 3, symmetric).
    wsoc: [[[f64; 3]; 3]; NP],
    wisoc: [[[f64; 3]; 3]; NP],
    w2soc: [[[f64; 3]; 3]; NP],
    wi2soc: [[[f64; 3]; 3]; NP],
    lambda: [f64; NROW],
    /// `det λ` per cone.
    ldet: [f64; NP],
}

impl std::fmt::Debug for DenseIpm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseIpm").finish_non_exhaustive()
    }
}

/// What a dense solve returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IpmOutcome {
    pub converged: bool,
    pub iterations: u32,
}

/// Column of `x` and coefficient of cone `i`'s component `j` (`s_j = −A x`, `b = 0`).
#[inline(always)]
fn cone_col(i: usize, j: usize) -> usize {
    match j {
        0 => lam(i, 1),
        1 => lam(i, 0),
        _ => lam(i, 2),
    }
}

#[inline(always)]
fn foot_col(r: usize) -> usize {
    6 * ((r / NR) / NP_FOOT)
}

#[inline(always)]
fn mat3(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

#[inline(always)]
fn get3(v: &[f64], k: usize) -> [f64; 3] {
    [v[k], v[k + 1], v[k + 2]]
}

#[inline(always)]
fn set3(v: &mut [f64], k: usize, a: [f64; 3]) {
    v[k] = a[0];
    v[k + 1] = a[1];
    v[k + 2] = a[2];
}

/// Jordan product of the second-order cone: `u ∘ v = (uᵀv, u₀ v₁ + v₀ u₁)`.
#[inline(always)]
fn soc_prod(u: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    [
        u[0] * v[0] + u[1] * v[1] + u[2] * v[2],
        u[0] * v[1] + v[0] * u[1],
        u[0] * v[2] + v[0] * u[2],
    ]
}

/// Solve `λ ∘ u = r` for `u` (λ in the interior of the cone, `det = λ₀² − ‖λ₁‖²` passed in:
/// computed as `sqrt(det s · det z)` it has no cancellation).
#[inline(always)]
fn soc_div(l: [f64; 3], det: f64, r: [f64; 3]) -> [f64; 3] {
    let u0 = (l[0] * r[0] - l[1] * r[1] - l[2] * r[2]) / det;
    [u0, (r[1] - u0 * l[1]) / l[0], (r[2] - u0 * l[2]) / l[0]]
}

/// Smallest "eigenvalue" `s₀ − ‖s₁‖` of a second-order cone element.
#[inline(always)]
fn soc_min(s: [f64; 3]) -> f64 {
    s[0] - (s[1] * s[1] + s[2] * s[2]).sqrt()
}

/// Largest `α ≥ 0` (capped by `cap`) with `s + α d` in the second-order cone (`s` interior): the
/// first positive root of `(s₀ + α d₀)² − ‖s₁ + α d₁‖² = 0`.
fn soc_step(s: [f64; 3], d: [f64; 3], cap: f64) -> f64 {
    let a = d[0] * d[0] - d[1] * d[1] - d[2] * d[2];
    let b = 2.0 * (s[0] * d[0] - s[1] * d[1] - s[2] * d[2]);
    let c = s[0] * s[0] - s[1] * s[1] - s[2] * s[2];
    let mut best = cap;
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        // No real root: the line stays inside (c > 0 and a > 0).
        return best;
    }
    let sq = disc.sqrt();
    let qq = -0.5 * (b + b.signum() * sq);
    for root in [qq / a, c / qq] {
        if root.is_finite() && root > 0.0 && root < best {
            best = root;
        }
    }
    // Also keep s₀ + α d₀ ≥ 0 (the other nappe).
    if d[0] < 0.0 {
        best = best.min(-s[0] / d[0]);
    }
    best
}

impl DenseIpm {
    pub fn new(mu: f64) -> Box<DenseIpm> {
        Box::new(DenseIpm {
            p: [[0.0; NX]; NX],
            q: [0.0; NX],
            box_a: [[0.0; 6]; NBOX],
            box_b: [1.0; NBOX],
            mu,
            x: [0.0; NX],
            s: [0.0; NROW],
            z: [0.0; NROW],
            h: [[0.0; NX]; NX],
            wnn: [0.0; NBOX],
            wsoc: [[[0.0; 3]; 3]; NP],
            wisoc: [[[0.0; 3]; 3]; NP],
            w2soc: [[[0.0; 3]; 3]; NP],
            wi2soc: [[[0.0; 3]; 3]; NP],
            lambda: [0.0; NROW],
            ldet: [1.0; NP],
        })
    }

    /// The last iterate (the solution after a converged solve).
    pub fn x(&self) -> &[f64; NX] {
        &self.x
    }

    fn cone_coef(&self, j: usize) -> f64 {
        if j == 0 {
            -self.mu
        } else {
            -1.0
        }
    }

    /// `y = A x`.
    fn a_mul(&self, x: &[f64; NX], y: &mut [f64; NROW]) {
        for r in 0..NBOX {
            let f = foot_col(r);
            let a = &self.box_a[r];
            y[r] = (0..6).map(|c| a[c] * x[f + c]).sum();
        }
        for i in 0..NP {
            for j in 0..3 {
                y[NBOX + 3 * i + j] = self.cone_coef(j) * x[cone_col(i, j)];
            }
        }
    }

    /// `y = Aᵀ v`.
    fn at_mul(&self, v: &[f64; NROW], y: &mut [f64; NX]) {
        y.fill(0.0);
        for r in 0..NBOX {
            let f = foot_col(r);
            for c in 0..6 {
                y[f + c] += self.box_a[r][c] * v[r];
            }
        }
        for i in 0..NP {
            for j in 0..3 {
                y[cone_col(i, j)] += self.cone_coef(j) * v[NBOX + 3 * i + j];
            }
        }
    }

    fn b(&self, r: usize) -> f64 {
        if r < NBOX {
            self.box_b[r]
        } else {
            0.0
        }
    }

    /// `H = P + Aᵀ D A` with `D` = `d` on the box rows and `dsoc` on the cones (lower triangle
    /// used), then its Cholesky factor. Returns `false` on breakdown.
    fn factor(&mut self, use_scaling: bool) -> bool {
        self.h = self.p;
        for r in 0..NBOX {
            let d = if use_scaling {
                1.0 / (self.wnn[r] * self.wnn[r])
            } else {
                1.0
            };
            let f = foot_col(r);
            let a = self.box_a[r];
            for c in 0..6 {
                let ac = d * a[c];
                if ac == 0.0 {
                    continue;
                }
                for e in 0..6 {
                    self.h[f + c][f + e] += ac * a[e];
                }
            }
        }
        for i in 0..NP {
            for j in 0..3 {
                for k in 0..3 {
                    let d = if use_scaling {
                        self.wi2soc[i][j][k]
                    } else if j == k {
                        1.0
                    } else {
                        0.0
                    };
                    self.h[cone_col(i, j)][cone_col(i, k)] +=
                        self.cone_coef(j) * self.cone_coef(k) * d;
                }
            }
        }
        // A tiny relative ridge against round-off.
        let dmax = (0..NX).map(|k| self.h[k][k].abs()).fold(0.0, f64::max);
        for k in 0..NX {
            self.h[k][k] += 1e-13 * dmax;
        }
        cholesky_in_place(&mut self.h)
    }

    /// NT scaling of the current `(s, z)` and `λ = W z`. Returns `false` when a point left the
    /// interior.
    fn scaling(&mut self) -> bool {
        for r in 0..NBOX {
            let (s, z) = (self.s[r], self.z[r]);
            if !(s > 0.0 && z > 0.0) {
                return false;
            }
            self.wnn[r] = (s / z).sqrt();
            self.lambda[r] = (s * z).sqrt();
        }
        for i in 0..NP {
            let k = NBOX + 3 * i;
            let s = get3(&self.s, k);
            let z = get3(&self.z, k);
            // det = (x₀ − ‖x₁‖)(x₀ + ‖x₁‖): no cancellation near the boundary.
            let s1 = (s[1] * s[1] + s[2] * s[2]).sqrt();
            let z1 = (z[1] * z[1] + z[2] * z[2]).sqrt();
            let ds = (s[0] - s1) * (s[0] + s1);
            let dz = (z[0] - z1) * (z[0] + z1);
            if !(ds > 0.0 && dz > 0.0 && s[0] > 0.0 && z[0] > 0.0) {
                return false;
            }
            let (ns, nz) = (ds.sqrt(), dz.sqrt());
            let sb = [s[0] / ns, s[1] / ns, s[2] / ns];
            let zb = [z[0] / nz, z[1] / nz, z[2] / nz];
            let gamma = ((1.0 + sb[0] * zb[0] + sb[1] * zb[1] + sb[2] * zb[2]) * 0.5).sqrt();
            // w̄ = (s̄ + J z̄) / (2γ), unit "determinant"; W² = η² (2 w̄ w̄ᵀ − J).
            let wb = [
                (sb[0] + zb[0]) / (2.0 * gamma),
                (sb[1] - zb[1]) / (2.0 * gamma),
                (sb[2] - zb[2]) / (2.0 * gamma),
            ];
            let eta = (ns / nz).sqrt();
            // v = w̄^{1/2} = (w̄ + e) / sqrt(2 (w̄₀ + 1)); W = η (2 v vᵀ − J).
            let nv = (2.0 * (wb[0] + 1.0)).sqrt();
            let v = [(wb[0] + 1.0) / nv, wb[1] / nv, wb[2] / nv];
            let jv = [v[0], -v[1], -v[2]];
            let jw = [wb[0], -wb[1], -wb[2]];
            let jd = [1.0, -1.0, -1.0];
            for a in 0..3 {
                for c in 0..3 {
                    let jac = if a == c { jd[a] } else { 0.0 };
                    self.wsoc[i][a][c] = eta * (2.0 * v[a] * v[c] - jac);
                    self.wisoc[i][a][c] = (2.0 * jv[a] * jv[c] - jac) / eta;
                    self.w2soc[i][a][c] = eta * eta * (2.0 * wb[a] * wb[c] - jac);
                    self.wi2soc[i][a][c] = (2.0 * jw[a] * jw[c] - jac) / (eta * eta);
                }
            }
            let l = mat3(&self.wsoc[i], z);
            set3(&mut self.lambda, k, l);
            self.ldet[i] = ns * nz;
        }
        true
    }

    /// Solve the Newton system for the right-hand side `d_c` of the scaled complementarity row
    /// (`W Δz + W⁻¹ Δs = d_c`), with residuals `rp = A x + s − b`, `rd = P x + q + Aᵀ z`.
    fn newton_once(
        &self,
        rp: &[f64; NROW],
        rd: &[f64; NX],
        dc: &[f64; NROW],
        dx: &mut [f64; NX],
        dz: &mut [f64; NROW],
        ds: &mut [f64; NROW],
    ) {
        // t = rp + W d_c; W⁻² t.
        let mut wdc = [0.0; NROW];
        for r in 0..NBOX {
            wdc[r] = self.wnn[r] * dc[r];
        }
        for i in 0..NP {
            let k = NBOX + 3 * i;
            set3(&mut wdc, k, mat3(&self.wsoc[i], get3(dc, k)));
        }
        let mut t = [0.0; NROW];
        for r in 0..NROW {
            t[r] = rp[r] + wdc[r];
        }
        let mut wt = [0.0; NROW];
        self.apply_wi2(&t, &mut wt);
        let mut rhs = [0.0; NX];
        self.at_mul(&wt, &mut rhs);
        for k in 0..NX {
            rhs[k] = -rd[k] - rhs[k];
        }
        forward_solve(&self.h, &mut rhs);
        backward_solve(&self.h, &mut rhs);
        *dx = rhs;
        // Δz = W⁻² (A Δx + t), Δs = W d_c − W² Δz.
        let mut adx = [0.0; NROW];
        self.a_mul(dx, &mut adx);
        for r in 0..NROW {
            adx[r] += t[r];
        }
        self.apply_wi2(&adx, dz);
        for r in 0..NBOX {
            ds[r] = wdc[r] - self.wnn[r] * self.wnn[r] * dz[r];
        }
        for i in 0..NP {
            let k = NBOX + 3 * i;
            let w2dz = mat3(&self.w2soc[i], get3(dz, k));
            set3(
                ds,
                k,
                [wdc[k] - w2dz[0], wdc[k + 1] - w2dz[1], wdc[k + 2] - w2dz[2]],
            );
        }
    }

    /// [`Self::newton_once`] plus (when `refine`) one step of iterative refinement on the
    /// unreduced Newton system (the normal equations lose accuracy as `W⁻²` grows near the
    /// solution). Both the predictor and the corrector are refined: without it on the predictor
    /// the objective drifted to 3e-5 (relative) from Clarabel's on one walking frame.
    #[allow(clippy::too_many_arguments)]
    fn newton(
        &self,
        rp: &[f64; NROW],
        rd: &[f64; NX],
        dc: &[f64; NROW],
        dx: &mut [f64; NX],
        dz: &mut [f64; NROW],
        ds: &mut [f64; NROW],
        refine: bool,
    ) {
        self.newton_once(rp, rd, dc, dx, dz, ds);
        if !refine {
            return;
        }
        // Residuals r1 = −rd − (P Δx + Aᵀ Δz), r2 = −rp − (A Δx + Δs), r3 = d_c − (W Δz + W⁻¹ Δs).
        let mut r1 = [0.0; NX];
        self.at_mul(dz, &mut r1);
        for k in 0..NX {
            let px: f64 = self.p[k].iter().zip(dx.iter()).map(|(a, b)| a * b).sum();
            r1[k] = -rd[k] - px - r1[k];
        }
        let mut r2 = [0.0; NROW];
        self.a_mul(dx, &mut r2);
        for r in 0..NROW {
            r2[r] = -rp[r] - r2[r] - ds[r];
        }
        let mut r3 = [0.0; NROW];
        for r in 0..NBOX {
            r3[r] = dc[r] - self.wnn[r] * dz[r] - ds[r] / self.wnn[r];
        }
        for i in 0..NP {
            let k = NBOX + 3 * i;
            let a = mat3(&self.wsoc[i], get3(dz, k));
            let b = mat3(&self.wisoc[i], get3(ds, k));
            set3(
                &mut r3,
                k,
                [
                    dc[k] - a[0] - b[0],
                    dc[k + 1] - a[1] - b[1],
                    dc[k + 2] - a[2] - b[2],
                ],
            );
        }
        for x in r1.iter_mut() {
            *x = -*x;
        }
        for x in r2.iter_mut() {
            *x = -*x;
        }
        let (mut cx, mut cz, mut cs) = ([0.0; NX], [0.0; NROW], [0.0; NROW]);
        self.newton_once(&r2, &r1, &r3, &mut cx, &mut cz, &mut cs);
        for k in 0..NX {
            dx[k] += cx[k];
        }
        for r in 0..NROW {
            dz[r] += cz[r];
            ds[r] += cs[r];
        }
    }

    fn apply_wi2(&self, v: &[f64; NROW], y: &mut [f64; NROW]) {
        for r in 0..NBOX {
            y[r] = v[r] / (self.wnn[r] * self.wnn[r]);
        }
        for i in 0..NP {
            let k = NBOX + 3 * i;
            set3(y, k, mat3(&self.wi2soc[i], get3(v, k)));
        }
    }

    /// Largest step in `(0, 1]`-scale keeping `s + α Δs` and `z + α Δz` in the cone.
    fn max_step(&self, ds: &[f64; NROW], dz: &[f64; NROW]) -> f64 {
        let mut a = f64::INFINITY;
        for r in 0..NBOX {
            if ds[r] < 0.0 {
                a = a.min(-self.s[r] / ds[r]);
            }
            if dz[r] < 0.0 {
                a = a.min(-self.z[r] / dz[r]);
            }
        }
        for i in 0..NP {
            let k = NBOX + 3 * i;
            a = soc_step(get3(&self.s, k), get3(ds, k), a);
            a = soc_step(get3(&self.z, k), get3(dz, k), a);
        }
        a
    }

    /// Solve to tolerance `tol` (primal and dual residuals relative to the data, duality gap
    /// absolute or relative) in at most `max_iter` iterations.
    pub fn solve(&mut self, max_iter: u32, tol: f64) -> IpmOutcome {
        let fail = |it| IpmOutcome {
            converged: false,
            iterations: it,
        };
        // Start (CVXOPT): x = argmin ½xᵀPx + qᵀx + ½‖Ax − b‖², s = b − Ax, z = Ax − b, each
        // shifted into the interior.
        if !self.factor(false) {
            return fail(0);
        }
        let mut bv = [0.0; NROW];
        for (r, b) in bv.iter_mut().enumerate() {
            *b = self.b(r);
        }
        let mut x = [0.0; NX];
        self.at_mul(&bv, &mut x);
        for k in 0..NX {
            x[k] -= self.q[k];
        }
        forward_solve(&self.h, &mut x);
        backward_solve(&self.h, &mut x);
        self.x = x;
        let mut ax = [0.0; NROW];
        self.a_mul(&self.x, &mut ax);
        for r in 0..NROW {
            self.s[r] = bv[r] - ax[r];
            self.z[r] = ax[r] - bv[r];
        }
        for v in [&mut self.s, &mut self.z] {
            let mut m = f64::INFINITY;
            for x in v.iter().take(NBOX) {
                m = m.min(*x);
            }
            for i in 0..NP {
                m = m.min(soc_min(get3(&v[..], NBOX + 3 * i)));
            }
            let shift = 1.0 + (-m).max(0.0);
            for x in v.iter_mut().take(NBOX) {
                *x += shift;
            }
            for i in 0..NP {
                v[NBOX + 3 * i] += shift;
            }
        }
        let bnorm = bv.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let qnorm = self.q.iter().fold(0.0f64, |a, b| a.max(b.abs()));

        let mut rp = [0.0; NROW];
        let mut rd = [0.0; NX];
        let (mut dx, mut dz, mut ds) = ([0.0; NX], [0.0; NROW], [0.0; NROW]);
        let mut dc = [0.0; NROW];
        // Best iterate so far that meets 10 × the tolerances (returned when the iteration stalls:
        // near the solution the normal equations lose accuracy, as in any IPM; Clarabel's
        // "almost solved" plays the same role).
        let mut best: Option<(f64, [f64; NX])> = None;
        let mut last_merit = f64::INFINITY;
        let mut done = 0;
        for it in 0..max_iter {
            done = it;
            // Residuals.
            self.a_mul(&self.x, &mut ax);
            let mut pres = 0.0f64;
            let mut ps = 0.0f64;
            for r in 0..NROW {
                rp[r] = ax[r] + self.s[r] - bv[r];
                pres = pres.max(rp[r].abs());
                ps = ps.max(ax[r].abs()).max(self.s[r].abs());
            }
            let mut atz = [0.0; NX];
            self.at_mul(&self.z, &mut atz);
            let mut dres = 0.0f64;
            let mut ds_ = 0.0f64;
            let mut xpx = 0.0;
            let mut qx = 0.0;
            for k in 0..NX {
                let px: f64 = self.p[k].iter().zip(&self.x).map(|(a, b)| a * b).sum();
                rd[k] = px + self.q[k] + atz[k];
                dres = dres.max(rd[k].abs());
                ds_ = ds_.max(px.abs()).max(atz[k].abs());
                xpx += px * self.x[k];
                qx += self.q[k] * self.x[k];
            }
            let gap: f64 = self.s.iter().zip(&self.z).map(|(a, b)| a * b).sum();
            let pobj = 0.5 * xpx + qx;
            if !(gap.is_finite() && pres.is_finite() && dres.is_finite()) {
                return fail(it);
            }
            let gap_ok = |t: f64| gap <= t || gap <= t * pobj.abs();
            let pres_s = pres / bnorm.max(ps).max(1.0);
            let dres_s = dres / qnorm.max(ds_).max(1.0);
            let merit = pres_s.max(dres_s);
            // Converged; or primal feasible and optimal with a dual residual within 100 × the
            // tolerance (the normal equations' round-off makes it creep up near the solution when
            // P has large entries: the pinned residual wrench), which further iterations would
            // not improve.
            if pres_s <= tol && gap_ok(tol) && dres_s <= DUAL_SLACK * tol {
                return IpmOutcome {
                    converged: true,
                    iterations: it,
                };
            }
            if merit <= DUAL_SLACK * tol
                && gap_ok(DUAL_SLACK * tol)
                && best.is_none_or(|(m, _)| merit < m)
            {
                best = Some((merit, self.x));
            }
            if merit > 10.0 * last_merit && merit > DUAL_SLACK * tol {
                break;
            }
            last_merit = merit;
            let mu = gap / DEGREE;
            if !self.scaling() || !self.factor(true) {
                break;
            }
            // Affine (predictor) direction: λ ∘ (W Δz + W⁻¹ Δs) = −λ ∘ λ  =>  d_c = −λ.
            for r in 0..NROW {
                dc[r] = -self.lambda[r];
            }
            self.newton(&rp, &rd, &dc, &mut dx, &mut dz, &mut ds, true);
            let aaff = self.max_step(&ds, &dz).min(1.0);
            let mut gaff = 0.0;
            for r in 0..NROW {
                gaff += (self.s[r] + aaff * ds[r]) * (self.z[r] + aaff * dz[r]);
            }
            let sigma = (gaff / gap).clamp(0.0, 1.0).powi(3);
            // Corrector: λ ∘ (W Δz + W⁻¹ Δs) = −λ∘λ − (W⁻¹Δs_a) ∘ (W Δz_a) + σ μ e.
            for r in 0..NBOX {
                let w = self.wnn[r];
                let l = self.lambda[r];
                let rc = l * l + (ds[r] / w) * (dz[r] * w) - sigma * mu;
                dc[r] = -rc / l;
            }
            for i in 0..NP {
                let k = NBOX + 3 * i;
                let l = get3(&self.lambda, k);
                let a = mat3(&self.wisoc[i], get3(&ds, k));
                let b = mat3(&self.wsoc[i], get3(&dz, k));
                let ll = soc_prod(l, l);
                let ab = soc_prod(a, b);
                let rc = [ll[0] + ab[0] - sigma * mu, ll[1] + ab[1], ll[2] + ab[2]];
                let u = soc_div(l, self.ldet[i], rc);
                set3(&mut dc, k, [-u[0], -u[1], -u[2]]);
            }
            self.newton(&rp, &rd, &dc, &mut dx, &mut dz, &mut ds, true);
            let alpha = (0.99 * self.max_step(&ds, &dz)).min(1.0);
            if !(alpha.is_finite() && alpha > 1e-10) {
                break;
            }
            for k in 0..NX {
                self.x[k] += alpha * dx[k];
            }
            for r in 0..NROW {
                self.s[r] += alpha * ds[r];
                self.z[r] += alpha * dz[r];
            }
        }
        match best {
            Some((_, x)) => {
                self.x = x;
                IpmOutcome {
                    converged: true,
                    iterations: done,
                }
            }
            None => fail(done),
        }
    }

    /// Objective `½ xᵀ P x + qᵀ x` at `x`.
    pub fn objective(&self, x: &[f64]) -> f64 {
        let mut o = 0.0;
        for k in 0..NX {
            let px: f64 = self.p[k].iter().zip(x).map(|(a, b)| a * b).sum();
            o += 0.5 * px * x[k] + self.q[k] * x[k];
        }
        o
    }

    /// Largest constraint violation of `x`, scaled: box rows `max(0, A x − b)` and cones
    /// `max(0, ‖(λ̃x, λ̃z)‖ − μ λ̃y)`, divided by `max(1, ‖b‖∞)` (the box rows' right-hand sides
    /// are accelerations up to ~10³ m/s²).
    pub fn violation(&self, x: &[f64; NX]) -> f64 {
        let mut ax = [0.0; NROW];
        self.a_mul(x, &mut ax);
        let mut v = 0.0f64;
        for (r, a) in ax.iter().enumerate().take(NBOX) {
            v = v.max(a - self.box_b[r]);
        }
        for i in 0..NP {
            let s = [
                -ax[NBOX + 3 * i],
                -ax[NBOX + 3 * i + 1],
                -ax[NBOX + 3 * i + 2],
            ];
            v = v.max(-soc_min(s));
        }
        v / self.box_b.iter().fold(1.0f64, |a, b| a.max(b.abs()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nt_scaling_identities() {
        let mut ipm = DenseIpm::new(0.6);
        ipm.s.fill(1.0);
        ipm.z.fill(1.0);
        for i in 0..NP {
            set3(&mut ipm.s, NBOX + 3 * i, [1.0, 0.0, 0.0]);
            set3(&mut ipm.z, NBOX + 3 * i, [1.0, 0.0, 0.0]);
        }
        let s = [2.0, 0.5, -1.2];
        let z = [1.5, -0.7, 0.3];
        set3(&mut ipm.s, NBOX, s);
        set3(&mut ipm.z, NBOX, z);
        assert!(ipm.scaling());
        // W² z = s, W⁻¹ s = W z, W W⁻¹ = I, W⁻² W² = I.
        let w2z = mat3(&ipm.w2soc[0], z);
        let wis = mat3(&ipm.wisoc[0], s);
        let wz = mat3(&ipm.wsoc[0], z);
        for k in 0..3 {
            assert!((w2z[k] - s[k]).abs() < 1e-12, "{w2z:?} vs {s:?}");
            assert!((wis[k] - wz[k]).abs() < 1e-12);
            for c in 0..3 {
                let i: f64 = (0..3).map(|m| ipm.wsoc[0][k][m] * ipm.wisoc[0][m][c]).sum();
                let i2: f64 = (0..3)
                    .map(|m| ipm.w2soc[0][k][m] * ipm.wi2soc[0][m][c])
                    .sum();
                let e = if k == c { 1.0 } else { 0.0 };
                assert!((i - e).abs() < 1e-12 && (i2 - e).abs() < 1e-12);
            }
        }
        // Jordan division inverts the product.
        let d = wz[0] * wz[0] - wz[1] * wz[1] - wz[2] * wz[2];
        let u = soc_div(wz, d, soc_prod(wz, s));
        for k in 0..3 {
            assert!((u[k] - s[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn cone_step_length() {
        // From the axis towards outside: (1,0,0) + α (0,1,0) leaves at α = 1.
        let a = soc_step([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 10.0);
        assert!((a - 1.0).abs() < 1e-12, "{a}");
        // Moving along the axis inwards: unbounded (capped).
        assert_eq!(soc_step([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], 10.0), 10.0);
        // Towards the apex and beyond: leaves at α = 1.
        let a = soc_step([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 10.0);
        assert!((a - 1.0).abs() < 1e-12, "{a}");
    }
}
