//! Physics trajectories (`FORMAT.md` §7): per sequence, the root translation and root velocity the
//! physics optimiser produced when driven by *perturbed ground truth* (the TSN's training target).
//! This module is the format only (types, writer, reader); the run itself lives in the CLI
//! (`simucap dataset physics`), which is the layer that may use both this crate and the physics.
use crate::DatasetError;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// `format` field of `physics/index.json` and of each file's metadata.
pub const PHYSICS_FORMAT_NAME: &str = "simucap-dataset-physics";
/// `version` field; readers refuse others.
pub const PHYSICS_FORMAT_VERSION: u32 = 1;
/// Default sub-folder of the dataset folder.
pub const PHYSICS_DIR: &str = "physics";
/// Tensors of a physics file and their shapes (`T` = frames).
pub const PHYSICS_TENSORS: [(&str, &str); 3] = [
    ("root_pos_physics", "[T, 3]"),
    ("root_vel_physics", "[T, 3]"),
    ("scale", "[1]"),
];

/// How the ground truth was perturbed to stand in for the networks' error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Perturbation {
    /// RMS angle of the per-frame, per-joint rotation noise (rotation vector with i.i.d. normal
    /// components of σ = this / √3, applied in the joint frame), degrees.
    pub rotation_noise_deg: f32,
    /// The per-sequence velocity scale `s` is drawn from U(scale_min, scale_max).
    pub scale_min: f32,
    pub scale_max: f32,
    /// σ of the white noise added to each component of each joint velocity, m/s.
    pub velocity_noise: f32,
    /// Probability that a foot's contact label is flipped in a frame.
    pub contact_flip: f32,
    /// Causal exponential smoothing of the flipped labels: `c ← c + α (label − c)`, this is α.
    pub contact_alpha: f32,
}

impl Default for Perturbation {
    fn default() -> Self {
        Perturbation {
            rotation_noise_deg: 2.0,
            scale_min: 0.7,
            scale_max: 1.3,
            velocity_noise: 0.05,
            contact_flip: 0.05,
            contact_alpha: 0.6,
        }
    }
}

impl Perturbation {
    /// No perturbation at all (scale 1, no noise, labels as they are).
    pub fn none() -> Self {
        Perturbation {
            rotation_noise_deg: 0.0,
            scale_min: 1.0,
            scale_max: 1.0,
            velocity_noise: 0.0,
            contact_flip: 0.0,
            contact_alpha: 1.0,
        }
    }

    /// Check every parameter is finite and in range.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |name: &str, v: f32, lo: f32, hi: f32| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(format!(
                    "perturbation `{name}` = {v} is outside [{lo}, {hi}]"
                ))
            }
        };
        ok("rotation_noise_deg", self.rotation_noise_deg, 0.0, 90.0)?;
        ok("scale_min", self.scale_min, 0.0, 10.0)?;
        ok("scale_max", self.scale_max, self.scale_min, 10.0)?;
        ok("velocity_noise", self.velocity_noise, 0.0, 10.0)?;
        ok("contact_flip", self.contact_flip, 0.0, 1.0)?;
        ok("contact_alpha", self.contact_alpha, 1e-3, 1.0)
    }
}

/// One sequence's physics trajectory (flattened row-major).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PhysicsTrajectory {
    pub frames: usize,
    /// `[T, 3]`: root (pelvis) position after each frame's physics step, world, m.
    pub root_pos: Vec<f32>,
    /// `[T, 3]`: root linear velocity after each step, world, m/s.
    pub root_vel: Vec<f32>,
    /// The per-sequence velocity scale `s` applied to the ground-truth joint velocities.
    pub scale: f32,
}

impl PhysicsTrajectory {
    /// Check lengths and finiteness.
    pub fn validate(&self) -> Result<(), String> {
        for (name, data) in [
            ("root_pos_physics", &self.root_pos),
            ("root_vel_physics", &self.root_vel),
        ] {
            if data.len() != self.frames * 3 {
                return Err(format!(
                    "tensor `{name}` has {} values, shape [{}, 3] needs {}",
                    data.len(),
                    self.frames,
                    self.frames * 3
                ));
            }
            if data.iter().any(|v| !v.is_finite()) {
                return Err(format!("tensor `{name}` holds a non-finite value"));
            }
        }
        if !self.scale.is_finite() {
            return Err("tensor `scale` is not finite".into());
        }
        Ok(())
    }
}

/// Per-sequence entry of `physics/index.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicsEntry {
    /// Sequence id: the dataset file's stem (`seq/<id>.safetensors`).
    pub id: String,
    /// The physics file, relative to the physics folder: `<id>.safetensors`.
    pub file: String,
    /// The dataset sequence it was computed from, relative to the dataset folder.
    pub sequence: String,
    pub split: crate::Split,
    pub frames: usize,
    /// Velocity scale `s` applied.
    pub scale: f32,
    /// Seed of this sequence's perturbation (`seed ^ FNV-1a-64(origin)`).
    pub seed: u64,
    /// Floor height the optimiser used (world y), m.
    pub floor_height: f32,
    /// The optimiser's health counters (frames, qp_failures, relaxed_solves,
    /// kinematic_fallbacks, state_resets, bad_inputs, clamped_inputs, dense_fallbacks).
    pub health: BTreeMap<String, u64>,
    /// Per-sequence tracking metrics (`rms_vel_error`, `rms_pos_error`, `mean_speed_ratio`, …).
    pub metrics: BTreeMap<String, f64>,
}

/// `physics/index.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicsIndex {
    pub format: String,
    pub version: u32,
    /// Format and version of the dataset it was computed from.
    pub dataset_format: String,
    pub dataset_version: u32,
    pub description: String,
    pub fps: f32,
    pub tensors: Vec<(String, String)>,
    /// `tool`, `seed`, `max_frames`, `jobs`.
    pub build: BTreeMap<String, String>,
    pub perturbation: Perturbation,
    /// `Debug` rendering of the `simucap_physics::PhysicsConfig` used (floor height per sequence).
    pub physics_config: String,
    /// Wall time of the run, s.
    pub seconds: f64,
    /// Total frames written.
    pub frames: usize,
    pub sequences: Vec<PhysicsEntry>,
    /// `(dataset file, error)` of sequences that could not be processed.
    pub failures: Vec<(String, String)>,
    /// Pooled tracking metrics over every frame written.
    pub summary: BTreeMap<String, f64>,
}

impl PhysicsIndex {
    /// Read `DIR/index.json` (DIR = the physics folder), checking the format name and version.
    pub fn read(dir: &Path) -> Result<PhysicsIndex, DatasetError> {
        let path = dir.join(crate::INDEX_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| DatasetError::io(&path, e))?;
        let index: PhysicsIndex =
            serde_json::from_str(&text).map_err(|source| DatasetError::Json {
                path: path.display().to_string(),
                source,
            })?;
        if index.format != PHYSICS_FORMAT_NAME || index.version != PHYSICS_FORMAT_VERSION {
            return Err(DatasetError::PhysicsVersion {
                path: path.display().to_string(),
                format: index.format,
                version: index.version,
            });
        }
        Ok(index)
    }

    /// Write `DIR/index.json` (pretty-printed).
    pub fn write(&self, dir: &Path) -> Result<(), DatasetError> {
        let path = dir.join(crate::INDEX_FILE);
        let text = serde_json::to_string_pretty(self).map_err(|source| DatasetError::Json {
            path: path.display().to_string(),
            source,
        })?;
        std::fs::write(&path, text).map_err(|e| DatasetError::io(&path, e))
    }
}

fn le_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Write a physics trajectory. `metadata` is stored as a JSON string under the header's
/// `__metadata__["simucap"]` (serde_json orders object keys, so equal inputs give equal bytes);
/// `format` and `version` are added to it.
pub fn write_physics(
    path: &Path,
    traj: &PhysicsTrajectory,
    metadata: &serde_json::Map<String, serde_json::Value>,
) -> Result<(), DatasetError> {
    let err = |message: String| DatasetError::Safetensors {
        path: path.display().to_string(),
        message,
    };
    traj.validate().map_err(err)?;
    let t = traj.frames;
    let data = [
        ("root_pos_physics", le_bytes(&traj.root_pos), vec![t, 3]),
        ("root_vel_physics", le_bytes(&traj.root_vel), vec![t, 3]),
        ("scale", le_bytes(&[traj.scale]), vec![1]),
    ];
    let mut views = Vec::with_capacity(data.len());
    for (name, bytes, shape) in &data {
        let view =
            TensorView::new(Dtype::F32, shape.clone(), bytes).map_err(|e| err(e.to_string()))?;
        views.push((name.to_string(), view));
    }
    let mut meta = metadata.clone();
    meta.insert("format".into(), PHYSICS_FORMAT_NAME.into());
    meta.insert("version".into(), PHYSICS_FORMAT_VERSION.into());
    let mut info = HashMap::new();
    info.insert(
        "simucap".to_string(),
        serde_json::Value::Object(meta).to_string(),
    );
    let buf = safetensors::serialize(views, Some(info)).map_err(|e| err(e.to_string()))?;
    std::fs::write(path, buf).map_err(|e| DatasetError::io(path, e))
}

/// Read a physics file written by [`write_physics`]: the trajectory and its metadata object.
/// Checks the metadata's format/version, every tensor's dtype and shape, and finiteness.
pub fn read_physics(
    path: &Path,
) -> Result<
    (
        PhysicsTrajectory,
        serde_json::Map<String, serde_json::Value>,
    ),
    DatasetError,
> {
    let p = path.display().to_string();
    let buf = std::fs::read(path).map_err(|e| DatasetError::io(path, e))?;
    let serr = |message: String| DatasetError::Safetensors {
        path: p.clone(),
        message,
    };
    let (_, header) = SafeTensors::read_metadata(&buf).map_err(|e| serr(e.to_string()))?;
    let meta_text = header
        .metadata()
        .as_ref()
        .and_then(|m| m.get("simucap"))
        .ok_or_else(|| serr("no `simucap` metadata entry".into()))?;
    let meta: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(meta_text).map_err(|e| serr(format!("metadata: {e}")))?;
    let format = meta.get("format").and_then(|v| v.as_str()).unwrap_or("");
    let version = meta.get("version").and_then(|v| v.as_u64()).unwrap_or(0);
    if format != PHYSICS_FORMAT_NAME || version != u64::from(PHYSICS_FORMAT_VERSION) {
        return Err(DatasetError::PhysicsVersion {
            path: p,
            format: format.to_string(),
            version: u32::try_from(version).unwrap_or(u32::MAX),
        });
    }
    let st = SafeTensors::deserialize(&buf).map_err(|e| serr(e.to_string()))?;
    let tensor = |name: &str| -> Result<(Vec<usize>, Vec<f32>), DatasetError> {
        let terr = |message: String| DatasetError::Tensor {
            path: p.clone(),
            name: name.into(),
            message,
        };
        let view = st.tensor(name).map_err(|e| terr(e.to_string()))?;
        if view.dtype() != Dtype::F32 {
            return Err(terr(format!("dtype {:?}, expected F32", view.dtype())));
        }
        let data = view
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok((view.shape().to_vec(), data))
    };
    let (pos_shape, root_pos) = tensor("root_pos_physics")?;
    let (vel_shape, root_vel) = tensor("root_vel_physics")?;
    let (scale_shape, scale) = tensor("scale")?;
    let frames = pos_shape.first().copied().unwrap_or(0);
    for (name, got, want) in [
        ("root_pos_physics", &pos_shape, vec![frames, 3]),
        ("root_vel_physics", &vel_shape, vec![frames, 3]),
        ("scale", &scale_shape, vec![1]),
    ] {
        if *got != want {
            return Err(DatasetError::Tensor {
                path: p.clone(),
                name: name.into(),
                message: format!("shape {got:?}, expected {want:?}"),
            });
        }
    }
    let traj = PhysicsTrajectory {
        frames,
        root_pos,
        root_vel,
        scale: scale.first().copied().unwrap_or(f32::NAN),
    };
    traj.validate().map_err(serr)?;
    Ok((traj, meta))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    #[test]
    fn roundtrip_and_bad_files() {
        let dir = std::env::temp_dir().join(format!("simucap_physics_fmt_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let traj = PhysicsTrajectory {
            frames: 2,
            root_pos: vec![0.0, 0.9, 0.0, 0.01, 0.9, 0.0],
            root_vel: vec![0.6, 0.0, 0.0, 0.6, 0.1, 0.0],
            scale: 1.1,
        };
        let mut meta = serde_json::Map::new();
        meta.insert("seed".into(), 7.into());
        let path = dir.join("a.safetensors");
        write_physics(&path, &traj, &meta).unwrap();
        let (back, m) = read_physics(&path).unwrap();
        assert_eq!(back, traj);
        assert_eq!(m.get("seed").and_then(|v| v.as_u64()), Some(7));
        assert_eq!(
            m.get("format").and_then(|v| v.as_str()),
            Some(PHYSICS_FORMAT_NAME)
        );
        // A truncated file and a non-finite trajectory are errors, not panics.
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        assert!(read_physics(&path).is_err());
        std::fs::write(&path, b"xx").unwrap();
        assert!(read_physics(&path).is_err());
        let bad = PhysicsTrajectory {
            root_vel: vec![f32::NAN; 6],
            ..traj.clone()
        };
        assert!(write_physics(&path, &bad, &meta).is_err());
        let short = PhysicsTrajectory { frames: 3, ..traj };
        assert!(write_physics(&path, &short, &meta).is_err());
        assert!(Perturbation::default().validate().is_ok());
        assert!(Perturbation::none().validate().is_ok());
        let p = Perturbation {
            scale_max: 0.5,
            ..Perturbation::default()
        };
        assert!(p.validate().is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
