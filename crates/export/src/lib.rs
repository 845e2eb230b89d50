//! Exports a take — a [`Body`], a frame rate and one [`Pose`] per frame — to files other tools
//! read:
//!
//! - [`write_glb`] / [`to_glb`]: glTF 2.0 binary (`.glb`, Khronos glTF 2.0 specification): our
//!   24-joint skeleton as a skin (joint nodes named with SMPL's names, hierarchy from
//!   [`simucap_body::PARENTS`], rest translations from [`Body::offsets`], inverse bind matrices), a
//!   simple skinned mesh (one cylinder per bone, rigidly bound), and one animation with a rotation
//!   channel per joint and the root's translation, sampled at the capture rate (see `glb.rs`).
//! - [`write_bvh`] / [`to_bvh`]: Biovision Hierarchy text with the same skeleton, in metres, with
//!   per-joint Euler channel orders chosen to keep gimbal lock away from the usual range of motion
//!   (see `bvh.rs`).
//!
//! Both formats share our conventions (y-up, right-handed, metres, facing +z; glTF's own
//! convention), so no axis conversion happens here. Quaternions are written x, y, z, w (glTF order).
//!
//! [`Format`] picks the writer from a file name (for the CLI).
//!
//! # Tests and external tools
//!
//! `cargo test -p simucap-export` also runs the Khronos glTF-Validator (npm `gltf-validator`,
//! pinned in `tests/package.json`; install with `npm ci --no-audit --no-fund` in
//! `crates/export/tests`) through `tests/validate.mjs`, and Blender (PyPI `bpy`, a Python found as
//! `$SIMUCAP_BPY_PYTHON` or `python3`) through `tests/blender_import.py`. The validator tests skip
//! with a message when node or the package is missing, and fail when `CI` is set; the Blender test
//! skips when `bpy` cannot be imported.
//!
//! Bad input (no frames, a non-positive frame rate, non-finite or zero-length rotations, non-finite
//! positions or offsets) is reported as an [`ExportError`], never a panic.
#![forbid(unsafe_code)]

use simucap_body::{Body, Pose};

mod bvh;
mod glb;
mod mesh;

pub use bvh::{channel_order, to_bvh, write_bvh, EulerOrder};
pub use glb::{to_glb, write_glb, GENERATOR};

/// Export file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// glTF 2.0 binary (`.glb`).
    Glb,
    /// Biovision Hierarchy (`.bvh`).
    Bvh,
}

impl Format {
    /// The format a file name asks for, by its extension (`.glb` / `.bvh`, any case).
    pub fn from_path(path: &std::path::Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "glb" => Some(Format::Glb),
            "bvh" => Some(Format::Bvh),
            _ => None,
        }
    }

    /// Write `take` in this format.
    pub fn write(self, take: &Take, out: impl std::io::Write) -> Result<(), ExportError> {
        match self {
            Format::Glb => write_glb(take, out),
            Format::Bvh => write_bvh(take, out),
        }
    }
}

/// A recorded (or synthesised) motion on one body, sampled at a constant rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Take {
    /// The performer's body (offsets define the skeleton's rest pose).
    pub body: Body,
    /// Frame rate, Hz: frame `f` is at `f / fps` seconds.
    pub fps: f32,
    /// One pose per frame.
    pub poses: Vec<Pose>,
}

impl Take {
    /// A take from its parts (checked by the writers, see [`Take::check`]).
    pub fn new(body: Body, fps: f32, poses: Vec<Pose>) -> Take {
        Take { body, fps, poses }
    }

    /// Duration, seconds (frame count / rate).
    pub fn duration(&self) -> f32 {
        self.poses.len() as f32 / self.fps
    }

    /// Checks what both writers need: at least one frame, a positive finite rate, finite offsets,
    /// finite root positions and finite, non-zero rotations (they are normalised on export).
    pub fn check(&self) -> Result<(), ExportError> {
        if self.poses.is_empty() {
            return Err(ExportError::Empty);
        }
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(ExportError::BadFps(self.fps));
        }
        for (j, o) in self.body.offsets.iter().enumerate() {
            if !o.is_finite() {
                return Err(ExportError::BadBody {
                    joint: joint_name(j),
                });
            }
        }
        for (f, p) in self.poses.iter().enumerate() {
            if !p.root.is_finite() {
                return Err(ExportError::BadPose {
                    frame: f,
                    what: "root position is not finite".into(),
                });
            }
            for (j, q) in p.local.iter().enumerate() {
                let n = q.length();
                if !(q.is_finite() && n > 1e-6) {
                    return Err(ExportError::BadPose {
                        frame: f,
                        what: format!("rotation of {} is {q} (not a rotation)", joint_name(j)),
                    });
                }
            }
        }
        Ok(())
    }
}

fn joint_name(j: usize) -> &'static str {
    simucap_body::JOINT_NAMES.get(j).copied().unwrap_or("?")
}

/// Why a take could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("the take has no frames")]
    Empty,
    #[error("the frame rate must be a positive finite number of Hz, got {0}")]
    BadFps(f32),
    #[error("the body's offset of joint {joint} is not finite")]
    BadBody { joint: &'static str },
    #[error("frame {frame}: {what}")]
    BadPose { frame: usize, what: String },
    #[error("the take is too long for a .glb: {bytes} bytes (the container's limit is 4 GiB)")]
    TooLarge { bytes: u64 },
    #[error("frame times are not strictly increasing at frame {frame} (f32 time {time} s): the take is too long for its rate")]
    Times { frame: usize, time: f32 },
    #[error("could not serialise the glTF JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("could not write the GLB container: {0}")]
    Glb(String),
    #[error("could not write: {0}")]
    Io(#[from] std::io::Error),
}

/// Unit quaternions of one frame, sign-continuous with `prev` (q and -q are the same rotation;
/// interpolating between keys of opposite sign would take the long way round).
pub(crate) fn continuous(prev: Option<glam::Quat>, q: glam::Quat) -> glam::Quat {
    let q = q.normalize();
    match prev {
        Some(p) if p.dot(q) < 0.0 => -q,
        _ => q,
    }
}
