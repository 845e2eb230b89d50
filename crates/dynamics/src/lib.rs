//! Rigid-body dynamics of simucap's body model (core crate: no IO, UI or network dependencies):
//! Featherstone's algorithms on a floating base with 23 spherical joints, Pinocchio-style.
//!
//! # Model / Data
//!
//! An immutable [`Model`] (built once with [`Model::from_body`]) and a preallocated [`Data`]
//! ([`Data::new`]); every algorithm is `algorithm(&model, &mut data, q, v, ...)`, leaves its result
//! in `data` (and returns a reference to it) and **never allocates**. All numbers are f64, SI units.
//! Vector dimensions are compile-time constants ([`NQ`] = 99, [`NV`] = 75) and the algorithms take
//! fixed-size arrays, so a wrong dimension is a type error, not a panic (convert a slice with
//! `<&[f64; NV]>::try_from(slice)`).
//!
//! # Layout (stated once; Pinocchio's, so the comparison with Pinocchio is direct)
//!
//! Bodies are the 24 skeleton joint frames in [`simucap_body::Joint`] order (body `b` is moved by
//! joint `b`; parents precede children). Body 0 (pelvis) hangs on a free-flyer, bodies 1..23 on
//! spherical joints ([`idx_q`], [`idx_v`] give each joint's start).
//!
//! - `q` (NQ = 7 + 4·23 = 99): root position (3, world, m), root quaternion (x, y, z, w; root frame
//!   → world), then per joint b = 1..23 its local quaternion (x, y, z, w; joint frame → parent
//!   frame).
//! - `v`, `a`, `τ` (NV = 6 + 3·23 = 75): root linear (3) then angular (3), **in the root's local
//!   frame** (for τ: force then moment); then per joint its angular velocity (acceleration, torque)
//!   **in the joint's local (child) frame**. `q̇ ≠ v`: configurations move with [`integrate`].
//! - World: y-up, gravity (0, −9.81, 0) ([`GRAVITY`]).
//! - Quaternions in `q` must be unit (as in Pinocchio; [`normalize`] renormalises).
//!
//! # Algorithms
//!
//! | function | maths | result |
//! |---|---|---|
//! | [`rnea`] | inverse dynamics, Featherstone (2008) ch. 5 | `data.tau` = M(q) a + h(q, v) |
//! | [`nonlinear_effects`] | `rnea(q, v, 0)` | `data.nle` = h(q, v) |
//! | [`crba`] | joint-space inertia, ch. 6 | `data.m` = M(q), NV × NV, symmetric |
//! | [`aba`] | forward dynamics, ch. 7 | `data.ddq` = M⁻¹ (τ − h) |
//! | [`forward_kinematics`], [`forward_kinematics_v`], [`forward_kinematics_va`] | ch. 4, Table 5.1 forward pass | `data.o_mi`, `data.v`, `data.a` |
//! | [`frame_jacobian`], [`point_jacobian`] | geometric Jacobian, world-aligned | caller's `[[f64; NV]; 6]` / `[[f64; NV]; 3]` |
//! | [`frame_classical_acceleration`] | `J a + J̇ v` (`J̇ v` after [`forward_kinematics_v`]) | returned |
//! | [`center_of_mass`], [`jacobian_center_of_mass`] | | `data.com`, caller's 3 × NV |
//! | [`integrate`], [`difference`] | Lie-group exp / log | caller's array |
//!
//! Spatial algebra ([`spatial`], Featherstone ch. 2) is written out in 3D blocks with glam's
//! `DVec3` / `DMat3`; joint motion subspaces (ch. 4) are exploited analytically.
//!
//! Verified against Pinocchio 4.1 (`tests/pinocchio.rs`, driving
//! `benches/reference/pinocchio_check.py`) and against itself (`tests/consistency.rs`).
#![forbid(unsafe_code)]

mod algorithms;
mod config;
mod kinematics;
mod model;
pub mod spatial;

pub use algorithms::{aba, crba, nonlinear_effects, rnea};
pub use config::{difference, integrate, normalize};
pub use kinematics::{
    center_of_mass, forward_kinematics, forward_kinematics_v, forward_kinematics_va,
    frame_classical_acceleration, frame_jacobian, frame_velocity, jacobian_center_of_mass,
    point_jacobian, point_position,
};
pub use model::{idx_q, idx_v, joint_quat, segment_inertia, Data, Model, GRAVITY, NB, NJ, NQ, NV};
pub use simucap_body::Joint;

/// Everything needed for one physics step, in one call: `(q, v) =>` placements and velocities
/// ([`forward_kinematics_v`]: `data.o_mi`, `data.v`, bias accelerations `data.a` for `J̇ v`),
/// `data.m` ([`crba`]) and `data.nle` ([`nonlinear_effects`]).
pub fn compute_all_terms(model: &Model, data: &mut Data, q: &[f64; NQ], v: &[f64; NV]) {
    crba(model, data, q);
    nonlinear_effects(model, data, q, v);
    forward_kinematics_v(model, data, q, v);
}

impl Model {
    /// The model as JSON (for the Pinocchio reference scripts in `benches/reference/`): parents,
    /// joint placements, masses, centres of mass and inertias about the centre of mass (3×3,
    /// row-major), gravity and the q / v layout.
    pub fn description_json(&self) -> String {
        let v3 = |v: glam::DVec3| format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z);
        let mut s = String::from("{\n");
        s += &format!("  \"nq\": {NQ},\n  \"nv\": {NV},\n  \"nbodies\": {NB},\n");
        s += "  \"layout\": \"q = [root pos (3, world), root quat (x,y,z,w), joint quats (x,y,z,w) in body order]; v = [root linear (3, local), root angular (3, local), joint angular (3, local) in body order]\",\n";
        s += &format!("  \"gravity\": {},\n", v3(self.gravity));
        let names: Vec<String> = Joint::ALL
            .iter()
            .map(|j| format!("\"{}\"", j.name()))
            .collect();
        s += &format!("  \"names\": [{}],\n", names.join(", "));
        let parents: Vec<String> = (0..NB)
            .map(|b| {
                if b == 0 {
                    "-1".to_string()
                } else {
                    self.parents[b].to_string()
                }
            })
            .collect();
        s += &format!("  \"parents\": [{}],\n", parents.join(", "));
        let pl: Vec<String> = self.placements.iter().map(|p| v3(*p)).collect();
        s += &format!("  \"placements\": [{}],\n", pl.join(", "));
        let masses: Vec<String> = self
            .inertias
            .iter()
            .map(|i| format!("{:?}", i.mass))
            .collect();
        s += &format!("  \"masses\": [{}],\n", masses.join(", "));
        let coms: Vec<String> = self.inertias.iter().map(|i| v3(i.com())).collect();
        s += &format!("  \"coms\": [{}],\n", coms.join(", "));
        let inertias: Vec<String> = self
            .inertias
            .iter()
            .map(|i| {
                let m = i.inertia_com();
                format!("[{}, {}, {}]", v3(m.row(0)), v3(m.row(1)), v3(m.row(2)))
            })
            .collect();
        s += &format!("  \"inertias\": [{}]\n}}\n", inertias.join(", "));
        s
    }
}
