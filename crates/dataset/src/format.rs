//! The on-disk format (specified in `../FORMAT.md`): per sequence one safetensors file of f32
//! tensors, and one `index.json` describing the set.
use crate::split::Split;
use crate::DatasetError;
use glam::{Quat, Vec3};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use simucap_body::{Pose, Sensor, JOINT_NAMES, NUM_JOINTS, NUM_SENSORS, PARENTS};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// `format` field of `index.json`.
pub const FORMAT_NAME: &str = "simucap-dataset";
/// Format version; bump on any incompatible change (readers refuse other versions).
pub const FORMAT_VERSION: u32 = 1;
/// Frame rate of every sequence, Hz.
pub const FPS: f32 = 60.0;
/// Quaternion component order in every tensor.
pub const QUATERNION_ORDER: &str = "xyzw";
/// Name of the index file.
pub const INDEX_FILE: &str = "index.json";

/// Tensor names and shapes (`T` = frames). All are little-endian f32.
pub const TENSORS: [(&str, &str); 11] = [
    ("local_rot", "[T,24,4]"),
    ("root_pos", "[T,3]"),
    ("joint_pos", "[T,24,3]"),
    ("joint_vel", "[T,24,3]"),
    ("imu_ori", "[T,6,4]"),
    ("imu_acc", "[T,6,3]"),
    ("imu_ori_noisy", "[T,6,4]"),
    ("imu_acc_noisy", "[T,6,3]"),
    ("imu_valid_noisy", "[T,6]"),
    ("contact", "[T,2]"),
    ("offsets", "[24,3]"),
];

/// Licence class of a licence tag: `"non-commercial"` for CC BY-NC (Bandai Namco), otherwise
/// `"permissive"`.
pub fn licence_class(licence: &str) -> &'static str {
    let l = licence.to_ascii_lowercase();
    if l.contains("nc")
        && (l.contains("by-nc") || l.contains("non-commercial") || l.contains("noncommercial"))
    {
        "non-commercial"
    } else {
        "permissive"
    }
}

/// Per-sequence metadata (one entry of `index.json`'s `sequences`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SequenceMeta {
    /// File name of the sequence, relative to the dataset folder.
    pub file: String,
    pub split: Split,
    /// Source data set (e.g. `bandai_namco`, `cmu_li2018_expmap`, `performer`).
    pub source: String,
    /// Licence tag as given by the source (e.g. `CC BY-NC 4.0`, `CMU terms`, `MIT`).
    pub licence: String,
    /// `permissive` or `non-commercial` (see [`licence_class`]).
    pub licence_class: String,
    pub activity: String,
    /// Subject standing height, metres (the body the motion was retargeted to).
    pub subject_height: f32,
    pub frames: usize,
    /// Where the motion came from (path relative to the data folder, or a generator description).
    pub origin: String,
    /// Seed of the IMU noise.
    pub noise_seed: u64,
}

/// `index.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Index {
    pub format: String,
    pub version: u32,
    pub fps: f32,
    pub quaternion_order: String,
    pub quaternion_convention: String,
    pub units: String,
    pub world: String,
    pub sensor_order: Vec<String>,
    /// Joint index of the segment each sensor is on.
    pub sensor_segments: Vec<usize>,
    pub joint_names: Vec<String>,
    /// Parent joint index per joint, -1 for the root.
    pub parents: Vec<i32>,
    /// Tensor name → shape.
    pub tensors: Vec<(String, String)>,
    /// How the set was built (licence filter, noise base seed, tool version).
    pub build: BTreeMap<String, String>,
    pub sequences: Vec<SequenceMeta>,
}

impl Index {
    /// An empty index with the format constants filled in.
    pub fn new(build: BTreeMap<String, String>) -> Index {
        Index {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            fps: FPS,
            quaternion_order: QUATERNION_ORDER.into(),
            quaternion_convention:
                "Hamilton, active; local = joint frame -> parent frame (root: -> world)".into(),
            units: "SI: metres, seconds, m/s, m/s^2".into(),
            world: "y-up, right-handed; rest pose faces +z, left = +x".into(),
            sensor_order: Sensor::ALL.iter().map(|s| s.name().to_string()).collect(),
            sensor_segments: Sensor::ALL.iter().map(|s| s.segment().index()).collect(),
            joint_names: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
            parents: PARENTS.iter().map(|p| p.map_or(-1, |p| p as i32)).collect(),
            tensors: TENSORS
                .iter()
                .map(|(n, s)| (n.to_string(), s.to_string()))
                .collect(),
            build,
            sequences: Vec::new(),
        }
    }

    /// Read `DIR/index.json`, checking the format name and version.
    pub fn read(dir: &Path) -> Result<Index, DatasetError> {
        let path = dir.join(INDEX_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| DatasetError::io(&path, e))?;
        let index: Index = serde_json::from_str(&text).map_err(|source| DatasetError::Json {
            path: path.display().to_string(),
            source,
        })?;
        if index.format != FORMAT_NAME || index.version != FORMAT_VERSION {
            return Err(DatasetError::Version {
                path: path.display().to_string(),
                format: index.format,
                version: index.version,
            });
        }
        Ok(index)
    }

    /// Write `DIR/index.json` (pretty-printed).
    pub fn write(&self, dir: &Path) -> Result<(), DatasetError> {
        let path = dir.join(INDEX_FILE);
        let text = serde_json::to_string_pretty(self).map_err(|source| DatasetError::Json {
            path: path.display().to_string(),
            source,
        })?;
        std::fs::write(&path, text).map_err(|e| DatasetError::io(&path, e))
    }
}

/// One sequence's tensors, flattened row-major (shapes in [`TENSORS`]).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Sequence {
    pub frames: usize,
    pub local_rot: Vec<f32>,
    pub root_pos: Vec<f32>,
    pub joint_pos: Vec<f32>,
    pub joint_vel: Vec<f32>,
    pub imu_ori: Vec<f32>,
    pub imu_acc: Vec<f32>,
    pub imu_ori_noisy: Vec<f32>,
    pub imu_acc_noisy: Vec<f32>,
    pub imu_valid_noisy: Vec<f32>,
    pub contact: Vec<f32>,
    pub offsets: Vec<f32>,
}

impl Sequence {
    /// `(name, data, shape)` of every tensor.
    fn tensors(&self) -> [(&'static str, &Vec<f32>, Vec<usize>); 11] {
        let t = self.frames;
        let (j, s) = (NUM_JOINTS, NUM_SENSORS);
        [
            ("local_rot", &self.local_rot, vec![t, j, 4]),
            ("root_pos", &self.root_pos, vec![t, 3]),
            ("joint_pos", &self.joint_pos, vec![t, j, 3]),
            ("joint_vel", &self.joint_vel, vec![t, j, 3]),
            ("imu_ori", &self.imu_ori, vec![t, s, 4]),
            ("imu_acc", &self.imu_acc, vec![t, s, 3]),
            ("imu_ori_noisy", &self.imu_ori_noisy, vec![t, s, 4]),
            ("imu_acc_noisy", &self.imu_acc_noisy, vec![t, s, 3]),
            ("imu_valid_noisy", &self.imu_valid_noisy, vec![t, s]),
            ("contact", &self.contact, vec![t, 2]),
            ("offsets", &self.offsets, vec![j, 3]),
        ]
    }

    fn tensor_mut(&mut self, name: &str) -> Option<&mut Vec<f32>> {
        Some(match name {
            "local_rot" => &mut self.local_rot,
            "root_pos" => &mut self.root_pos,
            "joint_pos" => &mut self.joint_pos,
            "joint_vel" => &mut self.joint_vel,
            "imu_ori" => &mut self.imu_ori,
            "imu_acc" => &mut self.imu_acc,
            "imu_ori_noisy" => &mut self.imu_ori_noisy,
            "imu_acc_noisy" => &mut self.imu_acc_noisy,
            "imu_valid_noisy" => &mut self.imu_valid_noisy,
            "contact" => &mut self.contact,
            "offsets" => &mut self.offsets,
            _ => return None,
        })
    }

    /// Check every tensor has the length its shape says.
    pub fn validate(&self) -> Result<(), String> {
        for (name, data, shape) in self.tensors() {
            let n: usize = shape.iter().product();
            if data.len() != n {
                return Err(format!(
                    "tensor `{name}` has {} values, shape {shape:?} needs {n}",
                    data.len()
                ));
            }
            if data.iter().any(|v| !v.is_finite()) {
                return Err(format!("tensor `{name}` holds a non-finite value"));
            }
        }
        Ok(())
    }

    /// The poses (local rotations + root position) of the sequence.
    pub fn poses(&self) -> Vec<Pose> {
        (0..self.frames)
            .map(|t| {
                let mut local = [Quat::IDENTITY; NUM_JOINTS];
                for (j, q) in local.iter_mut().enumerate() {
                    let b = (t * NUM_JOINTS + j) * 4;
                    if let Some(v) = self.local_rot.get(b..b + 4) {
                        *q = Quat::from_xyzw(v[0], v[1], v[2], v[3]);
                    }
                }
                let root = self
                    .root_pos
                    .get(t * 3..t * 3 + 3)
                    .map_or(Vec3::ZERO, Vec3::from_slice);
                Pose { local, root }
            })
            .collect()
    }

    /// Joint offsets `[24]` stored with the sequence.
    pub fn offsets(&self) -> [Vec3; NUM_JOINTS] {
        std::array::from_fn(|j| {
            self.offsets
                .get(j * 3..j * 3 + 3)
                .map_or(Vec3::ZERO, Vec3::from_slice)
        })
    }
}

fn le_bytes(v: &[f32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(v.len() * 4);
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

/// Write a sequence to `path` (safetensors; `meta` goes into the header's `__metadata__` too).
pub fn write_sequence(
    path: &Path,
    seq: &Sequence,
    meta: &SequenceMeta,
) -> Result<(), DatasetError> {
    let err = |message: String| DatasetError::Safetensors {
        path: path.display().to_string(),
        message,
    };
    seq.validate().map_err(err)?;
    let bytes: Vec<(&str, Vec<u8>, Vec<usize>)> = seq
        .tensors()
        .into_iter()
        .map(|(n, d, s)| (n, le_bytes(d), s))
        .collect();
    let mut views = Vec::with_capacity(bytes.len());
    for (name, data, shape) in &bytes {
        let view =
            TensorView::new(Dtype::F32, shape.clone(), data).map_err(|e| err(e.to_string()))?;
        views.push((name.to_string(), view));
    }
    // One metadata entry holding a JSON object with sorted keys: safetensors stores the metadata
    // map in hash order, which would make two builds differ byte for byte.
    let header = serde_json::json!({
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "fps": FPS,
        "quaternion_order": QUATERNION_ORDER,
        "source": meta.source,
        "licence": meta.licence,
        "licence_class": meta.licence_class,
        "activity": meta.activity,
        "origin": meta.origin,
    });
    let mut info = HashMap::new();
    info.insert("simucap".to_string(), header.to_string());
    let buf = safetensors::serialize(views, Some(info)).map_err(|e| err(e.to_string()))?;
    std::fs::write(path, buf).map_err(|e| DatasetError::io(path, e))
}

/// Read a sequence written by [`write_sequence`] (any safetensors file with these f32 tensors).
pub fn read_sequence(path: &Path) -> Result<Sequence, DatasetError> {
    let p = path.display().to_string();
    let buf = std::fs::read(path).map_err(|e| DatasetError::io(path, e))?;
    let st = SafeTensors::deserialize(&buf).map_err(|e| DatasetError::Safetensors {
        path: p.clone(),
        message: e.to_string(),
    })?;
    let frames = st
        .tensor("root_pos")
        .map_err(|e| DatasetError::Tensor {
            path: p.clone(),
            name: "root_pos".into(),
            message: e.to_string(),
        })?
        .shape()
        .first()
        .copied()
        .unwrap_or(0);
    let mut seq = Sequence {
        frames,
        ..Sequence::default()
    };
    for (name, _) in TENSORS {
        let terr = |message: String| DatasetError::Tensor {
            path: p.clone(),
            name: name.into(),
            message,
        };
        let view = st.tensor(name).map_err(|e| terr(e.to_string()))?;
        if view.dtype() != Dtype::F32 {
            return Err(terr(format!("dtype {:?}, expected F32", view.dtype())));
        }
        let data: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        if let Some(slot) = seq.tensor_mut(name) {
            *slot = data;
        }
    }
    for (name, _, shape) in seq.tensors() {
        let got = st
            .tensor(name)
            .map(|v| v.shape().to_vec())
            .unwrap_or_default();
        if got != shape {
            return Err(DatasetError::Tensor {
                path: p,
                name: name.into(),
                message: format!("shape {got:?}, expected {shape:?}"),
            });
        }
    }
    seq.validate().map_err(|m| DatasetError::Safetensors {
        path: p,
        message: m,
    })?;
    Ok(seq)
}
