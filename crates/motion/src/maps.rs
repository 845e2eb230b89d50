//! Per-skeleton knowledge: how each source skeleton's axes and units convert to ours, and where each
//! of our 24 joints sits on it (the joint-name maps).
//!
//! A target joint is mapped to an *anchor* on the source skeleton, `lerp(a, b, t)` of two source
//! joint positions (`b` is a child of `a` or `t = 0`, so the anchor is rigid in `a`'s frame), and to
//! a *rotation source*: the source joint whose global rotation carries the target segment's twist.
//! Bone directions come from the anchors; see `retarget.rs`.
use crate::source::{SkeletonKind, SourceClip, SourceSkeleton};
use glam::{Quat, Vec3};
use simucap_body::NUM_JOINTS;

/// Where one of our joints sits on a source skeleton.
#[derive(Clone, Copy, Debug)]
pub(crate) struct JointMap {
    /// Anchor `lerp(a, b, t)`; `b == ""` means the anchor is `a`. `a == ""`: unmapped.
    pub a: &'static str,
    pub b: &'static str,
    pub t: f32,
    /// Rotation source ("" = none: the segment follows its parent).
    pub rot: &'static str,
}

const fn j(a: &'static str, rot: &'static str) -> JointMap {
    JointMap {
        a,
        b: "",
        t: 0.0,
        rot,
    }
}
const fn l(a: &'static str, b: &'static str, t: f32, rot: &'static str) -> JointMap {
    JointMap { a, b, t, rot }
}
const NONE: JointMap = JointMap {
    a: "",
    b: "",
    t: 0.0,
    rot: "",
};
/// Sentinel for the pelvis: the midpoint of the two hip anchors.
pub const MID_HIPS: &str = "<mid-hips>";

/// Which pose serves as the reference where each segment is assumed to have no twist relative to
/// its parent (see `retarget.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Reference {
    /// The skeleton's rest pose (all rotations identity) is an anatomical standing pose.
    Rest,
    /// The rest pose is not anatomical (joint orients baked into the rotations): use frame 0.
    FirstFrame,
}

/// Everything the importer and the retargeter know about one skeleton kind.
pub(crate) struct KindInfo {
    /// Axes change applied at import (file axes → ours).
    pub axes: Quat,
    /// File length unit in metres.
    pub scale: f32,
    pub reference: Reference,
    /// Our joints, index order.
    pub map: [JointMap; NUM_JOINTS],
}

/// CMU ASF length unit: 1/0.45 inch.
pub const CMU_UNIT: f32 = 0.0254 / 0.45;

// Index order: pelvis, L_hip, R_hip, spine1, L_knee, R_knee, spine2, L_ankle, R_ankle, spine3,
// L_foot, R_foot, neck, L_collar, R_collar, head, L_shoulder, R_shoulder, L_elbow, R_elbow,
// L_wrist, R_wrist, L_hand, R_hand.
const CMU31: [JointMap; NUM_JOINTS] = [
    j(MID_HIPS, "Hips"),
    j("LeftHip", "LeftHip"),
    j("RightHip", "RightHip"),
    j("Chest", "Chest"),
    j("LeftKnee", "LeftKnee"),
    j("RightKnee", "RightKnee"),
    l("Chest", "Chest2", 0.6, "Chest"),
    j("LeftAnkle", "LeftAnkle"),
    j("RightAnkle", "RightAnkle"),
    j("Chest2", "Chest2"),
    j("LeftToe", "LeftToe"),
    j("RightToe", "RightToe"),
    j("Neck", "Neck"),
    l("LeftCollar", "LeftShoulder", 0.3, "LeftCollar"),
    l("RightCollar", "RightShoulder", 0.3, "RightCollar"),
    j("Head", "Head"),
    j("LeftShoulder", "LeftShoulder"),
    j("RightShoulder", "RightShoulder"),
    j("LeftElbow", "LeftElbow"),
    j("RightElbow", "RightElbow"),
    j("LeftWrist", "LeftWrist"),
    j("RightWrist", "RightWrist"),
    j("LFingers", "lhand"),
    j("RFingers", "rhand"),
];

/// The same CMU skeleton with MotionBuilder-style names (cgspeed's other release; `cmu_extra_bvh`).
const CMU31_MB: [JointMap; NUM_JOINTS] = [
    j(MID_HIPS, "Hips"),
    j("LeftUpLeg", "LeftUpLeg"),
    j("RightUpLeg", "RightUpLeg"),
    j("Spine", "Spine"),
    j("LeftLeg", "LeftLeg"),
    j("RightLeg", "RightLeg"),
    l("Spine", "Spine1", 0.6, "Spine"),
    j("LeftFoot", "LeftFoot"),
    j("RightFoot", "RightFoot"),
    j("Spine1", "Spine1"),
    j("LeftToeBase", "LeftToeBase"),
    j("RightToeBase", "RightToeBase"),
    j("Neck1", "Neck1"),
    l("LeftShoulder", "LeftArm", 0.3, "LeftShoulder"),
    l("RightShoulder", "RightArm", 0.3, "RightShoulder"),
    j("Head", "Head"),
    j("LeftArm", "LeftArm"),
    j("RightArm", "RightArm"),
    j("LeftForeArm", "LeftForeArm"),
    j("RightForeArm", "RightForeArm"),
    j("LeftHand", "LeftHand"),
    j("RightHand", "RightHand"),
    j("LeftHandIndex1", "LeftFingerBase"),
    j("RightHandIndex1", "RightFingerBase"),
];

const CMULI38: [JointMap; NUM_JOINTS] = [
    j(MID_HIPS, "root"),
    j("lfemur", "lfemur"),
    j("rfemur", "rfemur"),
    j("upperback", "upperback"),
    j("ltibia", "ltibia"),
    j("rtibia", "rtibia"),
    l("upperback", "thorax", 0.6, "upperback"),
    j("lfoot", "lfoot"),
    j("rfoot", "rfoot"),
    j("thorax", "thorax"),
    j("ltoes", "ltoes"),
    j("rtoes", "rtoes"),
    j("upperneck", "upperneck"),
    l("lclavicle", "lhumerus", 0.3, "lclavicle"),
    l("rclavicle", "rhumerus", 0.3, "rclavicle"),
    j("head", "head"),
    j("lhumerus", "lhumerus"),
    j("rhumerus", "rhumerus"),
    j("lradius", "lradius"),
    j("rradius", "rradius"),
    j("lwrist", "lwrist"),
    j("rwrist", "rwrist"),
    j("lfingers", "lhand"),
    j("rfingers", "rhand"),
];

const BANDAI22: [JointMap; NUM_JOINTS] = [
    j(MID_HIPS, "Hips"),
    j("UpperLeg_L", "UpperLeg_L"),
    j("UpperLeg_R", "UpperLeg_R"),
    l("Hips", "Spine", 0.5, "Hips"),
    j("LowerLeg_L", "LowerLeg_L"),
    j("LowerLeg_R", "LowerLeg_R"),
    j("Spine", "Spine"),
    j("Foot_L", "Foot_L"),
    j("Foot_R", "Foot_R"),
    j("Chest", "Chest"),
    j("Toes_L", "Toes_L"),
    j("Toes_R", "Toes_R"),
    j("Neck", "Neck"),
    j("Shoulder_L", "Shoulder_L"),
    j("Shoulder_R", "Shoulder_R"),
    j("Head", "Head"),
    j("UpperArm_L", "UpperArm_L"),
    j("UpperArm_R", "UpperArm_R"),
    j("LowerArm_L", "LowerArm_L"),
    j("LowerArm_R", "LowerArm_R"),
    j("Hand_L", "Hand_L"),
    j("Hand_R", "Hand_R"),
    NONE,
    NONE,
];

const SPARSEPOSER23: [JointMap; NUM_JOINTS] = [
    j(MID_HIPS, "Hips"),
    j("LeftHip", "LeftHip"),
    j("RightHip", "RightHip"),
    j("Chest", "Chest"),
    j("LeftKnee", "LeftKnee"),
    j("RightKnee", "RightKnee"),
    j("Chest3", "Chest3"),
    j("LeftAnkle", "LeftAnkle"),
    j("RightAnkle", "RightAnkle"),
    j("Chest4", "Chest4"),
    j("LeftToe", "LeftToe"),
    j("RightToe", "RightToe"),
    j("Neck", "Neck"),
    j("LeftCollar", "LeftCollar"),
    j("RightCollar", "RightCollar"),
    j("Head", "Head"),
    j("LeftShoulder", "LeftShoulder"),
    j("RightShoulder", "RightShoulder"),
    j("LeftElbow", "LeftElbow"),
    j("RightElbow", "RightElbow"),
    j("LeftWrist", "LeftWrist"),
    j("RightWrist", "RightWrist"),
    NONE,
    NONE,
];

const SALSA43: [JointMap; NUM_JOINTS] = [
    j(MID_HIPS, "hip"),
    j("lThigh", "lThigh"),
    j("rThigh", "rThigh"),
    l("hip", "abdomen", 0.5, "hip"),
    j("lShin", "lShin"),
    j("rShin", "rShin"),
    j("abdomen", "abdomen"),
    j("lFoot", "lFoot"),
    j("rFoot", "rFoot"),
    j("chest", "chest"),
    j("lFoot_end", "lFoot"),
    j("rFoot_end", "rFoot"),
    j("neck", "neck"),
    j("lCollar", "lCollar"),
    j("rCollar", "rCollar"),
    j("head", "head"),
    j("lShldr", "lShldr"),
    j("rShldr", "rShldr"),
    j("lForeArm", "lForeArm"),
    j("rForeArm", "rForeArm"),
    j("lHand", "lHand"),
    j("rHand", "rHand"),
    j("lMid1", "lHand"),
    j("rMid1", "rHand"),
];

const ICLONE: [JointMap; NUM_JOINTS] = [
    j(MID_HIPS, "CC_Base_Pelvis"),
    j("CC_Base_L_Thigh", "CC_Base_L_Thigh"),
    j("CC_Base_R_Thigh", "CC_Base_R_Thigh"),
    j("CC_Base_Spine01", "CC_Base_Spine01"),
    j("CC_Base_L_Calf", "CC_Base_L_Calf"),
    j("CC_Base_R_Calf", "CC_Base_R_Calf"),
    l("CC_Base_Spine01", "CC_Base_Spine02", 0.6, "CC_Base_Spine01"),
    j("CC_Base_L_Foot", "CC_Base_L_Foot"),
    j("CC_Base_R_Foot", "CC_Base_R_Foot"),
    l(
        "CC_Base_Spine02",
        "CC_Base_NeckTwist01",
        0.6,
        "CC_Base_Spine02",
    ),
    j("CC_Base_L_ToeBase", "CC_Base_L_ToeBase"),
    j("CC_Base_R_ToeBase", "CC_Base_R_ToeBase"),
    j("CC_Base_NeckTwist01", "CC_Base_NeckTwist01"),
    j("CC_Base_L_Clavicle", "CC_Base_L_Clavicle"),
    j("CC_Base_R_Clavicle", "CC_Base_R_Clavicle"),
    j("CC_Base_Head", "CC_Base_Head"),
    j("CC_Base_L_Upperarm", "CC_Base_L_Upperarm"),
    j("CC_Base_R_Upperarm", "CC_Base_R_Upperarm"),
    j("CC_Base_L_Forearm", "CC_Base_L_Forearm"),
    j("CC_Base_R_Forearm", "CC_Base_R_Forearm"),
    j("CC_Base_L_Hand", "CC_Base_L_Hand"),
    j("CC_Base_R_Hand", "CC_Base_R_Hand"),
    j("CC_Base_L_Mid1", "CC_Base_L_Hand"),
    j("CC_Base_R_Mid1", "CC_Base_R_Hand"),
];

const DEEPMIMIC15: [JointMap; NUM_JOINTS] = [
    j(MID_HIPS, "root"),
    j("left_hip", "left_hip"),
    j("right_hip", "right_hip"),
    l("root", "chest", 0.33, "root"),
    j("left_knee", "left_knee"),
    j("right_knee", "right_knee"),
    l("root", "chest", 0.67, "root"),
    j("left_ankle", "left_ankle"),
    j("right_ankle", "right_ankle"),
    l("chest", "neck", 0.5, "chest"),
    j("", "left_ankle"),
    j("", "right_ankle"),
    j("neck", "neck"),
    l("chest", "left_shoulder", 0.7, "chest"),
    l("chest", "right_shoulder", 0.7, "chest"),
    j("", "neck"),
    j("left_shoulder", "left_shoulder"),
    j("right_shoulder", "right_shoulder"),
    j("left_elbow", "left_elbow"),
    j("right_elbow", "right_elbow"),
    j("left_wrist", "left_wrist"),
    j("right_wrist", "right_wrist"),
    NONE,
    NONE,
];

/// Our own 24-joint skeleton (BVH written by `simucap-export`): every joint maps to itself.
const SIMUCAP24: [JointMap; NUM_JOINTS] = [
    j("pelvis", "pelvis"),
    j("L_hip", "L_hip"),
    j("R_hip", "R_hip"),
    j("spine1", "spine1"),
    j("L_knee", "L_knee"),
    j("R_knee", "R_knee"),
    j("spine2", "spine2"),
    j("L_ankle", "L_ankle"),
    j("R_ankle", "R_ankle"),
    j("spine3", "spine3"),
    j("L_foot", "L_foot"),
    j("R_foot", "R_foot"),
    j("neck", "neck"),
    j("L_collar", "L_collar"),
    j("R_collar", "R_collar"),
    j("head", "head"),
    j("L_shoulder", "L_shoulder"),
    j("R_shoulder", "R_shoulder"),
    j("L_elbow", "L_elbow"),
    j("R_elbow", "R_elbow"),
    j("L_wrist", "L_wrist"),
    j("R_wrist", "R_wrist"),
    j("L_hand", "L_hand"),
    j("R_hand", "R_hand"),
];

/// Axes, units, reference and map of a skeleton kind.
pub(crate) fn info(kind: SkeletonKind) -> KindInfo {
    use SkeletonKind as K;
    let id = Quat::IDENTITY;
    match kind {
        K::Cmu31 => KindInfo {
            axes: id,
            scale: CMU_UNIT,
            reference: Reference::Rest,
            map: CMU31,
        },
        K::Cmu31Mb => KindInfo {
            axes: id,
            scale: CMU_UNIT,
            reference: Reference::Rest,
            map: CMU31_MB,
        },
        K::CmuLi38 => KindInfo {
            axes: id,
            scale: CMU_UNIT,
            reference: Reference::Rest,
            map: CMULI38,
        },
        K::Bandai22 => KindInfo {
            axes: id,
            scale: 0.01,
            reference: Reference::FirstFrame,
            map: BANDAI22,
        },
        K::SparsePoser23 => KindInfo {
            axes: id,
            scale: 1.0,
            reference: Reference::Rest,
            map: SPARSEPOSER23,
        },
        K::Salsa43 => KindInfo {
            axes: id,
            scale: 1.0,
            reference: Reference::Rest,
            map: SALSA43,
        },
        K::IClone => KindInfo {
            axes: id,
            scale: 0.01,
            reference: Reference::FirstFrame,
            map: ICLONE,
        },
        // Our own files: metres, y-up, facing +z, T-pose rest.
        K::Simucap24 => KindInfo {
            axes: id,
            scale: 1.0,
            reference: Reference::Rest,
            map: SIMUCAP24,
        },
        // DeepMimic's humanoid faces +x with its right side on +z: a -90° turn about y.
        K::DeepMimic15 => KindInfo {
            axes: Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2),
            scale: 1.0,
            reference: Reference::Rest,
            map: DEEPMIMIC15,
        },
    }
}

/// Recognise a BVH skeleton by its joint names.
pub(crate) fn detect_bvh(s: &SourceSkeleton) -> Option<SkeletonKind> {
    let has = |n: &str| s.find(n).is_some();
    if has("pelvis") && has("L_hip") && has("spine3") && has("R_hand") {
        Some(SkeletonKind::Simucap24)
    } else if has("CC_Base_Hip") || has("CC_Base_Pelvis") {
        Some(SkeletonKind::IClone)
    } else if has("UpperLeg_L") && has("Toes_L") {
        Some(SkeletonKind::Bandai22)
    } else if has("lThigh") && has("lShin") && has("abdomen") {
        Some(SkeletonKind::Salsa43)
    } else if has("LHipJoint") && has("LeftToe") {
        Some(SkeletonKind::Cmu31)
    } else if has("LHipJoint") && has("LeftUpLeg") && has("LeftToeBase") {
        Some(SkeletonKind::Cmu31Mb)
    } else if has("Chest4") && has("LeftToe") {
        Some(SkeletonKind::SparsePoser23)
    } else {
        None
    }
}

/// The resolved map: source joint indices for every target joint.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Resolved {
    /// Anchor: (a, b, t); `None` when unmapped. For the pelvis, `a`/`b` are the two hips, t = 0.5.
    pub anchor: [Option<(usize, usize, f32)>; NUM_JOINTS],
    pub rot: [Option<usize>; NUM_JOINTS],
}

/// Resolve names to indices; a missing name is an error message naming it.
pub(crate) fn resolve(
    s: &SourceSkeleton,
    map: &[JointMap; NUM_JOINTS],
) -> Result<Resolved, String> {
    let find = |n: &str| {
        s.find(n)
            .ok_or_else(|| format!("skeleton has no joint named '{n}'"))
    };
    let mut anchor = [None; NUM_JOINTS];
    let mut rot = [None; NUM_JOINTS];
    for (k, m) in map.iter().enumerate() {
        if m.a == MID_HIPS {
            continue;
        }
        if !m.a.is_empty() {
            let a = find(m.a)?;
            anchor[k] = Some(if m.b.is_empty() {
                (a, a, 0.0)
            } else {
                (a, find(m.b)?, m.t)
            });
        }
        if !m.rot.is_empty() {
            rot[k] = Some(find(m.rot)?);
        }
    }
    let (Some((lh, _, _)), Some((rh, _, _))) = (anchor[1], anchor[2]) else {
        return Err("no hip joints".into());
    };
    anchor[0] = Some((lh, rh, 0.5));
    Ok(Resolved { anchor, rot })
}

/// Anchor position from FK positions.
pub(crate) fn anchor_pos(pos: &[Vec3], a: (usize, usize, f32)) -> Vec3 {
    let pa = pos.get(a.0).copied().unwrap_or(Vec3::ZERO);
    let pb = pos.get(a.1).copied().unwrap_or(pa);
    pa.lerp(pb, a.2)
}

/// Leg chain (ankle → knee → hip, our indices): the source's leg length for root scaling and
/// height estimates.
const LEG: [(usize, usize); 2] = [(7, 4), (4, 1)];

fn chain(
    pos: &[Vec3; NUM_JOINTS],
    ok: &[bool; NUM_JOINTS],
    links: &[(usize, usize)],
) -> Option<f32> {
    let mut s = 0.0;
    for &(a, b) in links {
        if !(ok[a] && ok[b]) {
            return None;
        }
        s += (pos[a] - pos[b]).length();
    }
    Some(s)
}

/// Anchor positions of our joints at the source's rest pose.
pub(crate) fn rest_anchors(
    s: &SourceSkeleton,
    r: &Resolved,
) -> ([Vec3; NUM_JOINTS], [bool; NUM_JOINTS]) {
    let rest = s.rest_positions();
    let mut p = [Vec3::ZERO; NUM_JOINTS];
    let mut ok = [false; NUM_JOINTS];
    for k in 0..NUM_JOINTS {
        if let Some(a) = r.anchor[k] {
            p[k] = anchor_pos(&rest, a);
            ok[k] = true;
        }
    }
    (p, ok)
}

/// Source leg length (hip → knee → ankle), m.
pub(crate) fn leg_length(s: &SourceSkeleton, r: &Resolved) -> Option<f32> {
    let (p, ok) = rest_anchors(s, r);
    chain(&p, &ok, &LEG)
}

/// Height estimate: the source's leg length (hip → knee → ankle at rest) divided by that length's
/// share of the height in our proportions (0.487, from the nine SparsePoser people). The legs are
/// used alone because the trunk anchors differ more between skeletons; people's leg/height ratios
/// vary by a few per cent, so this is an estimate to ±5 %. For retargeted sets (iClone) it is the
/// rig's height, not the performer's.
pub(crate) fn subject_height(c: &SourceClip) -> Option<f32> {
    let info = info(c.kind);
    let r = resolve(&c.skeleton, &info.map).ok()?;
    let src = leg_length(&c.skeleton, &r)?;
    let p = simucap_body::PROPORTIONS.offsets;
    let ours = Vec3::from_array(p[4]).length() + Vec3::from_array(p[7]).length();
    (ours > 0.0).then(|| src / ours)
}
