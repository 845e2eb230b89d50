//! Spatial (6D) algebra: motion and force vectors, rigid transforms, rigid-body and articulated
//! inertias. Featherstone, *Rigid Body Dynamics Algorithms* (2008), ch. 2 (spatial vectors, §2.2-2.9;
//! cross products §2.9, eqs. 2.31-2.33; rigid-body inertia §2.13, eq. 2.63) and §7.1 (articulated
//! inertia).
//!
//! Choices:
//! - Concrete f64 3-vector pairs ([`DVec3`]) instead of 6×6 matrices: every operation is written out
//!   in 3D blocks, which is what makes RNEA/CRBA cheap (no multiplications by structural zeros).
//! - Fields are named (`ang`, `lin`) so no 6D ordering convention leaks. Where 6D vectors are laid
//!   out flat (the generalised velocity of the free-flyer, Jacobian rows) the order is Pinocchio's,
//!   linear first.
//! - A [`Transform`] is a *placement* (Pinocchio's `SE3`): the pose of a child frame in its parent,
//!   `rot` maps child coordinates to parent coordinates, `trans` is the child origin in parent
//!   coordinates. `act_*` maps quantities from child to parent coordinates, `inv_act_*` from parent to
//!   child (Featherstone's `X` and `X*` of eqs. 2.24-2.26, written without the 6×6 matrices).
use glam::{DMat3, DVec3};
use std::ops::{Add, AddAssign, Sub};

/// A spatial motion vector (velocity or acceleration of a body), expressed in some frame at that
/// frame's origin: angular part `ang` (rad/s) and linear part `lin` (m/s, velocity of the body-fixed
/// point at the origin).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub ang: DVec3,
    pub lin: DVec3,
}

/// A spatial force vector expressed in some frame at that frame's origin: moment `ang` (N·m) and
/// force `lin` (N).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    pub ang: DVec3,
    pub lin: DVec3,
}

impl Motion {
    pub const ZERO: Motion = Motion {
        ang: DVec3::ZERO,
        lin: DVec3::ZERO,
    };

    /// Spatial cross product for motions `self × m` (Featherstone eq. 2.31).
    #[inline(always)]
    pub fn cross(self, m: Motion) -> Motion {
        Motion {
            ang: self.ang.cross(m.ang),
            lin: self.ang.cross(m.lin) + self.lin.cross(m.ang),
        }
    }

    /// `self × (w, 0)`: the cross product with a purely angular motion (a spherical joint's
    /// velocity), three cross products fewer than [`Motion::cross`].
    #[inline(always)]
    pub fn cross_ang(self, w: DVec3) -> Motion {
        Motion {
            ang: self.ang.cross(w),
            lin: self.lin.cross(w),
        }
    }

    /// Spatial cross product for forces `self ×* f` (Featherstone eq. 2.32).
    #[inline(always)]
    pub fn cross_force(self, f: Force) -> Force {
        Force {
            ang: self.ang.cross(f.ang) + self.lin.cross(f.lin),
            lin: self.ang.cross(f.lin),
        }
    }
}

impl Add for Motion {
    type Output = Motion;
    #[inline(always)]
    fn add(self, o: Motion) -> Motion {
        Motion {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}

impl Sub for Motion {
    type Output = Motion;
    #[inline(always)]
    fn sub(self, o: Motion) -> Motion {
        Motion {
            ang: self.ang - o.ang,
            lin: self.lin - o.lin,
        }
    }
}

impl Force {
    pub const ZERO: Force = Force {
        ang: DVec3::ZERO,
        lin: DVec3::ZERO,
    };

    /// Power `f · m` (Featherstone §2.6, the scalar product of a force and a motion).
    #[inline(always)]
    pub fn dot(self, m: Motion) -> f64 {
        self.ang.dot(m.ang) + self.lin.dot(m.lin)
    }
}

impl Add for Force {
    type Output = Force;
    #[inline(always)]
    fn add(self, o: Force) -> Force {
        Force {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}

impl AddAssign for Force {
    #[inline(always)]
    fn add_assign(&mut self, o: Force) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

impl Sub for Force {
    type Output = Force;
    #[inline(always)]
    fn sub(self, o: Force) -> Force {
        Force {
            ang: self.ang - o.ang,
            lin: self.lin - o.lin,
        }
    }
}

/// Placement of a child frame in a parent frame (an element of SE(3)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Rotation child → parent coordinates.
    pub rot: DMat3,
    /// Child origin in parent coordinates, metres.
    pub trans: DVec3,
}

impl Default for Transform {
    fn default() -> Self {
        Transform::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        rot: DMat3::IDENTITY,
        trans: DVec3::ZERO,
    };

    /// `self * other`: placement of `other`'s child in `self`'s parent.
    #[inline(always)]
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform {
            rot: self.rot * other.rot,
            trans: self.trans + self.rot * other.trans,
        }
    }

    /// Inverse placement.
    #[inline]
    pub fn inverse(&self) -> Transform {
        let rt = self.rot.transpose();
        Transform {
            rot: rt,
            trans: -(rt * self.trans),
        }
    }

    /// A point given in child coordinates, in parent coordinates.
    #[inline(always)]
    pub fn act_point(&self, p: DVec3) -> DVec3 {
        self.trans + self.rot * p
    }

    /// Motion from child to parent coordinates (Featherstone eq. 2.24 with `X = parent_X_child`).
    #[inline(always)]
    pub fn act_motion(&self, m: Motion) -> Motion {
        let ang = self.rot * m.ang;
        Motion {
            ang,
            lin: self.rot * m.lin + self.trans.cross(ang),
        }
    }

    /// Motion from parent to child coordinates: `ang' = Rᵀ ang`, `lin' = Rᵀ (lin + ang × p)`.
    #[inline(always)]
    pub fn inv_act_motion(&self, m: Motion) -> Motion {
        let rt = self.rot.transpose();
        Motion {
            ang: rt * m.ang,
            lin: rt * (m.lin + m.ang.cross(self.trans)),
        }
    }

    /// Force from child to parent coordinates (Featherstone eq. 2.25, `X*`): `f' = R f`,
    /// `n' = R n + p × f'`.
    #[inline(always)]
    pub fn act_force(&self, f: Force) -> Force {
        let lin = self.rot * f.lin;
        Force {
            ang: self.rot * f.ang + self.trans.cross(lin),
            lin,
        }
    }

    /// Force from parent to child coordinates.
    #[inline(always)]
    pub fn inv_act_force(&self, f: Force) -> Force {
        let rt = self.rot.transpose();
        Force {
            ang: rt * (f.ang - self.trans.cross(f.lin)),
            lin: rt * f.lin,
        }
    }
}

/// `[a]×`, the cross-product matrix (`[a]× b = a × b`).
#[inline(always)]
pub fn skew(a: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, a.z, -a.y),
        DVec3::new(-a.z, 0.0, a.x),
        DVec3::new(a.y, -a.x, 0.0),
    )
}

/// `a bᵀ`.
#[inline(always)]
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// A rigid body's spatial inertia about a frame's origin (Featherstone §2.13, eq. 2.63), stored as
/// mass `m`, first moment `h = m c` (c: centre of mass) and rotational inertia `io` about the
/// *origin* (`io = I_c − m [c]×²`, parallel axis theorem). This form makes `I·v` and the sum of two
/// inertias cheap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidInertia {
    pub mass: f64,
    pub h: DVec3,
    pub io: DMat3,
}

impl RigidInertia {
    pub const ZERO: RigidInertia = RigidInertia {
        mass: 0.0,
        h: DVec3::ZERO,
        io: DMat3::ZERO,
    };

    /// From mass, centre of mass and rotational inertia about the centre of mass.
    pub fn from_com(mass: f64, com: DVec3, inertia_com: DMat3) -> RigidInertia {
        // −[c]×² = (c·c) I − c cᵀ
        let io = inertia_com
            + (DMat3::from_diagonal(DVec3::splat(com.dot(com))) - outer(com, com)) * mass;
        RigidInertia {
            mass,
            h: com * mass,
            io,
        }
    }

    /// Centre of mass (origin if massless).
    pub fn com(&self) -> DVec3 {
        if self.mass > 0.0 {
            self.h / self.mass
        } else {
            DVec3::ZERO
        }
    }

    /// Rotational inertia about the centre of mass.
    pub fn inertia_com(&self) -> DMat3 {
        let c = self.com();
        self.io - (DMat3::from_diagonal(DVec3::splat(c.dot(c))) - outer(c, c)) * self.mass
    }

    /// `I · m`: momentum of a body moving with `m` (`f = m v + ω × h`, `n = I_o ω + h × v`).
    #[inline(always)]
    pub fn mul_motion(&self, m: Motion) -> Force {
        Force {
            ang: self.io * m.ang + self.h.cross(m.lin),
            lin: m.lin * self.mass + m.ang.cross(self.h),
        }
    }

    /// `I · (ω, 0)`.
    #[inline(always)]
    pub fn mul_ang(&self, w: DVec3) -> Force {
        Force {
            ang: self.io * w,
            lin: w.cross(self.h),
        }
    }

    /// The inertia expressed in the parent frame of placement `x` (Featherstone eq. 2.66 written in
    /// 3D blocks): with `h_r = R h`, `h' = h_r + m p` and
    /// `Io' = R Io Rᵀ − p h_rᵀ − h_r pᵀ + 2 (h_r·p) I − m p pᵀ + m (p·p) I`
    /// (the parallel-axis theorem for a shift by `p`, using `[a]×[b]× = b aᵀ − (a·b) I`).
    #[inline(always)]
    pub fn act(&self, x: &Transform) -> RigidInertia {
        let hr = x.rot * self.h;
        let p = x.trans;
        let r = x.rot;
        // R Io Rᵀ: A = R Io, then only the upper triangle of A Rᵀ (the result is symmetric).
        let a = r * self.io;
        let (a0, a1, a2) = (a.row(0), a.row(1), a.row(2));
        let (r0, r1, r2) = (r.row(0), r.row(1), r.row(2));
        let diag = 2.0 * hr.dot(p) + self.mass * p.dot(p);
        let mp = p * self.mass;
        // Entry (i, j) of R Io Rᵀ − p h_rᵀ − h_r pᵀ − m p pᵀ + diag I.
        let e = |ai: DVec3, rj: DVec3, i: usize, j: usize| {
            ai.dot(rj) - p[i] * hr[j] - hr[i] * p[j] - mp[i] * p[j]
        };
        let xx = e(a0, r0, 0, 0) + diag;
        let yy = e(a1, r1, 1, 1) + diag;
        let zz = e(a2, r2, 2, 2) + diag;
        let xy = e(a0, r1, 0, 1);
        let xz = e(a0, r2, 0, 2);
        let yz = e(a1, r2, 1, 2);
        let io = DMat3::from_cols(
            DVec3::new(xx, xy, xz),
            DVec3::new(xy, yy, yz),
            DVec3::new(xz, yz, zz),
        );
        RigidInertia {
            mass: self.mass,
            h: hr + mp,
            io,
        }
    }
}

impl Add for RigidInertia {
    type Output = RigidInertia;
    #[inline(always)]
    fn add(self, o: RigidInertia) -> RigidInertia {
        RigidInertia {
            mass: self.mass + o.mass,
            h: self.h + o.h,
            io: self.io + o.io,
        }
    }
}

impl AddAssign for RigidInertia {
    #[inline(always)]
    fn add_assign(&mut self, o: RigidInertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.io += o.io;
    }
}

/// An articulated-body inertia (Featherstone §7.1): a general symmetric positive semi-definite 6×6
/// matrix `[[a, b], [bᵀ, c]]` acting on motions `(ang, lin)`: `n = a ω + b v`, `f = bᵀ ω + c v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArticulatedInertia {
    pub a: DMat3,
    pub b: DMat3,
    pub c: DMat3,
}

impl ArticulatedInertia {
    pub const ZERO: ArticulatedInertia = ArticulatedInertia {
        a: DMat3::ZERO,
        b: DMat3::ZERO,
        c: DMat3::ZERO,
    };

    /// The 6×6 form of a rigid-body inertia: `a = Io`, `b = [h]×`, `c = m I`.
    #[inline(always)]
    pub fn from_rigid(i: &RigidInertia) -> ArticulatedInertia {
        ArticulatedInertia {
            a: i.io,
            b: skew(i.h),
            c: DMat3::from_diagonal(DVec3::splat(i.mass)),
        }
    }

    /// `I · m`.
    #[inline(always)]
    pub fn mul_motion(&self, m: Motion) -> Force {
        Force {
            ang: self.a * m.ang + self.b * m.lin,
            lin: self.b.transpose() * m.ang + self.c * m.lin,
        }
    }

    /// `X*ᵀ I X`, the inertia `[[0, 0], [0, c]]` expressed in the parent frame of placement `x`
    /// (the only non-zero block left after a spherical joint's projection in ABA, Featherstone eq.
    /// 7.23 with `S = [I; 0]`): with `c' = R c Rᵀ`: `c_p = c'`, `b_p = [p]× c'`, `a_p = −b_p [p]×`.
    #[inline(always)]
    pub fn act_linear_block(c: &DMat3, x: &Transform) -> ArticulatedInertia {
        let cr = x.rot * *c * x.rot.transpose();
        let px = skew(x.trans);
        let b = px * cr;
        ArticulatedInertia {
            a: -(b * px),
            b,
            c: cr,
        }
    }

    /// The full inertia expressed in the parent frame of placement `x`: with primes denoting the
    /// rotated blocks (`a' = R a Rᵀ`, ...): `c_p = c'`, `b_p = b' + [p]× c'`,
    /// `a_p = a' + [p]× b'ᵀ − b_p [p]×`.
    #[inline]
    pub fn act(&self, x: &Transform) -> ArticulatedInertia {
        let r = x.rot;
        let rt = r.transpose();
        let ar = r * self.a * rt;
        let br = r * self.b * rt;
        let cr = r * self.c * rt;
        let px = skew(x.trans);
        let b = br + px * cr;
        let a = ar + px * br.transpose() - b * px;
        ArticulatedInertia { a, b, c: cr }
    }
}

impl AddAssign for ArticulatedInertia {
    #[inline(always)]
    fn add_assign(&mut self, o: ArticulatedInertia) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;

    fn x() -> Transform {
        Transform {
            rot: DMat3::from_quat(DQuat::from_xyzw(0.3, -0.2, 0.5, 0.7).normalize()),
            trans: DVec3::new(0.4, -1.1, 0.25),
        }
    }

    #[test]
    fn motion_transforms_are_inverse_and_preserve_power() {
        let x = x();
        let m = Motion {
            ang: DVec3::new(0.1, 2.0, -0.3),
            lin: DVec3::new(1.0, -0.5, 0.7),
        };
        let f = Force {
            ang: DVec3::new(-0.4, 0.2, 1.3),
            lin: DVec3::new(0.6, 0.1, -2.0),
        };
        let back = x.inv_act_motion(x.act_motion(m));
        assert!((back.ang - m.ang).length() < 1e-14 && (back.lin - m.lin).length() < 1e-14);
        let backf = x.inv_act_force(x.act_force(f));
        assert!((backf.ang - f.ang).length() < 1e-14 && (backf.lin - f.lin).length() < 1e-14);
        // Power is frame independent (Featherstone eq. 2.27).
        assert!((x.act_force(f).dot(x.act_motion(m)) - f.dot(m)).abs() < 1e-13);
    }

    #[test]
    fn inertia_transform_matches_momentum_transform() {
        let x = x();
        let i = RigidInertia::from_com(
            2.5,
            DVec3::new(0.1, 0.2, -0.05),
            DMat3::from_cols(
                DVec3::new(0.3, 0.01, 0.02),
                DVec3::new(0.01, 0.2, -0.03),
                DVec3::new(0.02, -0.03, 0.1),
            ),
        );
        let m = Motion {
            ang: DVec3::new(0.1, 2.0, -0.3),
            lin: DVec3::new(1.0, -0.5, 0.7),
        };
        // (X* I X⁻¹) (X m) = X* (I m)
        let lhs = i.act(&x).mul_motion(x.act_motion(m));
        let rhs = x.act_force(i.mul_motion(m));
        assert!((lhs.ang - rhs.ang).length() < 1e-13 && (lhs.lin - rhs.lin).length() < 1e-13);
        let ai = ArticulatedInertia::from_rigid(&i)
            .act(&x)
            .mul_motion(x.act_motion(m));
        assert!((ai.ang - rhs.ang).length() < 1e-13 && (ai.lin - rhs.lin).length() < 1e-13);
        // Only the linear block.
        let c = DMat3::from_cols(
            DVec3::new(2.0, 0.1, 0.0),
            DVec3::new(0.1, 1.5, 0.2),
            DVec3::new(0.0, 0.2, 1.0),
        );
        let lin_only = ArticulatedInertia {
            a: DMat3::ZERO,
            b: DMat3::ZERO,
            c,
        };
        let l = ArticulatedInertia::act_linear_block(&c, &x).mul_motion(x.act_motion(m));
        let r = x.act_force(lin_only.mul_motion(m));
        assert!((l.ang - r.ang).length() < 1e-13 && (l.lin - r.lin).length() < 1e-13);
        // com / inertia about com round trip.
        assert!((i.com() - DVec3::new(0.1, 0.2, -0.05)).length() < 1e-15);
        assert!((i.inertia_com().x_axis - DVec3::new(0.3, 0.01, 0.02)).length() < 1e-14);
    }
}
