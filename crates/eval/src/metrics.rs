//! The accuracy metrics: pure functions over sequences of predicted and ground-truth poses (no IO).
//!
//! Every function returns an accumulator ([`Mean`], [`Drift`], [`Penetration`]) rather than a
//! number, so that a sequence's score and the score pooled over many sequences are computed the
//! same way (pooling merges sums and counts; it never averages averages). The definitions, with
//! their units, are in the crate documentation (`lib.rs`) and repeated on each function.
//!
//! Inputs are per frame: global joint positions ([`Joints`], metres, y-up), global joint
//! rotations ([`Rotations`], joint frame → world), root positions, foot-contact labels and the
//! floor height. Arithmetic is done in `f64`.
use glam::{DMat3, DQuat, DVec3, Quat, Vec3};
use serde::{Deserialize, Serialize};
use simucap_body::{Joint, NUM_JOINTS, PARENTS};

/// Global joint positions of one frame, metres.
pub type Joints = [Vec3; NUM_JOINTS];
/// Global joint rotations of one frame (joint frame → world).
pub type Rotations = [Quat; NUM_JOINTS];

/// Joints whose rotations no sensor constrains, set equal in prediction and truth before the
/// angular and root-aligned metrics (DIP / TransPose / PIP evaluation): root, ankles, feet,
/// wrists, hands.
pub const IGNORED_JOINTS: [usize; 9] = [0, 7, 8, 10, 11, 20, 21, 22, 23];
/// The SIP joints: upper legs and upper arms (L_hip, R_hip, L_shoulder, R_shoulder).
pub const SIP_JOINTS: [usize; 4] = [1, 2, 16, 17];
/// The joints whose motion the foot metrics score: `L_foot`, `R_foot` (the balls of the feet, the
/// same joints the contact labels are computed from).
pub const FOOT_JOINTS: [usize; 2] = [Joint::LFoot.index(), Joint::RFoot.index()];
/// A sequence whose root travels less than this (metres of path) has no drift score.
pub const MIN_DRIFT_DISTANCE: f64 = 1.0;
/// Percentile of the lower foot joint's height that [`floor_height`] takes as the floor.
pub const FLOOR_PERCENTILE: f64 = 2.0;

/// A running mean: sum and count (merge two by adding both).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mean {
    pub sum: f64,
    pub count: u64,
}

impl Mean {
    /// Add one sample.
    pub fn add(&mut self, x: f64) {
        self.sum += x;
        self.count += 1;
    }

    /// Pool another accumulator into this one.
    pub fn merge(&mut self, other: &Mean) {
        self.sum += other.sum;
        self.count += other.count;
    }

    /// The mean, `None` without samples.
    pub fn value(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum / self.count as f64)
    }
}

fn d(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

fn dq(q: Quat) -> DQuat {
    q.as_dquat().normalize()
}

fn pairs<'a, T>(pred: &'a [T], truth: &'a [T]) -> impl Iterator<Item = (&'a T, &'a T)> {
    pred.iter().zip(truth.iter())
}

// ---------------------------------------------------------------------------------------------
// Positions

/// **MPJPE**, mm: mean over frames and all 24 joints of `‖p̂_j − p_j‖` in the world frame, no
/// alignment at all (global translation and heading errors count). Frames beyond the shorter of
/// the two sequences are ignored.
pub fn mpjpe_mm(pred: &[Joints], truth: &[Joints]) -> Mean {
    let mut m = Mean::default();
    for (p, t) in pairs(pred, truth) {
        for j in 0..NUM_JOINTS {
            m.add(1000.0 * d(p[j]).distance(d(t[j])));
        }
    }
    m
}

/// Per-joint global position error, mm (the per-joint split of [`mpjpe_mm`]).
pub fn per_joint_position_error_mm(pred: &[Joints], truth: &[Joints]) -> [Mean; NUM_JOINTS] {
    let mut m = [Mean::default(); NUM_JOINTS];
    for (p, t) in pairs(pred, truth) {
        for j in 0..NUM_JOINTS {
            m[j].add(1000.0 * d(p[j]).distance(d(t[j])));
        }
    }
    m
}

/// A similarity transform `x ↦ s R x + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    pub scale: f64,
    pub rotation: DQuat,
    pub translation: DVec3,
}

impl Similarity {
    pub fn apply(&self, x: DVec3) -> DVec3 {
        self.scale * (self.rotation * x) + self.translation
    }
}

/// The similarity `(s, R, t)` (proper rotation, no reflection) minimising
/// `Σ_j ‖s R a_j + t − b_j‖²` (Umeyama 1991; the rotation by Horn's 1987 quaternion method,
/// [`simucap_body::horn_rotation`] of `Σ (a_j − ā)(b_j − b̄)ᵀ`;
/// then `s = Σ (b_j − b̄)·R(a_j − ā) / Σ ‖a_j − ā‖²`, `t = b̄ − s R ā`). Degenerate input (all
/// points of `a` equal) gives `s = 1`, `R = I` and aligns the centroids.
pub fn procrustes(a: &[DVec3], b: &[DVec3]) -> Similarity {
    let n = a.len().min(b.len());
    if n == 0 {
        return Similarity {
            scale: 1.0,
            rotation: DQuat::IDENTITY,
            translation: DVec3::ZERO,
        };
    }
    let ca = a[..n].iter().copied().sum::<DVec3>() / n as f64;
    let cb = b[..n].iter().copied().sum::<DVec3>() / n as f64;
    // S[r][c] = Σ a_r b_c of the centred points.
    let mut s = [[0.0f64; 3]; 3];
    let mut var_a = 0.0;
    for k in 0..n {
        let (x, y) = (a[k] - ca, b[k] - cb);
        var_a += x.length_squared();
        let (xa, ya) = (x.to_array(), y.to_array());
        for r in 0..3 {
            for c in 0..3 {
                s[r][c] += xa[r] * ya[c];
            }
        }
    }
    if var_a <= 1e-300 {
        return Similarity {
            scale: 1.0,
            rotation: DQuat::IDENTITY,
            translation: cb - ca,
        };
    }
    let rotation = simucap_body::horn_rotation(s);
    let mut cross = 0.0;
    for k in 0..n {
        cross += (b[k] - cb).dot(rotation * (a[k] - ca));
    }
    let scale = cross / var_a;
    Similarity {
        scale,
        rotation,
        translation: cb - scale * (rotation * ca),
    }
}

/// **PA-MPJPE**, mm: per frame, the prediction's 24 joints are aligned to the truth's by the
/// best similarity transform ([`procrustes`]: rotation, translation and uniform scale, no
/// reflection), then the mean over frames and joints of `‖s R p̂_j + t − p_j‖`.
pub fn pa_mpjpe_mm(pred: &[Joints], truth: &[Joints]) -> Mean {
    let mut m = Mean::default();
    for (p, t) in pairs(pred, truth) {
        let a: [DVec3; NUM_JOINTS] = std::array::from_fn(|j| d(p[j]));
        let b: [DVec3; NUM_JOINTS] = std::array::from_fn(|j| d(t[j]));
        let sim = procrustes(&a, &b);
        for j in 0..NUM_JOINTS {
            m.add(1000.0 * sim.apply(a[j]).distance(b[j]));
        }
    }
    m
}

/// **Jitter**, 10² m/s³: the mean over joints and frames of the norm of the jerk of the global
/// joint positions, by the third forward difference
/// `(p(t+3) − 3 p(t+2) + 3 p(t+1) − p(t)) · fps³` (TransPose's evaluation), divided by 100.
/// A sequence of fewer than 4 frames has no samples.
pub fn jitter(joints: &[Joints], fps: f64) -> Mean {
    let mut m = Mean::default();
    let f3 = fps * fps * fps;
    for w in joints.windows(4) {
        for j in 0..NUM_JOINTS {
            let jerk = d(w[3][j]) - 3.0 * d(w[2][j]) + 3.0 * d(w[1][j]) - d(w[0][j]);
            m.add(jerk.length() * f3 / 100.0);
        }
    }
    m
}

// ---------------------------------------------------------------------------------------------
// Rotations

/// The rotations the angular metrics compare: root-relative global rotations with the
/// [`IGNORED_JOINTS`] given the rotation of their nearest scored ancestor, and the root identity —
/// exactly the global rotations TransPose's evaluator obtains by setting the ignored joints' local
/// rotations to identity (no scored joint lies below an ignored one except below the root).
pub fn masked_rotations(global: &Rotations) -> [DQuat; NUM_JOINTS] {
    let root_inv = dq(global[0]).inverse();
    std::array::from_fn(|j| {
        let mut a = j;
        while IGNORED_JOINTS.contains(&a) && a != 0 {
            a = PARENTS[a].unwrap_or(0);
        }
        if a == 0 {
            DQuat::IDENTITY
        } else {
            (root_inv * dq(global[a])).normalize()
        }
    })
}

/// Angle of the rotation taking `a` to `b`, degrees (in [0, 180]).
pub fn rotation_angle_deg(a: DQuat, b: DQuat) -> f64 {
    let r = a.inverse() * b;
    let v = DVec3::new(r.x, r.y, r.z).length();
    (2.0 * v.atan2(r.w.abs())).to_degrees()
}

/// Per-joint angular error, degrees: for each joint, the mean over frames of the angle between
/// the predicted and true [`masked_rotations`].
pub fn per_joint_angular_error_deg(pred: &[Rotations], truth: &[Rotations]) -> [Mean; NUM_JOINTS] {
    let mut m = [Mean::default(); NUM_JOINTS];
    for (p, t) in pairs(pred, truth) {
        let (mp, mt) = (masked_rotations(p), masked_rotations(t));
        for j in 0..NUM_JOINTS {
            m[j].add(rotation_angle_deg(mp[j], mt[j]));
        }
    }
    m
}

/// **SIP error**, degrees: the mean over frames and the four [`SIP_JOINTS`] (upper legs, upper
/// arms) of the angle between predicted and true global rotations, both taken relative to the
/// root ([`masked_rotations`]; TransPose / PIP).
pub fn sip_error_deg(pred: &[Rotations], truth: &[Rotations]) -> Mean {
    let mut m = Mean::default();
    for (p, t) in pairs(pred, truth) {
        let (mp, mt) = (masked_rotations(p), masked_rotations(t));
        for j in SIP_JOINTS {
            m.add(rotation_angle_deg(mp[j], mt[j]));
        }
    }
    m
}

/// **Angular error**, degrees: as [`sip_error_deg`] over all 24 joints (ignored joints carry
/// their ancestor's rotation and the root contributes 0, as in TransPose).
pub fn angular_error_deg(pred: &[Rotations], truth: &[Rotations]) -> Mean {
    let mut m = Mean::default();
    for (p, t) in pairs(pred, truth) {
        let (mp, mt) = (masked_rotations(p), masked_rotations(t));
        for j in 0..NUM_JOINTS {
            m.add(rotation_angle_deg(mp[j], mt[j]));
        }
    }
    m
}

/// Joint positions from forward kinematics of [`masked_rotations`] on `offsets`, root at the
/// origin.
pub fn masked_positions(global: &Rotations, offsets: &[Vec3; NUM_JOINTS]) -> [DVec3; NUM_JOINTS] {
    let r = masked_rotations(global);
    let mut p = [DVec3::ZERO; NUM_JOINTS];
    for j in 1..NUM_JOINTS {
        let parent = PARENTS[j].unwrap_or(0);
        p[j] = p[parent] + r[parent] * d(offsets[j]);
    }
    p
}

/// Per-joint root-aligned joint position error, cm (the per-joint split of
/// [`root_aligned_error_cm`]).
pub fn per_joint_root_aligned_error_cm(
    pred: &[Rotations],
    truth: &[Rotations],
    offsets: &[Vec3; NUM_JOINTS],
) -> [Mean; NUM_JOINTS] {
    let mut m = [Mean::default(); NUM_JOINTS];
    for (p, t) in pairs(pred, truth) {
        let (a, b) = (masked_positions(p, offsets), masked_positions(t, offsets));
        for j in 0..NUM_JOINTS {
            m[j].add(100.0 * a[j].distance(b[j]));
        }
    }
    m
}

/// **Root-aligned joint position error**, cm (TransPose's "positional error"): both poses are
/// put on the same skeleton (`offsets`, the subject's) with the root at the origin and the root
/// rotation removed, ignored joints set equal ([`masked_positions`]); the mean over frames and all
/// 24 joints of `‖p̂_j − p_j‖` (the root contributes 0 by construction).
pub fn root_aligned_error_cm(
    pred: &[Rotations],
    truth: &[Rotations],
    offsets: &[Vec3; NUM_JOINTS],
) -> Mean {
    let mut m = Mean::default();
    for j in per_joint_root_aligned_error_cm(pred, truth, offsets) {
        m.merge(&j);
    }
    m
}

// ---------------------------------------------------------------------------------------------
// Trajectory and feet

/// Translation drift accumulator: the end-point displacement error and the distance travelled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Drift {
    /// `Σ ‖(r̂_T − r̂_0) − (r_T − r_0)‖` over the scored sequences, m.
    pub error_m: f64,
    /// `Σ` path length of the true root, `Σ_t ‖r_{t+1} − r_t‖`, over the scored sequences, m.
    pub distance_m: f64,
    /// Sequences scored (path length at least [`MIN_DRIFT_DISTANCE`]).
    pub sequences: u64,
}

impl Drift {
    pub fn merge(&mut self, other: &Drift) {
        self.error_m += other.error_m;
        self.distance_m += other.distance_m;
        self.sequences += other.sequences;
    }

    /// Drift in % of the distance travelled (`100 · error / distance`), `None` when no sequence
    /// travelled far enough.
    pub fn percent(&self) -> Option<f64> {
        (self.sequences > 0 && self.distance_m > 0.0)
            .then(|| 100.0 * self.error_m / self.distance_m)
    }
}

/// **Translation drift**, % of distance travelled: the error of the root's displacement over the
/// whole sequence, `‖(r̂_T − r̂_0) − (r_T − r_0)‖`, divided by the true root's path length
/// `Σ_t ‖r_{t+1} − r_t‖` (3-D). Sequences whose path is shorter than [`MIN_DRIFT_DISTANCE`] are
/// not scored (their ratio means nothing); pooled over sequences it is `Σ error / Σ distance`.
pub fn translation_drift(pred_root: &[Vec3], truth_root: &[Vec3]) -> Drift {
    let n = pred_root.len().min(truth_root.len());
    if n < 2 {
        return Drift::default();
    }
    let distance: f64 = truth_root[..n]
        .windows(2)
        .map(|w| d(w[1]).distance(d(w[0])))
        .sum();
    if distance < MIN_DRIFT_DISTANCE {
        return Drift::default();
    }
    let dp = d(pred_root[n - 1]) - d(pred_root[0]);
    let dt = d(truth_root[n - 1]) - d(truth_root[0]);
    Drift {
        error_m: (dp - dt).length(),
        distance_m: distance,
        sequences: 1,
    }
}

/// **Foot skating**, cm per contact frame: over every frame `t ≥ 1` at which the ground truth has
/// a foot in contact at both `t − 1` and `t`, the horizontal (x–z) displacement of the
/// *predicted* foot joint ([`FOOT_JOINTS`]) from `t − 1` to `t`, in cm; the mean over those
/// (foot, frame) samples. Contacts are the truth's labels, so a prediction cannot avoid the
/// penalty by predicting no contact.
pub fn foot_skating_cm(pred: &[Joints], contact: &[[bool; 2]]) -> Mean {
    let mut m = Mean::default();
    let n = pred.len().min(contact.len());
    for t in 1..n {
        for (s, &j) in FOOT_JOINTS.iter().enumerate() {
            if contact[t][s] && contact[t - 1][s] {
                let step = d(pred[t][j]) - d(pred[t - 1][j]);
                m.add(100.0 * DVec3::new(step.x, 0.0, step.z).length());
            }
        }
    }
    m
}

/// The floor height seen by the foot joints: the [`FLOOR_PERCENTILE`]th percentile of the lower of
/// the two true foot-joint heights (the rule of `simucap_imusim::contact` for its labels, so both
/// use one floor). `None` for an empty sequence.
pub fn floor_height(truth: &[Joints]) -> Option<f32> {
    let mut lows: Vec<f32> = truth
        .iter()
        .map(|f| f[FOOT_JOINTS[0]].y.min(f[FOOT_JOINTS[1]].y))
        .filter(|h| h.is_finite())
        .collect();
    if lows.is_empty() {
        return None;
    }
    lows.sort_by(f32::total_cmp);
    let k = ((lows.len() - 1) as f64 * FLOOR_PERCENTILE / 100.0) as usize;
    Some(lows[k])
}

/// Floor penetration accumulator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Penetration {
    /// Depth below the floor, cm, over the (foot, frame) samples that are below it.
    pub depth_cm: Mean,
    /// All (foot, frame) samples.
    pub samples: u64,
}

impl Penetration {
    pub fn merge(&mut self, other: &Penetration) {
        self.depth_cm.merge(&other.depth_cm);
        self.samples += other.samples;
    }

    /// Fraction of (foot, frame) samples below the floor.
    pub fn fraction(&self) -> Option<f64> {
        (self.samples > 0).then(|| self.depth_cm.count as f64 / self.samples as f64)
    }

    /// Mean depth, cm, of the samples below the floor (`None` if none is).
    pub fn mean_depth_cm(&self) -> Option<f64> {
        self.depth_cm.value()
    }
}

/// **Floor penetration**: for each frame and foot, the predicted foot joint's height `ŷ` against
/// the floor height `floor` ([`floor_height`] of the truth): a sample with `ŷ < floor` penetrates
/// by `floor − ŷ`. Reported as the fraction of (foot, frame) samples that penetrate and their mean
/// depth in cm.
pub fn floor_penetration(pred: &[Joints], floor: f32) -> Penetration {
    let mut p = Penetration::default();
    for f in pred {
        for j in FOOT_JOINTS {
            p.samples += 1;
            let depth = f64::from(floor) - f64::from(f[j].y);
            if depth > 0.0 {
                p.depth_cm.add(100.0 * depth);
            }
        }
    }
    p
}

/// Rotation matrix of a similarity's rotation (for tests and reports).
pub fn rotation_matrix(s: &Similarity) -> DMat3 {
    DMat3::from_quat(s.rotation)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use simucap_body::{forward_kinematics, Body, Pose};

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b} (tol {tol})");
    }

    /// A non-trivial pose of the default body and its global pose.
    fn pose(seed: u32) -> Pose {
        let mut p = Pose::rest(Vec3::new(0.1, 0.95, -0.2));
        for j in 0..NUM_JOINTS {
            let k = (j as f32 + 1.0) * (seed as f32 + 1.0);
            let axis =
                Vec3::new((k * 1.3).sin(), (k * 0.7).cos(), (k * 2.1).sin() + 0.2).normalize();
            p.local[j] = Quat::from_axis_angle(axis, 0.3 * (k * 0.37).sin());
        }
        p
    }

    fn joints_of(body: &Body, p: &Pose) -> Joints {
        forward_kinematics(body, p).positions
    }

    #[test]
    fn mpjpe_of_a_constant_offset_is_its_length() {
        let body = Body::default();
        let t: Vec<Joints> = (0..5).map(|k| joints_of(&body, &pose(k))).collect();
        let p: Vec<Joints> = t
            .iter()
            .map(|f| f.map(|v| v + Vec3::new(0.03, 0.0, -0.04)))
            .collect();
        close(mpjpe_mm(&p, &t).value().unwrap(), 50.0, 1e-3);
        // A translation is removed by Procrustes.
        close(pa_mpjpe_mm(&p, &t).value().unwrap(), 0.0, 1e-3);
        assert_eq!(mpjpe_mm(&p, &t).count, 5 * 24);
        let per = per_joint_position_error_mm(&p, &t);
        close(per[13].value().unwrap(), 50.0, 1e-3);
    }

    #[test]
    fn procrustes_recovers_a_known_similarity() {
        let body = Body::default();
        let truth = joints_of(&body, &pose(3));
        let r = DQuat::from_axis_angle(DVec3::new(0.3, -0.8, 0.5).normalize(), 1.1);
        let (s, t) = (1.37, DVec3::new(0.4, -1.2, 2.0));
        // pred = s R truth + t, so the alignment pred -> truth is the inverse.
        let a: Vec<DVec3> = truth.iter().map(|p| s * (r * d(*p)) + t).collect();
        let b: Vec<DVec3> = truth.iter().map(|p| d(*p)).collect();
        let sim = procrustes(&a, &b);
        close(sim.scale, 1.0 / s, 1e-9);
        close(rotation_angle_deg(sim.rotation, r.inverse()), 0.0, 1e-6);
        close(
            sim.translation.distance(-(1.0 / s) * (r.inverse() * t)),
            0.0,
            1e-9,
        );
        let pred: [Joints; 1] = [std::array::from_fn(|j| a[j].as_vec3())];
        close(pa_mpjpe_mm(&pred, &[truth]).value().unwrap(), 0.0, 1e-3);
        assert!(mpjpe_mm(&pred, &[truth]).value().unwrap() > 500.0);
    }

    #[test]
    fn procrustes_does_not_reflect() {
        // A mirrored pose cannot be aligned by a proper rotation: PA error stays large.
        let body = Body::default();
        let truth = joints_of(&body, &pose(1));
        let mirrored = truth.map(|v| Vec3::new(-v.x, v.y, v.z));
        let e = pa_mpjpe_mm(&[mirrored], &[truth]).value().unwrap();
        assert!(e > 5.0, "{e}");
        let sim = procrustes(&mirrored.map(d), &truth.map(d));
        close(rotation_matrix(&sim).determinant(), 1.0, 1e-9);
    }

    #[test]
    fn pa_of_a_known_two_point_case() {
        // Points a = (±1, 0, 0) against b = (±2, ±1 ... ): b = {(2,0,0), (-2,0,0), (0,0,0)... }
        // Three collinear points a = (-1,0,0), (0,0,0), (1,0,0); b = (-2,0,0), (0,1,0), (2,0,0).
        // Best similarity: s = 2 (along x), the middle point cannot move to y=1: centroid of b is
        // (0, 1/3, 0), residuals: ends 1/3, middle 2/3 -> mean (1/3 + 2/3 + 1/3) / 3 = 4/9.
        let a = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
        ];
        let b = [
            DVec3::new(-2.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(2.0, 0.0, 0.0),
        ];
        let sim = procrustes(&a, &b);
        close(sim.scale, 2.0, 1e-9);
        let e: f64 = a
            .iter()
            .zip(&b)
            .map(|(x, y)| sim.apply(*x).distance(*y))
            .sum::<f64>()
            / 3.0;
        close(e, 4.0 / 9.0, 1e-9);
    }

    #[test]
    fn jitter_of_a_cubic_is_its_constant_jerk() {
        // x(t) = c t³ has jerk 6c exactly, and the third difference is exact for cubics.
        let fps = 60.0;
        let c = 50.0; // jerk 300 m/s³ = 3.0 in units of 10² m/s³
        let seq: Vec<Joints> = (0..30)
            .map(|k| {
                let t = k as f64 / fps;
                [Vec3::new((c * t * t * t) as f32, 1.0, 0.0); NUM_JOINTS]
            })
            .collect();
        let m = jitter(&seq, fps);
        assert_eq!(m.count, 27 * 24);
        close(m.value().unwrap(), 3.0, 2e-3);
        // A constant acceleration (parabola) has no jerk.
        let para: Vec<Joints> = (0..30)
            .map(|k| {
                let t = k as f64 / fps;
                [Vec3::new((4.0 * t * t) as f32, 0.0, 0.0); NUM_JOINTS]
            })
            .collect();
        close(jitter(&para, fps).value().unwrap(), 0.0, 1e-3);
        assert_eq!(jitter(&para[..3], fps).value(), None);
    }

    fn globals(body: &Body, poses: &[Pose]) -> Vec<Rotations> {
        poses
            .iter()
            .map(|p| forward_kinematics(body, p).rotations)
            .collect()
    }

    #[test]
    fn sip_and_angular_error_of_one_rotated_hip() {
        let body = Body::default();
        let truth: Vec<Pose> = (0..4).map(pose).collect();
        let mut pred = truth.clone();
        for p in &mut pred {
            // 10° more at the left hip, and a different root rotation (must not count).
            p.local[1] *= Quat::from_rotation_x(10f32.to_radians());
            p.local[0] = Quat::from_rotation_y(0.7) * p.local[0];
        }
        let (gp, gt) = (globals(&body, &pred), globals(&body, &truth));
        // SIP: 10° at L_hip, 0 at the other three.
        close(sip_error_deg(&gp, &gt).value().unwrap(), 2.5, 1e-3);
        // The hip, knee, ankle (-> knee) and foot (-> knee) all carry the 10°: 40° / 24 joints.
        close(
            angular_error_deg(&gp, &gt).value().unwrap(),
            40.0 / 24.0,
            1e-3,
        );
        let per = per_joint_angular_error_deg(&gp, &gt);
        for (j, want) in [
            (1, 10.0),
            (4, 10.0),
            (7, 10.0),
            (10, 10.0),
            (0, 0.0),
            (2, 0.0),
            (16, 0.0),
        ] {
            close(per[j].value().unwrap(), want, 1e-3);
        }
    }

    #[test]
    fn ignored_joints_are_not_scored() {
        let body = Body::default();
        let truth: Vec<Pose> = (0..3).map(pose).collect();
        let mut pred = truth.clone();
        for p in &mut pred {
            for j in [7, 8, 10, 11, 20, 21, 22, 23] {
                p.local[j] = Quat::IDENTITY; // networks do not predict these
            }
        }
        let (gp, gt) = (globals(&body, &pred), globals(&body, &truth));
        close(angular_error_deg(&gp, &gt).value().unwrap(), 0.0, 1e-4);
        close(
            root_aligned_error_cm(&gp, &gt, &body.offsets)
                .value()
                .unwrap(),
            0.0,
            1e-4,
        );
        // ...but the global positions do differ (hands, feet).
        let jp: Vec<Joints> = pred.iter().map(|p| joints_of(&body, p)).collect();
        let jt: Vec<Joints> = truth.iter().map(|p| joints_of(&body, p)).collect();
        assert!(mpjpe_mm(&jp, &jt).value().unwrap() > 1.0);
    }

    #[test]
    fn root_aligned_error_of_a_rotated_shoulder() {
        // Left arm along +x: elbow 0.3 m, wrist 0.25 m, hand 0.1 m beyond. Rotating the shoulder's
        // global rotation 90° about z moves them by 0.3√2, 0.55√2, 0.65√2 (the hand follows the
        // elbow's rotation: wrists are ignored) -> 1.5√2 m over 24 joints.
        let mut offsets = Body::default().offsets;
        offsets[18] = Vec3::new(0.3, 0.0, 0.0);
        offsets[20] = Vec3::new(0.25, 0.0, 0.0);
        offsets[22] = Vec3::new(0.1, 0.0, 0.0);
        let truth = [Quat::IDENTITY; NUM_JOINTS];
        let mut pred = truth;
        let r = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        for j in [16, 18, 20, 22] {
            pred[j] = r;
        }
        // The prediction's root rotation and translation do not matter.
        let root = Quat::from_rotation_y(1.0);
        let pred = pred.map(|q| root * q);
        let e = root_aligned_error_cm(&[pred], &[truth], &offsets)
            .value()
            .unwrap();
        close(e, 150.0 * 2f64.sqrt() / 24.0, 1e-3);
        let per = per_joint_root_aligned_error_cm(&[pred], &[truth], &offsets);
        close(per[22].value().unwrap(), 65.0 * 2f64.sqrt(), 1e-3);
        close(per[16].value().unwrap(), 0.0, 1e-6);
    }

    #[test]
    fn drift_of_a_ten_percent_scale_error() {
        let truth: Vec<Vec3> = (0..101)
            .map(|k| Vec3::new(0.1 * k as f32, 0.9, 0.0))
            .collect();
        let pred: Vec<Vec3> = truth
            .iter()
            .map(|r| Vec3::new(1.1 * r.x + 5.0, 0.9, 3.0))
            .collect();
        let dr = translation_drift(&pred, &truth);
        close(dr.distance_m, 10.0, 1e-4);
        close(dr.percent().unwrap(), 10.0, 1e-3);
        // Pooling weights by distance: add a 30 m walk with no error -> 1 m / 40 m.
        let t2: Vec<Vec3> = (0..301)
            .map(|k| Vec3::new(0.0, 0.9, 0.1 * k as f32))
            .collect();
        let mut pooled = dr;
        pooled.merge(&translation_drift(&t2, &t2));
        close(pooled.percent().unwrap(), 2.5, 1e-3);
        // Standing still: not scored.
        let still = vec![Vec3::new(0.0, 0.9, 0.0); 50];
        assert_eq!(translation_drift(&still, &still).percent(), None);
    }

    #[test]
    fn skating_counts_horizontal_motion_during_contact_only() {
        let mut pred = vec![[Vec3::ZERO; NUM_JOINTS]; 11];
        for (k, f) in pred.iter_mut().enumerate() {
            // left foot slides 1 cm/frame along x and bobs 5 cm vertically; right foot slides 3 cm.
            f[FOOT_JOINTS[0]] = Vec3::new(0.01 * k as f32, 0.05 * (k % 2) as f32, 0.0);
            f[FOOT_JOINTS[1]] = Vec3::new(0.0, 0.0, 0.03 * k as f32);
        }
        let left_only: Vec<[bool; 2]> = vec![[true, false]; 11];
        let m = foot_skating_cm(&pred, &left_only);
        assert_eq!(m.count, 10);
        close(m.value().unwrap(), 1.0, 1e-4);
        // Right foot in contact on frames 5..=10 only: 5 pairs of 3 cm.
        let right: Vec<[bool; 2]> = (0..11).map(|k| [false, k >= 5]).collect();
        let m = foot_skating_cm(&pred, &right);
        assert_eq!(m.count, 5);
        close(m.value().unwrap(), 3.0, 1e-4);
    }

    #[test]
    fn penetration_depth_and_fraction() {
        let floor = 0.05;
        let pred: Vec<Joints> = (0..10)
            .map(|k| {
                let mut f = [Vec3::splat(1.0); NUM_JOINTS];
                f[FOOT_JOINTS[0]].y = if k % 2 == 0 { 0.03 } else { 0.08 };
                f[FOOT_JOINTS[1]].y = 0.06;
                f
            })
            .collect();
        let p = floor_penetration(&pred, floor);
        assert_eq!(p.samples, 20);
        close(p.fraction().unwrap(), 0.25, 1e-12);
        close(p.mean_depth_cm().unwrap(), 2.0, 1e-4);
    }

    #[test]
    fn floor_is_a_low_percentile_of_the_lower_foot() {
        // Heights 0.00..0.99 for the lower foot: the 2nd percentile of 100 samples is index 1.
        let truth: Vec<Joints> = (0..100)
            .map(|k| {
                let mut f = [Vec3::splat(2.0); NUM_JOINTS];
                f[FOOT_JOINTS[0]].y = 0.01 * k as f32;
                f[FOOT_JOINTS[1]].y = 0.5 + 0.01 * k as f32;
                f
            })
            .collect();
        close(f64::from(floor_height(&truth).unwrap()), 0.01, 1e-6);
        assert_eq!(floor_height(&[]), None);
    }

    #[test]
    fn means_pool_by_count() {
        let mut a = Mean::default();
        a.add(1.0);
        let mut b = Mean::default();
        b.add(4.0);
        b.add(4.0);
        a.merge(&b);
        close(a.value().unwrap(), 3.0, 1e-12);
        assert_eq!(Mean::default().value(), None);
    }
}
