//! Scoring one sequence's prediction against its truth with every metric, and pooling scores.
use crate::metrics::{self, Drift, Joints, Mean, Penetration, Rotations};
use crate::sequence::EvalSequence;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use simucap_body::NUM_JOINTS;

/// What the pipeline produced for a sequence, one entry per frame.
#[derive(Clone, Debug, Default)]
pub struct Prediction {
    /// Global joint positions (the pipeline's `PoseFrame::joints`).
    pub joints: Vec<Joints>,
    /// Global joint rotations (forward kinematics of `PoseFrame::local`).
    pub rotations: Vec<Rotations>,
    /// Root translation (`PoseFrame::root`).
    pub root: Vec<Vec3>,
    /// Foot-contact probabilities `[left, right]`.
    pub contact: Vec<[f32; 2]>,
}

/// Every metric's accumulator for one sequence or a pool of sequences.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    pub mpjpe_mm: Mean,
    pub pa_mpjpe_mm: Mean,
    pub jitter: Mean,
    /// Jitter of the ground truth itself (a reference for the prediction's).
    pub jitter_truth: Mean,
    pub sip_deg: Mean,
    pub angular_deg: Mean,
    pub root_aligned_cm: Mean,
    pub drift: Drift,
    pub skating_cm: Mean,
    pub penetration: Penetration,
    /// Fraction of (foot, frame) samples whose predicted contact (probability > 0.5) equals the
    /// truth's label.
    pub contact_accuracy: Mean,
    pub per_joint_position_mm: [Mean; NUM_JOINTS],
    pub per_joint_angular_deg: [Mean; NUM_JOINTS],
    pub per_joint_root_aligned_cm: [Mean; NUM_JOINTS],
}

/// The final numbers (`None` where a metric has no samples).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Global MPJPE, mm.
    pub mpjpe_mm: Option<f64>,
    /// Procrustes-aligned MPJPE, mm.
    pub pa_mpjpe_mm: Option<f64>,
    /// Jitter, 10² m/s³.
    pub jitter: Option<f64>,
    /// Jitter of the ground truth, 10² m/s³.
    pub jitter_truth: Option<f64>,
    /// SIP error, degrees.
    pub sip_deg: Option<f64>,
    /// Angular error, degrees.
    pub angular_deg: Option<f64>,
    /// Root-aligned joint position error, cm.
    pub root_aligned_cm: Option<f64>,
    /// Translation drift, % of distance travelled.
    pub drift_percent: Option<f64>,
    /// Foot skating, cm per contact frame.
    pub skating_cm: Option<f64>,
    /// Fraction of (foot, frame) samples below the floor.
    pub penetration_fraction: Option<f64>,
    /// Mean depth of those samples, cm.
    pub penetration_depth_cm: Option<f64>,
    /// Contact prediction accuracy (0–1).
    pub contact_accuracy: Option<f64>,
}

impl Scores {
    /// Pool another sequence's scores into these.
    pub fn merge(&mut self, o: &Scores) {
        self.mpjpe_mm.merge(&o.mpjpe_mm);
        self.pa_mpjpe_mm.merge(&o.pa_mpjpe_mm);
        self.jitter.merge(&o.jitter);
        self.jitter_truth.merge(&o.jitter_truth);
        self.sip_deg.merge(&o.sip_deg);
        self.angular_deg.merge(&o.angular_deg);
        self.root_aligned_cm.merge(&o.root_aligned_cm);
        self.drift.merge(&o.drift);
        self.skating_cm.merge(&o.skating_cm);
        self.penetration.merge(&o.penetration);
        self.contact_accuracy.merge(&o.contact_accuracy);
        for j in 0..NUM_JOINTS {
            self.per_joint_position_mm[j].merge(&o.per_joint_position_mm[j]);
            self.per_joint_angular_deg[j].merge(&o.per_joint_angular_deg[j]);
            self.per_joint_root_aligned_cm[j].merge(&o.per_joint_root_aligned_cm[j]);
        }
    }

    pub fn metrics(&self) -> Metrics {
        Metrics {
            mpjpe_mm: self.mpjpe_mm.value(),
            pa_mpjpe_mm: self.pa_mpjpe_mm.value(),
            jitter: self.jitter.value(),
            jitter_truth: self.jitter_truth.value(),
            sip_deg: self.sip_deg.value(),
            angular_deg: self.angular_deg.value(),
            root_aligned_cm: self.root_aligned_cm.value(),
            drift_percent: self.drift.percent(),
            skating_cm: self.skating_cm.value(),
            penetration_fraction: self.penetration.fraction(),
            penetration_depth_cm: self.penetration.mean_depth_cm(),
            contact_accuracy: self.contact_accuracy.value(),
        }
    }
}

/// Score `pred` against `seq` (frames beyond the shorter of the two are ignored).
pub fn score(seq: &EvalSequence, pred: &Prediction) -> Scores {
    let fps = f64::from(seq.fps);
    let mut contact_accuracy = Mean::default();
    for (p, t) in pred.contact.iter().zip(&seq.contact) {
        for s in 0..2 {
            contact_accuracy.add(if (p[s] > 0.5) == t[s] { 1.0 } else { 0.0 });
        }
    }
    let truth_root: Vec<Vec3> = seq.poses.iter().map(|p| p.root).collect();
    let floor = metrics::floor_height(&seq.joints);
    let n = pred.joints.len().min(seq.joints.len());
    let per_joint_root_aligned_cm = metrics::per_joint_root_aligned_error_cm(
        &pred.rotations,
        &seq.rotations,
        &seq.body.offsets,
    );
    let mut root_aligned_cm = Mean::default();
    for m in &per_joint_root_aligned_cm {
        root_aligned_cm.merge(m);
    }
    Scores {
        mpjpe_mm: metrics::mpjpe_mm(&pred.joints, &seq.joints),
        pa_mpjpe_mm: metrics::pa_mpjpe_mm(&pred.joints, &seq.joints),
        jitter: metrics::jitter(&pred.joints, fps),
        jitter_truth: metrics::jitter(&seq.joints[..n], fps),
        sip_deg: metrics::sip_error_deg(&pred.rotations, &seq.rotations),
        angular_deg: metrics::angular_error_deg(&pred.rotations, &seq.rotations),
        root_aligned_cm,
        drift: metrics::translation_drift(&pred.root, &truth_root),
        skating_cm: metrics::foot_skating_cm(&pred.joints, &seq.contact),
        penetration: floor.map_or_else(Penetration::default, |f| {
            metrics::floor_penetration(&pred.joints, f)
        }),
        contact_accuracy,
        per_joint_position_mm: metrics::per_joint_position_error_mm(&pred.joints, &seq.joints),
        per_joint_angular_deg: metrics::per_joint_angular_error_deg(
            &pred.rotations,
            &seq.rotations,
        ),
        per_joint_root_aligned_cm,
    }
}
