//! A clip as imported, on its own skeleton (before retargeting), already converted to our units and
//! axes: metres, y-up, right-handed, the person facing +z with the left side on +x at rest.
use glam::{Quat, Vec3};
use std::path::PathBuf;

/// The file format a clip came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    Bvh,
    /// CMU mocap as exponential maps (Li et al. 2018), CSV.
    CmuLiExpmap,
    /// DeepMimic motion JSON.
    DeepMimic,
}

/// The skeletons of the shared motion data (each has its own joint-name map, see `maps.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SkeletonKind {
    /// CMU 31-joint BVH (cgspeed conversion; `cmu_subject131_bvh`, `cmu_extra_bvh`).
    Cmu31,
    /// The same CMU 31-joint skeleton with MotionBuilder-style names (`cmu_extra_bvh`).
    Cmu31Mb,
    /// Bandai Namco 22-joint BVH (joint_Root + 21).
    Bandai22,
    /// SparsePoser 23-joint T-pose BVH.
    SparsePoser23,
    /// Daz/Poser-style 43-joint BVH (CMU salsa, outworldz conversion).
    Salsa43,
    /// Reallusion Character Creator rig, 100 (101) joints.
    IClone,
    /// CMU ASF skeleton with 38 joints as in Li et al. 2018.
    CmuLi38,
    /// DeepMimic's 15-link humanoid.
    DeepMimic15,
    /// simucap's own 24-joint skeleton (SMPL names), as written by `simucap-export`.
    Simucap24,
}

/// A source skeleton: names, parents (`parents[j] < j`), rest offsets in the parent's frame (m).
/// At rest (all rotations identity) every joint frame is aligned with the world.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceSkeleton {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    pub offsets: Vec<Vec3>,
}

impl SourceSkeleton {
    /// Number of joints.
    pub fn len(&self) -> usize {
        self.names.len()
    }
    /// True when there are no joints.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// Index of a joint by exact name.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
    /// Rest (all rotations identity) world positions, root at the origin.
    pub fn rest_positions(&self) -> Vec<Vec3> {
        let mut pos = vec![Vec3::ZERO; self.len()];
        for j in 0..self.len() {
            pos[j] = match self.parents[j] {
                Some(p) => pos[p] + self.offsets[j],
                None => self.offsets[j],
            };
        }
        pos
    }
}

/// A clip on its source skeleton, in our units and axes.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceClip {
    pub path: PathBuf,
    pub format: Format,
    pub kind: SkeletonKind,
    pub skeleton: SourceSkeleton,
    /// Frame rate, Hz.
    pub fps: f32,
    /// Number of frames.
    pub frames: usize,
    /// Local rotation of every joint, frame-major (`frames × skeleton.len()`).
    pub rotations: Vec<Quat>,
    /// Local translation of every joint (its offset unless the format animates it; the root's is
    /// its world position), frame-major, metres.
    pub translations: Vec<Vec3>,
    /// Leading frames the importer dropped as not part of the motion (a rest or T-pose frame the
    /// converters prepend; see [`SourceClip::drop_leading_outlier`]).
    pub skipped_frames: usize,
}

impl SourceClip {
    /// Duration, seconds.
    pub fn duration(&self) -> f32 {
        if self.fps > 0.0 {
            self.frames as f32 / self.fps
        } else {
            0.0
        }
    }

    /// Global rotations and positions of every joint at frame `f` (FK), written into the buffers.
    pub fn global(&self, f: usize, rot: &mut Vec<Quat>, pos: &mut Vec<Vec3>) {
        let n = self.skeleton.len();
        rot.clear();
        pos.clear();
        let base = f.min(self.frames.saturating_sub(1)) * n;
        for j in 0..n {
            let q = self
                .rotations
                .get(base + j)
                .copied()
                .unwrap_or(Quat::IDENTITY);
            let t = self
                .translations
                .get(base + j)
                .copied()
                .unwrap_or(Vec3::ZERO);
            match self.skeleton.parents[j] {
                Some(p) if p < j => {
                    let (rp, pp) = (rot[p], pos[p]);
                    rot.push(rp * q);
                    pos.push(pp + rp * t);
                }
                _ => {
                    rot.push(q);
                    pos.push(t);
                }
            }
        }
    }

    /// Largest joint travel between frames `a` and `b`, metres.
    fn travel(
        &self,
        a: usize,
        b: usize,
        buf: &mut [Vec<Quat>; 2],
        pos: &mut [Vec<Vec3>; 2],
    ) -> f32 {
        let [ra, rb] = buf;
        let [pa, pb] = pos;
        self.global(a, ra, pa);
        self.global(b, rb, pb);
        pa.iter()
            .zip(pb.iter())
            .map(|(x, y)| (*x - *y).length())
            .fold(0.0, f32::max)
    }

    /// Drop frame 0 when it is not part of the motion: some converters prepend a rest or T-pose
    /// frame (all 96 CMU-Li files, the cgspeed `cmu_extra_bvh` files, the salsa files), from which
    /// the motion jumps (30-130 m/s of joint speed at 120 Hz). The rule: some joint travels more
    /// than 0.1 m from frame 0 to 1 *and* more than 5 times its largest travel over the next two
    /// frame steps. Returns whether a frame was dropped.
    pub fn drop_leading_outlier(&mut self) -> bool {
        if self.frames < 4 {
            return false;
        }
        let (mut r, mut p) = (Default::default(), Default::default());
        let first = self.travel(0, 1, &mut r, &mut p);
        let next = self
            .travel(1, 2, &mut r, &mut p)
            .max(self.travel(2, 3, &mut r, &mut p));
        if first > 0.1 && first > 5.0 * next {
            let n = self.skeleton.len();
            self.rotations.drain(..n.min(self.rotations.len()));
            self.translations.drain(..n.min(self.translations.len()));
            self.frames -= 1;
            self.skipped_frames += 1;
            true
        } else {
            false
        }
    }

    /// Change of axes and units: every frame `R` and length factor `s` (applied as
    /// `o' = s R o`, `q' = R q R⁻¹`), so that FK positions become `s R x` and global rotations
    /// `R G R⁻¹`.
    pub(crate) fn convert(&mut self, r: Quat, s: f32) {
        let rinv = r.conjugate();
        for o in &mut self.skeleton.offsets {
            *o = r * *o * s;
        }
        for q in &mut self.rotations {
            *q = (r * *q * rinv).normalize();
        }
        for t in &mut self.translations {
            *t = r * *t * s;
        }
    }

    /// Standing height of the performer estimated from the rest skeleton, m: the vertical extent
    /// of the rest pose from the lowest foot joint to the head joint, plus the head's top (a fixed
    /// fraction of the height, from our proportions) and the ankle's height where the skeleton ends
    /// at the ankle. `None` when the skeleton has no recognisable head or feet.
    pub fn subject_height(&self) -> Option<f32> {
        crate::maps::subject_height(self)
    }
}
