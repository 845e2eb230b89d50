//! Recomputing our body proportions ([`simucap_body::PROPORTIONS`], [`simucap_body::HAND_FOREARM_RATIO`])
//! from real skeletons; the method is documented in `simucap_body`'s `build.rs`.
use crate::maps::{self, anchor_pos};
use crate::source::{SkeletonKind, SourceClip};
use glam::Vec3;
use simucap_body::{Proportions, NUM_JOINTS, PARENTS};

/// Left/right pairs of our joints.
pub const PAIRS: [(usize, usize); 11] = [
    (1, 2),
    (4, 5),
    (7, 8),
    (10, 11),
    (13, 14),
    (16, 17),
    (18, 19),
    (20, 21),
    (22, 23),
    (1, 2),
    (1, 2),
];

fn mirror(v: Vec3) -> Vec3 {
    Vec3::new(-v.x, v.y, v.z)
}

/// Proportions from T-pose skeletons `(height in m, clip)` (SparsePoser kind; frame 0 is the
/// T-pose frame, whose root height over y = 0, the floor, places the rest pose). The hand offsets are set from `hand_ratio`.
pub fn proportions_from_tposes(
    people: &[(f32, SourceClip)],
    hand_ratio: f32,
) -> Option<Proportions> {
    let info = maps::info(SkeletonKind::SparsePoser23);
    let mut sum = [Vec3::ZERO; NUM_JOINTS];
    let mut ankle = 0.0;
    let (mut rot, mut pos) = (Vec::new(), Vec::new());
    for (h, c) in people {
        let res = maps::resolve(&c.skeleton, &info.map).ok()?;
        // The skeleton's rest (all rotations zero: an upright T-pose with this person's bone
        // lengths), its root at the height of the file's single frame (y = 0 is the floor).
        c.global(0, &mut rot, &mut pos);
        let root = pos.first().copied().unwrap_or(Vec3::ZERO);
        pos = c
            .skeleton
            .rest_positions()
            .into_iter()
            .map(|p| p + Vec3::new(0.0, root.y, 0.0))
            .collect();
        let mut p = [Vec3::ZERO; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            if let Some(a) = res.anchor[j] {
                p[j] = anchor_pos(&pos, a);
            }
        }
        for j in 1..22 {
            let par = PARENTS[j]?;
            sum[j] += (p[j] - p[par]) / *h;
        }
        ankle += 0.5 * (p[7].y + p[8].y) / *h;
    }
    let n = people.len().max(1) as f32;
    let mut o = sum.map(|v| v / n);
    for &(l, r) in &PAIRS {
        let m = 0.5 * (o[l] + mirror(o[r]));
        o[l] = m;
        o[r] = mirror(m);
    }
    for j in [3, 6, 9, 12, 15] {
        o[j].x = 0.0;
    }
    o[0] = Vec3::ZERO;
    o[22] = o[20] * hand_ratio;
    o[23] = mirror(o[22]);
    Some(Proportions {
        offsets: o.map(|v| v.to_array()),
        ankle_height: ankle / n,
    })
}

/// Hand / forearm length ratio of one skeleton: (wrist → hand anchor) / (elbow → wrist), both
/// sides averaged, at rest. `None` when the skeleton has no hand anchor.
pub fn hand_forearm_ratio(c: &SourceClip) -> Option<f32> {
    let res = maps::resolve(&c.skeleton, &maps::info(c.kind).map).ok()?;
    let rest = c.skeleton.rest_positions();
    let p = |j: usize| res.anchor[j].map(|a| anchor_pos(&rest, a));
    let mut r = 0.0;
    for (e, w, h) in [(18, 20, 22), (19, 21, 23)] {
        let (e, w, h) = (p(e)?, p(w)?, p(h)?);
        r += 0.5 * (h - w).length() / (w - e).length().max(1e-6);
    }
    Some(r)
}
