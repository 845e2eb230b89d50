//! Retargeting a [`SourceClip`] onto our skeleton, then resampling it.
//!
//! (source clip, body, rate) => (local rotations of our 24 joints + root position, at `fps`)
//!
//! 1. **Anchors.** Each of our joints maps to a point on the source skeleton (`maps.rs`). Source FK
//!    gives their positions every frame; bone *directions* come from them.
//! 2. **Reference pose.** A pose where each segment is taken to have no twist relative to its
//!    parent: the source's rest pose when that is an anatomical standing pose (CMU, SparsePoser,
//!    salsa, DeepMimic), else frame 0 (Bandai and iClone, whose rest poses bake joint orients into
//!    the rotations). There our global rotations `T_ref` are solved from the anchors alone (step 4
//!    with each base rotation = the parent's), and each joint gets the constant alignment
//!    `A_j = G_src,ref(k_j)^-1 T_ref(j)`, `k_j` being the joint's rotation source.
//! 3. **Global orientation transfer.** Every frame, the base rotation of joint `j` is
//!    `B_j = G_src(k_j) A_j` (the source segment's rotation since the reference, carried over),
//!    or its parent's rotation times the reference relative rotation when there is no source.
//! 4. **Direction fix.** A joint with one child gets `G_j = arc(B_j d_j, v_j) B_j`, where `d_j` is
//!    our rest bone (the child's offset), `v_j` the source's anchor-to-anchor vector and `arc` the
//!    shortest rotation between two directions: our bone points exactly along the source's, with the
//!    twist of the source segment. The two branching joints (pelvis: hips and spine; spine3: neck
//!    and collars) get the rotation taking our rest frame (primary = spine / neck direction,
//!    secondary = left-to-right hip or collar vector) onto the source's (two-vector / TRIAD
//!    attitude, Black 1964). At the reference pose only, each thigh is also turned about its own
//!    axis so that our knee's hinge axis (local x) matches the source's knee flexion axis, found as
//!    the mean of `thigh × shank` over the clip's bent-knee frames in the source thigh's frame;
//!    without this, a reference pose with turned-in legs would leave the knees bending about a
//!    skewed axis.
//! 5. **Trim.** Up to [`MAX_TRIM`] leading frames are dropped when they are a converter's run-in
//!    rather than motion (see `retarget_frames`; counted in [`ClipMeta::trimmed_frames`]).
//! 6. **Root.** Our pelvis follows the source's mid-hip point scaled by the ratio of leg lengths
//!    (hip → knee → ankle, ours over the source's). The whole clip is then lifted or lowered so
//!    that its lowest foot contact points (heel or toe of either foot; the 1st percentile over the
//!    frames of each frame's lowest one, so that a few glitch frames do not decide) touch y = 0.
//! 7. **Resampling** (`resample`): each output time `k / fps` is interpolated between the two
//!    nearest source frames, local rotations by slerp (shortest arc), the root linearly.
use crate::maps::{self, anchor_pos, Reference, Resolved};
use crate::source::{SkeletonKind, SourceClip};
use crate::ImportError;
use glam::{Mat3, Quat, Vec3};
use simucap_body::{forward_kinematics, Body, Pose, NUM_JOINTS, PARENTS};
use std::path::PathBuf;

/// Where a retargeted clip came from and what was done to it.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipMeta {
    pub source_path: PathBuf,
    pub kind: SkeletonKind,
    pub source_fps: f32,
    pub source_frames: usize,
    /// Factor applied to the source root translation (our leg length / the source's).
    pub root_scale: f32,
    /// Vertical shift applied after scaling so that the lowest foot point is on the floor, m.
    pub floor_shift: f32,
    /// Leading source frames dropped as not part of the motion (see `retarget_frames`); output
    /// frame 0 is source frame `trimmed_frames`.
    pub trimmed_frames: usize,
    /// Fastest joint speed over the clip (our skeleton, at the source rate), m/s: a glitch
    /// detector (real motion stays under about 25 m/s; a few source clips have spikes to 150).
    pub max_joint_speed: f32,
}

/// Most leading frames `retarget_frames` may drop.
pub const MAX_TRIM: usize = 5;

/// A clip on our skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// Frame rate, Hz.
    pub fps: f32,
    pub poses: Vec<Pose>,
    pub meta: ClipMeta,
}

/// Retarget `clip` onto `body` and resample it to `fps` (Hz).
pub fn retarget(clip: &SourceClip, body: &Body, fps: f32) -> Result<Clip, ImportError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(ImportError::Retarget {
            path: clip.path.clone(),
            msg: format!("output rate {fps} Hz is not positive"),
        });
    }
    let (poses, meta) = retarget_frames(clip, body)?;
    let poses = resample(&poses, clip.fps, fps);
    Ok(Clip { fps, poses, meta })
}

/// Children lists of our skeleton.
fn children() -> [Vec<usize>; NUM_JOINTS] {
    let mut c: [Vec<usize>; NUM_JOINTS] = Default::default();
    for (j, p) in PARENTS.iter().enumerate() {
        if let Some(p) = p {
            c[*p].push(j);
        }
    }
    c
}

/// Orthonormal frame with `primary` as its y column and `secondary` (made orthogonal) as x.
fn frame(primary: Vec3, secondary: Vec3) -> Option<Mat3> {
    let e1 = primary.try_normalize()?;
    let e2 = (secondary - e1 * secondary.dot(e1)).try_normalize()?;
    Some(Mat3::from_cols(e2, e1, e2.cross(e1)))
}

struct Solver {
    rest_pos: [Vec3; NUM_JOINTS],
    offsets: [Vec3; NUM_JOINTS],
    children: [Vec<usize>; NUM_JOINTS],
    /// (joint, primary child, left, right) of the branching joints.
    branches: [(usize, usize, usize, usize); 2],
}

impl Solver {
    fn new(body: &Body) -> Self {
        Solver {
            rest_pos: body.rest_positions(),
            offsets: body.offsets,
            children: children(),
            branches: [(0, 3, 1, 2), (9, 12, 13, 14)],
        }
    }

    /// Global rotations from anchor positions and base rotations (see the module docs).
    /// `twist[j]`: a world direction the joint's local x axis should point to (as far as the bone
    /// direction allows), used at the reference pose for the knee hinge axes.
    fn solve(
        &self,
        anchors: &[Option<Vec3>; NUM_JOINTS],
        base: &dyn Fn(usize, &[Quat; NUM_JOINTS]) -> Quat,
        twist: &[Option<Vec3>; NUM_JOINTS],
    ) -> [Quat; NUM_JOINTS] {
        let mut g = [Quat::IDENTITY; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            let b = base(j, &g);
            g[j] = b;
            if let Some(&(_, pc, l, r)) = self.branches.iter().find(|x| x.0 == j) {
                if let (Some(pj), Some(ppc), Some(pl), Some(pr)) =
                    (anchors[j], anchors[pc], anchors[l], anchors[r])
                {
                    let src = frame(ppc - pj, pl - pr);
                    let tgt = frame(
                        self.rest_pos[pc] - self.rest_pos[j],
                        self.rest_pos[l] - self.rest_pos[r],
                    );
                    if let (Some(s), Some(t)) = (src, tgt) {
                        g[j] = Quat::from_mat3(&(s * t.transpose())).normalize();
                    }
                }
                continue;
            }
            if let [c] = self.children[j][..] {
                if let (Some(pj), Some(pc)) = (anchors[j], anchors[c]) {
                    let u = (b * self.offsets[c]).try_normalize();
                    let v = (pc - pj).try_normalize();
                    if let (Some(u), Some(v)) = (u, v) {
                        g[j] = (Quat::from_rotation_arc(u, v) * b).normalize();
                        if let Some(d) = twist[j] {
                            // Turn about the bone so that local x points along `d` (both projected
                            // perpendicular to the bone).
                            let cur = (g[j] * Vec3::X).reject_from_normalized(v).try_normalize();
                            let want = d.reject_from_normalized(v).try_normalize();
                            if let (Some(cur), Some(want)) = (cur, want) {
                                g[j] = (Quat::from_rotation_arc(cur, want) * g[j]).normalize();
                            }
                        }
                    }
                }
            }
        }
        g
    }
}

fn anchors_of(r: &Resolved, pos: &[Vec3]) -> [Option<Vec3>; NUM_JOINTS] {
    let mut a = [None; NUM_JOINTS];
    for k in 0..NUM_JOINTS {
        a[k] = r.anchor[k].map(|x| anchor_pos(pos, x));
    }
    a
}

/// The anatomical knee flexion axis of each leg (left, right) in the frame of the source joint that
/// carries the thigh: the mean over the clip of `thigh × shank` (frames where the knee bends more
/// than 20°) expressed in that joint's frame. It fixes the thigh's twist at the reference pose so
/// that our knee bends about its x axis (see the module docs). `None` without enough bent frames.
fn knee_axes(clip: &SourceClip, res: &Resolved) -> [Option<Vec3>; 2] {
    let (mut rot, mut pos) = (Vec::new(), Vec::new());
    let mut acc = [(Vec3::ZERO, 0usize); 2];
    let step = (clip.frames / 200).max(1);
    for f in (0..clip.frames).step_by(step) {
        clip.global(f, &mut rot, &mut pos);
        let a = anchors_of(res, &pos);
        for (side, (hip, knee, ankle)) in [(1usize, 4usize, 7usize), (2, 5, 8)]
            .into_iter()
            .enumerate()
        {
            let (Some(h), Some(k), Some(an), Some(r)) = (a[hip], a[knee], a[ankle], res.rot[hip])
            else {
                continue;
            };
            let (Some(t), Some(sh)) = ((k - h).try_normalize(), (an - k).try_normalize()) else {
                continue;
            };
            let n = t.cross(sh);
            if n.length() > 20f32.to_radians().sin() {
                acc[side].0 += rot[r].conjugate() * n.normalize();
                acc[side].1 += 1;
            }
        }
    }
    acc.map(|(v, n)| if n >= 5 { v.try_normalize() } else { None })
}

/// Retarget at the source's own frame rate (no resampling).
pub fn retarget_frames(
    clip: &SourceClip,
    body: &Body,
) -> Result<(Vec<Pose>, ClipMeta), ImportError> {
    let err = |msg: String| ImportError::Retarget {
        path: clip.path.clone(),
        msg,
    };
    if clip.frames == 0 {
        return Err(err("the clip has no frames".into()));
    }
    let info = maps::info(clip.kind);
    let res = maps::resolve(&clip.skeleton, &info.map).map_err(err)?;
    let solver = Solver::new(body);
    let n = clip.skeleton.len();
    let (mut rot, mut pos) = (Vec::with_capacity(n), Vec::with_capacity(n));
    match info.reference {
        Reference::Rest => {
            rot = vec![Quat::IDENTITY; n];
            pos = clip.skeleton.rest_positions();
        }
        Reference::FirstFrame => clip.global(0, &mut rot, &mut pos),
    }
    let ref_anchors = anchors_of(&res, &pos);
    let ref_rot = rot.clone();
    let axes = knee_axes(clip, &res);
    let mut twist = [None; NUM_JOINTS];
    for (hip, axis) in [(1usize, axes[0]), (2, axes[1])] {
        if let (Some(k), Some(a)) = (res.rot[hip], axis) {
            twist[hip] = Some(ref_rot[k] * a);
        }
    }
    let t_ref = solver.solve(
        &ref_anchors,
        &|j, g| PARENTS[j].map_or(Quat::IDENTITY, |p| g[p]),
        &twist,
    );
    let mut align = [Quat::IDENTITY; NUM_JOINTS];
    let mut rel = [Quat::IDENTITY; NUM_JOINTS];
    for j in 0..NUM_JOINTS {
        if let Some(k) = res.rot[j] {
            align[j] = ref_rot[k].conjugate() * t_ref[j];
        }
        if let Some(p) = PARENTS[j] {
            rel[j] = t_ref[p].conjugate() * t_ref[j];
        }
    }
    let ours = body.offsets[4].length() + body.offsets[7].length();
    let theirs = maps::leg_length(&clip.skeleton, &res)
        .filter(|l| *l > 1e-3)
        .ok_or_else(|| err("source legs have no length".into()))?;
    let scale = ours / theirs;
    let mut poses = Vec::with_capacity(clip.frames);
    for f in 0..clip.frames {
        clip.global(f, &mut rot, &mut pos);
        let anchors = anchors_of(&res, &pos);
        let g = solver.solve(
            &anchors,
            &|j, g| match (res.rot[j], PARENTS[j]) {
                (Some(k), _) => rot[k] * align[j],
                (None, Some(p)) => g[p] * rel[j],
                (None, None) => Quat::IDENTITY,
            },
            &[None; NUM_JOINTS],
        );
        let mut local = [Quat::IDENTITY; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            local[j] = match PARENTS[j] {
                Some(p) => (g[p].conjugate() * g[j]).normalize(),
                None => g[j],
            };
        }
        let root = anchors[0].unwrap_or(Vec3::ZERO) * scale;
        if !root.is_finite() || local.iter().any(|q| !q.is_finite()) {
            return Err(err(format!("non-finite pose at frame {f}")));
        }
        poses.push(Pose { local, root });
    }
    // Leading frames that are not motion: some sources start by swinging a joint in from a
    // converter's initial pose (salsa: the hands at 20-33 m/s over the first 3 frames). Up to
    // MAX_TRIM leading frames are dropped while our fastest joint moves faster than 6 m/s and more
    // than 4 times the clip's typical peak speed (median over frames 5-25).
    let fk: Vec<_> = poses.iter().map(|p| forward_kinematics(body, p)).collect();
    let speeds: Vec<f32> = fk
        .windows(2)
        .map(|w| {
            (0..NUM_JOINTS)
                .map(|j| (w[1].positions[j] - w[0].positions[j]).length())
                .fold(0.0, f32::max)
                * clip.fps
        })
        .collect();
    let mut trimmed = 0;
    if speeds.len() > 30 {
        let mut typical: Vec<f32> = speeds[5..25].to_vec();
        typical.sort_by(f32::total_cmp);
        let typical = typical[typical.len() / 2].max(0.5);
        while trimmed < MAX_TRIM && speeds[trimmed] > 6.0 && speeds[trimmed] > 4.0 * typical {
            trimmed += 1;
        }
    }
    poses.drain(..trimmed);
    let max_joint_speed = speeds.iter().skip(trimmed).copied().fold(0.0, f32::max);
    let contacts = body.foot_contact_points();
    // Per frame, the lowest heel / toe point; the floor is the 1st percentile of those (robust to
    // a few glitch frames that would otherwise lift the whole clip).
    let mut lows: Vec<f32> = fk
        .iter()
        .skip(trimmed)
        .map(|gp| {
            let mut low = f32::INFINITY;
            for (side, ankle) in [7usize, 8].into_iter().enumerate() {
                for c in [contacts[side].heel, contacts[side].toe] {
                    low = low.min((gp.positions[ankle] + gp.rotations[ankle] * c).y);
                }
            }
            low
        })
        .collect();
    lows.sort_by(f32::total_cmp);
    let lowest = lows.get(lows.len() / 100).copied().unwrap_or(0.0);
    let shift = if lowest.is_finite() { -lowest } else { 0.0 };
    for p in &mut poses {
        p.root.y += shift;
    }
    let meta = ClipMeta {
        source_path: clip.path.clone(),
        kind: clip.kind,
        source_fps: clip.fps,
        source_frames: clip.frames,
        root_scale: scale,
        floor_shift: shift,
        trimmed_frames: trimmed,
        max_joint_speed,
    };
    Ok((poses, meta))
}

/// Resample poses from `from_fps` to `to_fps`: output frame `k` is at time `k / to_fps`, for every
/// time within the source's span `[0, (n - 1) / from_fps]`; local rotations are slerped along the
/// shortest arc, root positions interpolated linearly.
pub fn resample(poses: &[Pose], from_fps: f32, to_fps: f32) -> Vec<Pose> {
    if poses.is_empty() || !(from_fps > 0.0 && to_fps > 0.0) {
        return Vec::new();
    }
    let span = (poses.len() - 1) as f64 / from_fps as f64;
    let count = (span * to_fps as f64 + 1e-6).floor() as usize + 1;
    (0..count)
        .map(|k| {
            let u = k as f64 / to_fps as f64 * from_fps as f64;
            let i = (u.floor() as usize).min(poses.len() - 1);
            let a = (u - i as f64) as f32;
            let (p, q) = (&poses[i], &poses[(i + 1).min(poses.len() - 1)]);
            if a <= 1e-6 {
                return *p;
            }
            let mut local = [Quat::IDENTITY; NUM_JOINTS];
            for j in 0..NUM_JOINTS {
                let mut b = q.local[j];
                if p.local[j].dot(b) < 0.0 {
                    b = -b;
                }
                local[j] = p.local[j].slerp(b, a).normalize();
            }
            Pose {
                local,
                root: p.root.lerp(q.root, a),
            }
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    #[test]
    fn resample_halves_and_slerps() {
        let mut a = Pose::rest(Vec3::ZERO);
        let mut b = Pose::rest(Vec3::new(1.0, 0.0, 0.0));
        a.local[4] = Quat::IDENTITY;
        b.local[4] = -Quat::from_rotation_x(1.0); // opposite hemisphere: must take the short way
        let out = resample(&[a, b], 30.0, 60.0);
        assert_eq!(out.len(), 3);
        assert!((out[1].root.x - 0.5).abs() < 1e-6);
        let want = Quat::from_rotation_x(0.5);
        assert!(
            out[1].local[4].dot(want).abs() > 0.99999,
            "{:?}",
            out[1].local[4]
        );
        assert_eq!(out[2], b);
        // 120 → 60 keeps every other frame.
        let many: Vec<Pose> = (0..9).map(|i| Pose::rest(Vec3::splat(i as f32))).collect();
        let out = resample(&many, 120.0, 60.0);
        assert_eq!(out.len(), 5);
        assert_eq!(out[3].root, Vec3::splat(6.0));
    }

    #[test]
    fn frame_rotation_maps_rest_frame() {
        let q = Quat::from_euler(glam::EulerRot::YXZ, 0.3, -0.4, 1.1);
        let (p, s) = (Vec3::new(0.1, 1.0, 0.0), Vec3::X);
        let m = frame(q * p, q * s).unwrap() * frame(p, s).unwrap().transpose();
        assert!(Quat::from_mat3(&m).dot(q).abs() > 0.99999);
    }
}

/// Bone-direction agreement between a retargeted clip and its source.
#[derive(Clone, Debug, PartialEq)]
pub struct DirectionErrors {
    /// Mean and max angle (degrees) over the limb and spine bones (every bone `j → child` of a
    /// joint with one child, both ends anchored), over the output frames that fall on source frames.
    pub mean_deg: f32,
    pub max_deg: f32,
    /// Same over the branch bones (pelvis → hips / spine1, spine3 → neck / collars), whose
    /// directions at rest differ between skeletons (a shape difference, not a motion one).
    pub branch_mean_deg: f32,
    pub branch_max_deg: f32,
    /// Frames compared and bones per frame.
    pub frames: usize,
    pub bones: usize,
}

/// Compare the bone directions of `clip` (retargeted from `src` onto `body`) with the source's.
pub fn direction_errors(
    src: &SourceClip,
    body: &Body,
    clip: &Clip,
) -> Result<DirectionErrors, ImportError> {
    let info = maps::info(src.kind);
    let res = maps::resolve(&src.skeleton, &info.map).map_err(|msg| ImportError::Retarget {
        path: src.path.clone(),
        msg,
    })?;
    let kids = children();
    let (mut rot, mut pos) = (Vec::new(), Vec::new());
    let (mut sum, mut max, mut cnt) = (0.0f64, 0.0f32, 0usize);
    let (mut bsum, mut bmax, mut bcnt) = (0.0f64, 0.0f32, 0usize);
    let mut frames = 0;
    let mut bones = 0;
    for (k, pose) in clip.poses.iter().enumerate() {
        let u = k as f64 * src.fps as f64 / clip.fps as f64 + clip.meta.trimmed_frames as f64;
        let f = u.round();
        if (u - f).abs() > 1e-3 || f as usize >= src.frames {
            continue;
        }
        src.global(f as usize, &mut rot, &mut pos);
        let a = anchors_of(&res, &pos);
        let g = forward_kinematics(body, pose);
        frames += 1;
        bones = 0;
        for j in 0..NUM_JOINTS {
            for &c in &kids[j] {
                let (Some(pj), Some(pc)) = (a[j], a[c]) else {
                    continue;
                };
                let (Some(v), Some(w)) = (
                    (pc - pj).try_normalize(),
                    (g.positions[c] - g.positions[j]).try_normalize(),
                ) else {
                    continue;
                };
                let deg = v.dot(w).clamp(-1.0, 1.0).acos().to_degrees();
                if kids[j].len() == 1 {
                    sum += deg as f64;
                    max = max.max(deg);
                    cnt += 1;
                    bones += 1;
                } else {
                    bsum += deg as f64;
                    bmax = bmax.max(deg);
                    bcnt += 1;
                }
            }
        }
    }
    Ok(DirectionErrors {
        mean_deg: if cnt > 0 {
            (sum / cnt as f64) as f32
        } else {
            f32::NAN
        },
        max_deg: max,
        branch_mean_deg: if bcnt > 0 {
            (bsum / bcnt as f64) as f32
        } else {
            f32::NAN
        },
        branch_max_deg: bmax,
        frames,
        bones,
    })
}
