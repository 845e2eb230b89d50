//! Segment masses, centres of mass and inertia tensors from de Leva P. (1996), "Adjustments to
//! Zatsiorsky-Seluyanov's segment inertia parameters", J. Biomech. 29(9):1223-1230, Table 4
//! (male and female columns; the same numbers are in `../shared/data/body/de_leva_1996_table4.json`,
//! and a test checks that they match).
//!
//! # Mapping de Leva's 14 segments onto our 24 joint frames
//!
//! de Leva gives, per segment, a mass fraction, the CoM position as a fraction of the segment length
//! from the proximal endpoint, and three radii of gyration (fractions of the length) about the
//! sagittal (antero-posterior), transverse (medio-lateral) and longitudinal axes. The endpoints
//! (as in the shared JSON) and the joint frame each segment is attached to:
//!
//! | de Leva segment | proximal → distal endpoint (rest pose) | joint frame(s) |
//! |---|---|---|
//! | head (+ neck) | vertex (`height` above the floor) → neck joint (≈ C7) | split: `head` (15), `neck` (12) |
//! | trunk | mid-shoulder (16/17) → mid-hip (1/2) | split: `spine3` (9), `spine2` (6), `spine1` (3), `pelvis` (0) |
//! | upper arm | shoulder → elbow | `L/R_shoulder` (16/17) |
//! | forearm | elbow → wrist | `L/R_elbow` (18/19) |
//! | hand | wrist → hand joint (≈ 3rd metacarpale) | `L/R_wrist` (20/21) |
//! | thigh | hip → knee | `L/R_hip` (1/2) |
//! | shank | knee → ankle | `L/R_knee` (4/5) |
//! | foot | heel → toe tip (the two foot contact points) | `L/R_ankle` (7/8) |
//!
//! **Splitting a segment over several joints** (trunk, head+neck). The segment is modelled as a
//! rod with a *linear* mass density along its axis, `rho(s) = 1 + beta (s - 1/2)` for s in [0, 1]
//! from the proximal end, with `beta = 12 (c - 1/2)` so that its centre of mass is de Leva's `c`.
//! Each piece between two cut points (the joints' heights along the axis) gets the integral of the
//! density (its mass), its centroid (its CoM) and, about the two transverse axes, the squared radius
//! of gyration `r^2 - V + v_i` (de Leva's `r`, the variance `V` of the whole density and the
//! variance `v_i` of the piece), so that by the parallel-axis theorem and the law of total variance
//! the pieces together have exactly de Leva's mass, CoM and transverse moments; each piece keeps
//! the longitudinal radius of the whole segment. The cut points are the rest heights of the joints
//! along the segment's axis.
//!
//! **Inertia tensors.** Every (piece of a) segment has principal axes: its longitudinal axis (the
//! rest direction from the proximal to the distal endpoint) and the two anatomical axes
//! perpendicular to it. In the anatomical reference frame (x medio-lateral, y longitudinal, z
//! antero-posterior) the tensor is `diag(m (r_trans L)^2, m (r_long L)^2, m (r_sag L)^2)`; it is
//! rotated onto the segment by the shortest rotation taking ±y onto the segment's axis (so the arms,
//! along ±x in the T-pose, get their medio-lateral axis vertical, as when the arm is abducted from
//! the anatomical position; the feet, along +z, keep x medio-lateral). The result, `R D R^T`, is a
//! full symmetric 3×3 matrix in the joint's frame (= world axes at rest).
//!
//! **Leaf frames.** The toe (10/11), collar (13/14) and hand-end (22/23) frames carry no de Leva
//! segment (toes are in the foot, the shoulder girdle in the trunk, the fingers in the hand). So
//! that a mass matrix over all 24 joints stays positive definite, each gets a small regularising
//! sphere ([`LEAF_MASS`] kg, radius [`LEAF_RADIUS`] m) whose mass is *taken from* the segment it
//! belongs to (foot, upper trunk, hand): the total mass stays exactly the body mass.
use crate::{Segment, NUM_JOINTS};
use glam::{Mat3, Quat, Vec3};

/// Biological sex, selecting de Leva's male or female column.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Sex {
    #[default]
    Male,
    Female,
}

/// One row of de Leva's Table 4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeLevaSegment {
    /// Fraction of the total body mass (one segment, i.e. one side).
    pub mass: f32,
    /// CoM position as a fraction of the segment length from the proximal endpoint.
    pub com: f32,
    /// Radii of gyration as fractions of the segment length: [sagittal, transverse, longitudinal].
    pub r_gyr: [f32; 3],
}

/// de Leva's Table 4 for one sex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeLevaTable {
    pub head: DeLevaSegment,
    pub trunk: DeLevaSegment,
    pub upper_arm: DeLevaSegment,
    pub forearm: DeLevaSegment,
    pub hand: DeLevaSegment,
    pub thigh: DeLevaSegment,
    pub shank: DeLevaSegment,
    pub foot: DeLevaSegment,
}

impl DeLevaTable {
    /// (name as in the shared JSON, row), in a fixed order.
    pub fn rows(&self) -> [(&'static str, DeLevaSegment); 8] {
        [
            ("head", self.head),
            ("trunk", self.trunk),
            ("upper_arm", self.upper_arm),
            ("forearm", self.forearm),
            ("hand", self.hand),
            ("thigh", self.thigh),
            ("shank", self.shank),
            ("foot", self.foot),
        ]
    }

    /// Sum of the mass fractions over the whole body (paired segments counted twice): 1.
    pub fn total_mass_fraction(&self) -> f32 {
        self.head.mass
            + self.trunk.mass
            + 2.0
                * (self.upper_arm.mass
                    + self.forearm.mass
                    + self.hand.mass
                    + self.thigh.mass
                    + self.shank.mass
                    + self.foot.mass)
    }
}

const fn row(mass: f32, com: f32, r_gyr: [f32; 3]) -> DeLevaSegment {
    DeLevaSegment { mass, com, r_gyr }
}

/// de Leva (1996) Table 4, male.
pub const DE_LEVA_MALE: DeLevaTable = DeLevaTable {
    head: row(0.0694, 0.5002, [0.303, 0.315, 0.261]),
    trunk: row(0.4346, 0.5138, [0.328, 0.306, 0.169]),
    upper_arm: row(0.0271, 0.5772, [0.285, 0.269, 0.158]),
    forearm: row(0.0162, 0.4574, [0.276, 0.265, 0.121]),
    hand: row(0.0061, 0.7900, [0.628, 0.513, 0.401]),
    thigh: row(0.1416, 0.4095, [0.329, 0.329, 0.149]),
    shank: row(0.0433, 0.4459, [0.255, 0.249, 0.103]),
    foot: row(0.0137, 0.4415, [0.257, 0.245, 0.124]),
};

/// de Leva (1996) Table 4, female (head 0.0668 as in the paper; biorbd's copy has 0.0669).
pub const DE_LEVA_FEMALE: DeLevaTable = DeLevaTable {
    head: row(0.0668, 0.4841, [0.271, 0.295, 0.261]),
    trunk: row(0.4257, 0.4964, [0.307, 0.292, 0.147]),
    upper_arm: row(0.0255, 0.5754, [0.278, 0.260, 0.148]),
    forearm: row(0.0138, 0.4559, [0.261, 0.257, 0.094]),
    hand: row(0.0056, 0.7474, [0.531, 0.454, 0.335]),
    thigh: row(0.1478, 0.3612, [0.369, 0.364, 0.162]),
    shank: row(0.0481, 0.4416, [0.271, 0.267, 0.093]),
    foot: row(0.0129, 0.4014, [0.299, 0.279, 0.124]),
};

impl Sex {
    /// de Leva's column for this sex.
    pub const fn de_leva(self) -> &'static DeLevaTable {
        match self {
            Sex::Male => &DE_LEVA_MALE,
            Sex::Female => &DE_LEVA_FEMALE,
        }
    }
}

/// Mass of each leaf frame's regularising sphere, kg (taken from the segment it belongs to).
pub const LEAF_MASS: f32 = 0.005;
/// Radius of the regularising sphere, m.
pub const LEAF_RADIUS: f32 = 0.02;

/// Rest-pose geometry the inertial model needs (world frame = every joint frame at rest).
pub(crate) struct RestGeometry {
    /// Rest position of every joint.
    pub joints: [Vec3; NUM_JOINTS],
    /// Top of the head (de Leva's vertex).
    pub vertex: Vec3,
    /// Heel and toe-tip contact points of the left (0) and right (1) foot.
    pub heel: [Vec3; 2],
    pub toe: [Vec3; 2],
}

/// One rigid piece: mass, CoM (world, rest) and inertia about the CoM (world axes).
#[derive(Clone, Copy)]
struct Piece {
    mass: f32,
    com: Vec3,
    inertia: Mat3,
}

/// Moments of the linear density `rho(s) = 1 + beta (s - 1/2)` over [a, b]: (mass, first, second).
fn density_moments(beta: f32, a: f32, b: f32) -> (f32, f32, f32) {
    let k = 1.0 - 0.5 * beta;
    let m = k * (b - a) + 0.5 * beta * (b * b - a * a);
    let m1 = k * (b * b - a * a) / 2.0 + beta * (b.powi(3) - a.powi(3)) / 3.0;
    let m2 = k * (b.powi(3) - a.powi(3)) / 3.0 + beta * (b.powi(4) - a.powi(4)) / 4.0;
    (m, m1, m2)
}

/// Rotation taking the anatomical longitudinal axis (±y) onto `axis` (unit).
fn principal_frame(axis: Vec3) -> Quat {
    let from = if axis.y >= 0.0 { Vec3::Y } else { Vec3::NEG_Y };
    Quat::from_rotation_arc(from, axis)
}

/// Split de Leva segment `d` (body mass `body_mass`) running from `prox` to `dist` at the cut
/// fractions `cuts` (increasing, in (0, 1)); returns `cuts.len() + 1` pieces from proximal to distal.
fn split_segment(
    d: &DeLevaSegment,
    body_mass: f32,
    prox: Vec3,
    dist: Vec3,
    cuts: &[f32],
) -> Vec<Piece> {
    let seg = dist - prox;
    let len = seg.length().max(1e-4);
    let axis = seg / len;
    let rot = Mat3::from_quat(principal_frame(axis));
    let beta = (12.0 * (d.com - 0.5)).clamp(-2.0, 2.0);
    let (_, m1, m2) = density_moments(beta, 0.0, 1.0);
    let var_total = m2 - m1 * m1;
    let mut bounds = Vec::with_capacity(cuts.len() + 2);
    bounds.push(0.0f32);
    for &c in cuts {
        let last = bounds.last().copied().unwrap_or(0.0);
        bounds.push(c.clamp(last, 1.0));
    }
    bounds.push(1.0);
    let total = d.mass * body_mass;
    let [r_sag, r_trans, r_long] = d.r_gyr;
    bounds
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let (m, p1, p2) = density_moments(beta, a, b);
            if m <= 1e-9 {
                return Piece {
                    mass: 0.0,
                    com: prox + seg * a,
                    inertia: Mat3::ZERO,
                };
            }
            let c = p1 / m;
            let v = p2 / m - c * c;
            let mass = total * m;
            // Single piece (no cut): v = V, so the transverse radii are de Leva's exactly.
            let tr_sag = (r_sag * r_sag - var_total + v).max(1e-6) * len * len;
            let tr_trans = (r_trans * r_trans - var_total + v).max(1e-6) * len * len;
            let long = r_long * r_long * len * len;
            let diag = Mat3::from_diagonal(Vec3::new(mass * tr_trans, mass * long, mass * tr_sag));
            Piece {
                mass,
                com: prox + seg * c,
                inertia: rot * diag * rot.transpose(),
            }
        })
        .collect()
}

/// Fraction of the way from `prox` to `dist` at which the plane through `p` perpendicular to the
/// segment cuts it.
fn fraction_along(prox: Vec3, dist: Vec3, p: Vec3) -> f32 {
    let seg = dist - prox;
    let l2 = seg.length_squared().max(1e-8);
    ((p - prox).dot(seg) / l2).clamp(0.0, 1.0)
}

fn sphere(mass: f32, com: Vec3) -> Piece {
    Piece {
        mass,
        com,
        inertia: Mat3::from_diagonal(Vec3::splat(0.4 * mass * LEAF_RADIUS * LEAF_RADIUS)),
    }
}

/// Take `leaf` kg out of a piece, keeping its CoM and scaling its inertia.
fn remove_mass(p: &mut Piece, leaf: f32) {
    if p.mass > leaf {
        let k = (p.mass - leaf) / p.mass;
        p.mass -= leaf;
        p.inertia *= k;
    }
}

/// Segments of every joint frame for a body of mass `body_mass` (see the module docs).
pub(crate) fn segments(g: &RestGeometry, body_mass: f32, sex: Sex) -> [Segment; NUM_JOINTS] {
    use crate::Joint as J;
    let t = sex.de_leva();
    let p = |j: J| g.joints[j.index()];
    let mut pieces = [Piece {
        mass: 0.0,
        com: Vec3::ZERO,
        inertia: Mat3::ZERO,
    }; NUM_JOINTS];
    let mut put = |j: J, piece: Piece| pieces[j.index()] = piece;

    // Trunk: mid-shoulder → mid-hip, cut at spine3, spine2, spine1.
    let sh = 0.5 * (p(J::LShoulder) + p(J::RShoulder));
    let hip = 0.5 * (p(J::LHip) + p(J::RHip));
    let cuts = [
        fraction_along(sh, hip, p(J::Spine3)),
        fraction_along(sh, hip, p(J::Spine2)),
        fraction_along(sh, hip, p(J::Spine1)),
    ];
    let trunk = split_segment(&t.trunk, body_mass, sh, hip, &cuts);
    for (j, piece) in [J::Spine3, J::Spine2, J::Spine1, J::Pelvis]
        .into_iter()
        .zip(trunk)
    {
        put(j, piece);
    }
    // Head + neck: vertex → neck joint, cut at the head joint.
    let head = split_segment(
        &t.head,
        body_mass,
        g.vertex,
        p(J::Neck),
        &[fraction_along(g.vertex, p(J::Neck), p(J::Head))],
    );
    for (j, piece) in [J::Head, J::Neck].into_iter().zip(head) {
        put(j, piece);
    }
    for (side, (hip_j, knee, ankle, shoulder, elbow, wrist, hand)) in [
        (
            J::LHip,
            J::LKnee,
            J::LAnkle,
            J::LShoulder,
            J::LElbow,
            J::LWrist,
            J::LHand,
        ),
        (
            J::RHip,
            J::RKnee,
            J::RAnkle,
            J::RShoulder,
            J::RElbow,
            J::RWrist,
            J::RHand,
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let one = |d: &DeLevaSegment, a: Vec3, b: Vec3| {
            split_segment(d, body_mass, a, b, &[])
                .into_iter()
                .next()
                .unwrap_or(sphere(0.0, a))
        };
        put(hip_j, one(&t.thigh, p(hip_j), p(knee)));
        put(knee, one(&t.shank, p(knee), p(ankle)));
        put(ankle, one(&t.foot, g.heel[side], g.toe[side]));
        put(shoulder, one(&t.upper_arm, p(shoulder), p(elbow)));
        put(elbow, one(&t.forearm, p(elbow), p(wrist)));
        put(wrist, one(&t.hand, p(wrist), p(hand)));
    }
    // Leaf regularisers, taken from the segment they belong to.
    for (leaf, owner, com) in [
        (J::LFoot, J::LAnkle, p(J::LFoot)),
        (J::RFoot, J::RAnkle, p(J::RFoot)),
        (
            J::LCollar,
            J::Spine3,
            0.5 * (p(J::LCollar) + p(J::LShoulder)),
        ),
        (
            J::RCollar,
            J::Spine3,
            0.5 * (p(J::RCollar) + p(J::RShoulder)),
        ),
        (J::LHand, J::LWrist, p(J::LHand)),
        (J::RHand, J::RWrist, p(J::RHand)),
    ] {
        remove_mass(&mut pieces[owner.index()], LEAF_MASS);
        pieces[leaf.index()] = sphere(LEAF_MASS, com);
    }
    let mut out = [Segment {
        mass: 0.0,
        com: Vec3::ZERO,
        inertia: Mat3::ZERO,
    }; NUM_JOINTS];
    for j in 0..NUM_JOINTS {
        let pc = pieces[j];
        out[j] = Segment {
            mass: pc.mass,
            com: pc.com - g.joints[j],
            inertia: pc.inertia,
        };
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    #[test]
    fn tables_sum_to_one() {
        for t in [&DE_LEVA_MALE, &DE_LEVA_FEMALE] {
            assert!(
                (t.total_mass_fraction() - 1.0).abs() < 2e-3,
                "{}",
                t.total_mass_fraction()
            );
        }
    }

    #[test]
    fn split_pieces_reassemble_de_leva() {
        // A vertical 0.5 m trunk of a 70 kg male, cut in 4: the pieces' total mass, CoM and
        // inertia about the total CoM equal de Leva's single-segment values.
        let d = DE_LEVA_MALE.trunk;
        let (prox, dist) = (Vec3::new(0.0, 1.5, 0.0), Vec3::new(0.0, 1.0, 0.0));
        let whole = split_segment(&d, 70.0, prox, dist, &[]);
        let parts = split_segment(&d, 70.0, prox, dist, &[0.2, 0.45, 0.8]);
        let m: f32 = parts.iter().map(|p| p.mass).sum();
        assert!((m - whole[0].mass).abs() < 1e-4);
        let com = parts.iter().map(|p| p.com * p.mass).sum::<Vec3>() / m;
        assert!(
            (com - whole[0].com).length() < 1e-5,
            "{com} vs {}",
            whole[0].com
        );
        assert!((whole[0].com.y - (1.5 - 0.5 * d.com)).abs() < 1e-5);
        let mut inertia = Mat3::ZERO;
        for p in &parts {
            let r = p.com - com;
            // Parallel-axis theorem: I + m (|r|^2 E - r r^T).
            let shift = Mat3::from_diagonal(Vec3::splat(r.length_squared()))
                - Mat3::from_cols(r * r.x, r * r.y, r * r.z);
            inertia += p.inertia + shift * p.mass;
        }
        let diff = (inertia - whole[0].inertia).to_cols_array();
        assert!(
            diff.iter().all(|x| x.abs() < 1e-4),
            "{inertia:?} vs {:?}",
            whole[0].inertia
        );
    }

    #[test]
    fn principal_axes_follow_the_segment() {
        // An arm along +x: the longitudinal moment is about x, the medio-lateral one about y.
        let d = DE_LEVA_MALE.upper_arm;
        let p = split_segment(&d, 80.0, Vec3::ZERO, Vec3::new(0.3, 0.0, 0.0), &[])[0];
        let (m, l) = (p.mass, 0.3f32);
        let i = p.inertia;
        assert!((i.x_axis.x - m * (d.r_gyr[2] * l).powi(2)).abs() < 1e-6);
        assert!((i.y_axis.y - m * (d.r_gyr[1] * l).powi(2)).abs() < 1e-6);
        assert!((i.z_axis.z - m * (d.r_gyr[0] * l).powi(2)).abs() < 1e-6);
        assert!(i.x_axis.y.abs() < 1e-7 && i.x_axis.z.abs() < 1e-7 && i.y_axis.z.abs() < 1e-7);
    }
}
