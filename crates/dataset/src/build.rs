//! Building the dataset: (clip source, options) => sequence files + `index.json`.
//!
//! Per clip (in parallel with rayon): load the motion retargeted onto a body of the subject's
//! height at 60 Hz ([`ClipSource::load`]) => [`sequence_from_poses`]: forward kinematics (joint
//! positions), central-difference joint velocities, clean IMU readings (`simucap_imusim::synthesize`,
//! TransPose's second difference), noisy readings (`NoiseModel::default()`, seeded per clip from the
//! base seed and the clip's path), foot contacts (`contact_labels`) => one safetensors file. Clips
//! that fail to load are reported, not fatal.
use crate::format::{
    licence_class, write_sequence, Index, Sequence, SequenceMeta, FPS, INDEX_FILE,
};
use crate::split::{fnv1a64, split_for};
use crate::DatasetError;
use rayon::prelude::*;
use simucap_body::{forward_kinematics, Body, Pose, NUM_JOINTS, NUM_SENSORS};
use simucap_imusim::{contact_labels, synthesize, NoiseModel};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The clips of the shared data folder (`simucap_motion::catalog`, duplicates left out) as the
/// dataset lists them: each entry (its origin `motion/<set>/...` decides the split, its licence is
/// marked non-commercial where the catalog says so) and its motion file. `simucap dataset build` and
/// the evaluation both take their clips from here, so that the evaluation's test split is the
/// dataset's.
pub fn shared_data_clips(data: &Path) -> Vec<(ClipEntry, PathBuf)> {
    let mut out = Vec::new();
    for e in simucap_motion::catalog(data) {
        if e.duplicate_of.is_some() {
            continue; // the same motion in other units (subject 131 `scaled_*`)
        }
        let (name, nc) = match e.licence {
            simucap_motion::Licence::Permissive(n) => (n, false),
            simucap_motion::Licence::NonCommercial(n) => (n, true),
        };
        let mut licence = name.to_string();
        if nc && licence_class(&licence) != "non-commercial" {
            licence.push_str(" [non-commercial]");
        }
        let rel = e
            .path
            .strip_prefix(data)
            .unwrap_or(&e.path)
            .to_string_lossy()
            .replace('\\', "/");
        let origin = if rel.starts_with("motion/") {
            rel
        } else {
            format!("motion/{}/{rel}", e.source.folder())
        };
        let entry = ClipEntry {
            origin,
            source: e.source.folder().to_string(),
            licence,
            activity: e.activity.clone(),
            subject_height: e.subject_height.unwrap_or(0.0),
        };
        out.push((entry, e.path.clone()));
    }
    out
}

/// Import a motion file and retarget it onto a body of the subject's height (stated, else
/// estimated from the source skeleton, else 1.75 m; kept in a plausible adult range, 1.45–2.05 m;
/// mass 23 kg/m² × height²) at [`FPS`]: how every shared-data clip becomes a sequence.
pub fn import_retargeted(
    path: &Path,
    stated_height: Option<f32>,
) -> Result<(Body, Vec<Pose>), String> {
    let src = simucap_motion::import(path).map_err(|e| e.to_string())?;
    let height = stated_height
        .filter(|h| *h > 0.0)
        .or_else(|| src.subject_height())
        .filter(|h| h.is_finite())
        .unwrap_or(1.75)
        .clamp(1.45, 2.05);
    let body = Body::new(height, 23.0 * height * height);
    let clip = simucap_motion::retarget(&src, &body, FPS).map_err(|e| e.to_string())?;
    Ok((body, clip.poses))
}

/// A clip the source can load.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipEntry {
    /// Path relative to the data folder (decides the split), or a generator description.
    pub origin: String,
    pub source: String,
    pub licence: String,
    pub activity: String,
    /// Subject standing height, metres.
    pub subject_height: f32,
}

/// Where the motion comes from.
pub trait ClipSource: Sync {
    /// Every clip on offer.
    fn entries(&self) -> Vec<ClipEntry>;
    /// The clip's motion at [`FPS`] on the body it was retargeted to.
    fn load(&self, entry: &ClipEntry) -> Result<(Body, Vec<Pose>), String>;
}

/// Which licences to include.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LicenceFilter {
    /// Everything (non-commercial data stays marked in the index).
    Any,
    /// Only data whose licence allows commercial use (drops Bandai Namco's CC BY-NC).
    Permissive,
}

/// Build settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildOptions {
    pub licence: LicenceFilter,
    /// Base seed of the IMU noise (per clip: base ^ FNV-1a(origin)).
    pub noise_seed: u64,
    /// Clips shorter than this many frames are skipped (reported as failures).
    pub min_frames: usize,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            licence: LicenceFilter::Any,
            noise_seed: 0,
            min_frames: 16,
        }
    }
}

/// A clip that could not be converted.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    pub origin: String,
    pub error: String,
}

/// What a build did.
#[derive(Clone, Debug)]
pub struct BuildReport {
    pub index: Index,
    pub failures: Vec<Failure>,
    /// Clips left out by the licence filter.
    pub excluded_by_licence: usize,
    /// Wall-clock seconds of the build.
    pub seconds: f64,
}

/// Training tensors for `poses` (at [`FPS`]) on `body`; `noise_seed` seeds the noisy IMU copy.
pub fn sequence_from_poses(body: &Body, poses: &[Pose], noise_seed: u64) -> Sequence {
    let t = poses.len();
    let mut seq = Sequence {
        frames: t,
        ..Sequence::default()
    };
    let globals: Vec<_> = poses.iter().map(|p| forward_kinematics(body, p)).collect();
    seq.local_rot.reserve(t * NUM_JOINTS * 4);
    for p in poses {
        for q in &p.local {
            seq.local_rot.extend_from_slice(&q.to_array()); // glam: [x, y, z, w]
        }
        seq.root_pos.extend_from_slice(&p.root.to_array());
    }
    for g in &globals {
        for p in &g.positions {
            seq.joint_pos.extend_from_slice(&p.to_array());
        }
    }
    // Joint velocities: central difference, one-sided at the ends, m/s.
    for i in 0..t {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(t.saturating_sub(1)));
        let span = (b - a) as f32 / FPS;
        for j in 0..NUM_JOINTS {
            let v = if span > 0.0 {
                (globals[b].positions[j] - globals[a].positions[j]) / span
            } else {
                glam::Vec3::ZERO
            };
            seq.joint_vel.extend_from_slice(&v.to_array());
        }
    }
    let clean = synthesize(body, poses, FPS);
    let noisy = NoiseModel::default().apply(&clean, FPS, noise_seed);
    for f in &clean {
        for s in 0..NUM_SENSORS {
            seq.imu_ori.extend_from_slice(&f.ori[s].to_array());
            seq.imu_acc.extend_from_slice(&f.free_acc[s].to_array());
        }
    }
    for f in &noisy {
        for s in 0..NUM_SENSORS {
            seq.imu_ori_noisy.extend_from_slice(&f.ori[s].to_array());
            seq.imu_acc_noisy
                .extend_from_slice(&f.free_acc[s].to_array());
            seq.imu_valid_noisy.push(if f.valid[s] { 1.0 } else { 0.0 });
        }
    }
    for c in contact_labels(body, poses, FPS) {
        seq.contact.push(if c[0] { 1.0 } else { 0.0 });
        seq.contact.push(if c[1] { 1.0 } else { 0.0 });
    }
    for o in &body.offsets {
        seq.offsets.extend_from_slice(&o.to_array());
    }
    seq
}

/// File name for a clip: its origin with separators replaced, extensions dropped.
fn file_name(origin: &str) -> String {
    let o = origin.strip_prefix("motion/").unwrap_or(origin);
    let mut stem = o.to_string();
    for ext in [".gz", ".bvh", ".txt", ".json", ".csv"] {
        if let Some(s) = stem.strip_suffix(ext) {
            stem = s.to_string();
        }
    }
    let clean: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("seq/{clean}.safetensors")
}

/// Build the dataset into `out` (created if needed). `progress` is called once per clip finished
/// (from worker threads).
pub fn build(
    source: &dyn ClipSource,
    out: &Path,
    opts: &BuildOptions,
    progress: &(dyn Fn(&ClipEntry) + Sync),
) -> Result<BuildReport, DatasetError> {
    let start = Instant::now();
    let seq_dir = out.join("seq");
    std::fs::create_dir_all(&seq_dir).map_err(|e| DatasetError::io(&seq_dir, e))?;
    let all = source.entries();
    let total = all.len();
    let entries: Vec<ClipEntry> = all
        .into_iter()
        .filter(|e| opts.licence == LicenceFilter::Any || licence_class(&e.licence) == "permissive")
        .collect();
    let excluded_by_licence = total - entries.len();
    let results: Vec<Result<SequenceMeta, Failure>> = entries
        .par_iter()
        .map(|entry| {
            let r = convert(source, entry, out, opts);
            progress(entry);
            r
        })
        .collect();
    let mut build = BTreeMap::new();
    build.insert(
        "tool".into(),
        format!("simucap-dataset {}", env!("CARGO_PKG_VERSION")),
    );
    build.insert(
        "licence_filter".into(),
        format!("{:?}", opts.licence).to_lowercase(),
    );
    build.insert("noise_seed".into(), opts.noise_seed.to_string());
    build.insert(
        "noise_model".into(),
        "simucap_imusim::NoiseModel::default()".into(),
    );
    let mut index = Index::new(build);
    let mut failures = Vec::new();
    for r in results {
        match r {
            Ok(m) => index.sequences.push(m),
            Err(f) => failures.push(f),
        }
    }
    index.sequences.sort_by(|a, b| a.file.cmp(&b.file));
    // Two origins could map to one file name; refuse rather than silently overwrite.
    for w in index.sequences.windows(2) {
        if w[0].file == w[1].file {
            return Err(DatasetError::Sequence(
                w[0].file.clone(),
                format!("written twice (from {} and {})", w[0].origin, w[1].origin),
            ));
        }
    }
    index.write(out)?;
    let _ = INDEX_FILE;
    Ok(BuildReport {
        index,
        failures,
        excluded_by_licence,
        seconds: start.elapsed().as_secs_f64(),
    })
}

fn convert(
    source: &dyn ClipSource,
    entry: &ClipEntry,
    out: &Path,
    opts: &BuildOptions,
) -> Result<SequenceMeta, Failure> {
    let fail = |error: String| Failure {
        origin: entry.origin.clone(),
        error,
    };
    let (body, poses) = source.load(entry).map_err(fail)?;
    if poses.len() < opts.min_frames {
        return Err(fail(format!(
            "only {} frames (minimum {})",
            poses.len(),
            opts.min_frames
        )));
    }
    let noise_seed = opts.noise_seed ^ fnv1a64(entry.origin.as_bytes());
    let seq = sequence_from_poses(&body, &poses, noise_seed);
    let file = file_name(&entry.origin);
    let meta = SequenceMeta {
        file: file.clone(),
        split: split_for(&entry.origin),
        source: entry.source.clone(),
        licence: entry.licence.clone(),
        licence_class: licence_class(&entry.licence).to_string(),
        activity: entry.activity.clone(),
        subject_height: body.height,
        frames: seq.frames,
        origin: entry.origin.clone(),
        noise_seed,
    };
    write_sequence(&out.join(&file), &seq, &meta).map_err(|e| fail(e.to_string()))?;
    Ok(meta)
}
