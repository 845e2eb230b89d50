//! simucap's offline evaluation (layer 4): the real per-frame pipeline over test sequences, scored
//! with the field's metrics, per sequence and pooled, reported as a table, JSON, Markdown and PNG
//! plots. `simucap eval` is the command line for it.
//!
//! ```text
//! source::load_data(dir, opts)         => sequences: the test split of ../shared/data (built in memory
//!                                         exactly as `simucap dataset build`) or of a built dataset folder
//! source::load_motion_files(paths)     => sequences from any motion files (BVH, CMU-Li, DeepMimic)
//! runner::evaluate(opts, sequences)    => ConfigResult   (one Pipeline per worker thread)
//! score::score(sequence, prediction)   => Scores         (every metric's accumulator)
//! metrics::*                           pure metric functions (no IO)
//! report::Report                       table_text / markdown / json / write(dir) with plots
//! ```
//!
//! # Metrics (definitions; implemented in [`metrics`], tested against analytic cases there)
//!
//! Positions are global joint positions in metres (y-up); rotations are global joint rotations
//! (joint frame → world). Every number pools all (frame, joint) samples of all sequences — a long
//! sequence weighs more than a short one; averages of averages are never taken.
//!
//! | metric | unit | definition |
//! |---|---|---|
//! | MPJPE | mm | mean over frames and all 24 joints of `‖p̂_j − p_j‖`, global, no alignment (translation drift and heading error count) |
//! | PA-MPJPE | mm | the same after aligning each predicted frame to the truth with the best similarity transform (rotation, translation, uniform scale; no reflection; Umeyama / Horn) |
//! | jitter | 10² m/s³ | mean over joints and frames of `‖p(t+3) − 3p(t+2) + 3p(t+1) − p(t)‖ · fps³` of the predicted global positions, / 100 (TransPose); the truth's own jitter is reported beside it |
//! | SIP error | ° | mean angle `2·atan2(‖v‖, |w|)` of `q̂⁻¹ q` between predicted and true global rotations of the upper legs and upper arms (joints 1, 2, 16, 17), both made relative to the root (TransPose / PIP) |
//! | angular error | ° | the same over all 24 joints; the joints no sensor constrains (root, ankles, feet, wrists, hands) are set equal in prediction and truth — they take their nearest scored ancestor's rotation, the root identity — as TransPose's evaluator does by setting their local rotations to identity |
//! | root-aligned joint position error | cm | TransPose's positional error: both poses' root-relative, masked rotations through forward kinematics on the subject's skeleton, root at the origin; mean over frames and 24 joints of the position error |
//! | translation drift | % of distance | `‖(r̂_T − r̂_0) − (r_T − r_0)‖` over a sequence divided by the true root's path length `Σ‖r_{t+1} − r_t‖`; sequences that travel less than 1 m are not scored; pooled as Σ error / Σ distance |
//! | foot skating | cm per contact frame | horizontal (x–z) displacement of the predicted foot joint (`L_foot`, `R_foot`) between frames `t−1` and `t` when the truth labels that foot in contact at both; mean over such (foot, frame) samples |
//! | floor penetration | fraction, cm | with the floor at the 2nd percentile of the true lower foot-joint height (the contact labels' rule): the share of (foot, frame) samples whose predicted foot joint lies below it, and their mean depth |
//!
//! Also reported: the share of (foot, frame) samples whose predicted contact (probability > 0.5)
//! matches the truth's label.
//!
//! # Protocol
//!
//! Sensors are synthesised already calibrated (see [`sequence`]); each sequence starts with
//! `Pipeline::reset_with` from its first ground-truth pose and velocity sites — what the init nets
//! were trained on (see [`runner`] for why not a T-pose) — runs causally frame by frame, and is
//! scored on every frame it produced. Evaluation throughput (frames/s over all workers, pipeline
//! construction included) and the mean single-thread step time are reported with the table.
#![forbid(unsafe_code)]

pub mod metrics;
pub mod plot;
pub mod report;
pub mod runner;
pub mod score;
pub mod sequence;
pub mod source;

pub use report::{Report, Skipped, DEFINITIONS};
pub use runner::{evaluate, run_sequence, ConfigResult, RunOptions, SequenceResult};
pub use score::{score, Metrics, Prediction, Scores};
pub use sequence::{EvalSequence, Imu, SensorFrame};
pub use source::{load_data, load_motion_files, DataDescription, LoadOptions, Loaded};

/// Errors of the evaluation.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Dataset(#[from] simucap_dataset::DatasetError),
    #[error("{0}")]
    Data(String),
    #[error("sequence `{0}`: {1}")]
    Sequence(String, String),
    #[error("configuration `{config}`: {message}")]
    Pipeline { config: String, message: String },
    #[error("plot {0}")]
    Plot(String),
}
