//! Motion-capture importers, retargeting onto simucap's skeleton, and resampling.
//!
//! - [`import`]: BVH (any channel order; CMU 31-joint, Bandai 22-joint, SparsePoser 23-joint,
//!   Daz-style 43-joint salsa and the 100-joint iClone rigs), the CMU-Li exponential-map CSV with
//!   its 38-joint skeleton, DeepMimic JSON; gzip read transparently (magic bytes `1f 8b`). Every
//!   clip comes out in our units and axes (metres, y-up, facing +z, left = +x).
//! - [`retarget`]: onto a [`simucap_body::Body`], resampled to any rate (see `retarget.rs`).
//! - [`catalog`]: every motion clip of the shared data with its set, licence and activity.
pub mod bvh;
mod catalog;
mod error;
mod formats;
mod maps;
pub mod proportions;
pub mod read;
mod retarget;
pub mod source;

pub use catalog::{catalog, CatalogEntry, Licence, Source, Split};
pub use error::ImportError;
pub use formats::{import, import_bvh_text, parse_cmu_li, parse_deepmimic};
pub use maps::CMU_UNIT;
pub use retarget::{
    direction_errors, resample, retarget, retarget_frames, Clip, ClipMeta, DirectionErrors,
    MAX_TRIM,
};
pub use source::{Format, SkeletonKind, SourceClip, SourceSkeleton};

/// The shared data folder: `$SIMUCAP_DATA`, else `../shared/data` relative to the workspace root.
pub fn default_data_dir() -> std::path::PathBuf {
    if let Some(d) = std::env::var_os("SIMUCAP_DATA") {
        return d.into();
    }
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
}
