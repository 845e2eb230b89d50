//! simucap's training dataset: one safetensors file per sequence plus an `index.json`
//! (the format is specified in `crates/dataset/FORMAT.md`; Rust and Python read the same files).
//!
//! ```text
//! sequence_from_poses(body, poses, meta, noise)  => Sequence   FK, velocities, IMU (clean + noisy), contacts
//! write_sequence / read_sequence                 <=> DIR/<file>.safetensors
//! Index::write / Index::read                     <=> DIR/index.json
//! build(source, out, options, progress)          => BuildReport  (rayon over clips)
//! split_for(source, rel_path)                    => Split        deterministic train / validation / test
//! Stats::from_index(index)                       => minutes and frames per source, split, activity
//! write_physics / read_physics, PhysicsIndex    <=> DIR/physics/…  physics trajectories (FORMAT.md §7)
//! ```
//!
//! The crate does not import motion itself: [`ClipSource`] is the seam (the CLI implements it with
//! `simucap-motion`; tests implement it with the built-in performer), so the dataset code is
//! tested without `../shared/data`.
#![forbid(unsafe_code)]

mod build;
mod format;
mod performer_source;
mod physics;
mod split;
mod stats;

pub use build::{
    build, import_retargeted, sequence_from_poses, shared_data_clips, BuildOptions, BuildReport,
    ClipEntry, ClipSource, Failure, LicenceFilter,
};
pub use format::{
    licence_class, read_sequence, write_sequence, Index, Sequence, SequenceMeta, FORMAT_NAME,
    FORMAT_VERSION, FPS, INDEX_FILE, QUATERNION_ORDER, TENSORS,
};
pub use performer_source::PerformerSource;
pub use physics::{
    read_physics, write_physics, Perturbation, PhysicsEntry, PhysicsIndex, PhysicsTrajectory,
    PHYSICS_DIR, PHYSICS_FORMAT_NAME, PHYSICS_FORMAT_VERSION, PHYSICS_TENSORS,
};
pub use split::{fnv1a64, split_for, Split};
pub use stats::{Stats, Tally};

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: invalid index.json: {source}")]
    Json {
        path: String,
        source: serde_json::Error,
    },
    #[error("{path}: invalid safetensors file: {message}")]
    Safetensors { path: String, message: String },
    #[error("{path}: tensor `{name}`: {message}")]
    Tensor {
        path: String,
        name: String,
        message: String,
    },
    #[error("{path}: unsupported dataset format `{format}` version {version} (this build reads `{}` version {})", FORMAT_NAME, FORMAT_VERSION)]
    Version {
        path: String,
        format: String,
        version: u32,
    },
    #[error("{path}: unsupported physics format `{format}` version {version} (this build reads `{}` version {})", PHYSICS_FORMAT_NAME, PHYSICS_FORMAT_VERSION)]
    PhysicsVersion {
        path: String,
        format: String,
        version: u32,
    },
    #[error("sequence `{0}`: {1}")]
    Sequence(String, String),
}

impl DatasetError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        DatasetError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
