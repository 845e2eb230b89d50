//! simucap's per-frame pipeline (layer 3): `(time, calibrated sensor frame) → PoseFrame`.
//!
//! # Per frame ([`Pipeline::step`])
//!
//! 1. **Input**: the six calibrated segment orientations and world free accelerations
//!    ([`CalibratedFrame`], from `simucap_calibration::Calibration::apply`). A sensor marked not
//!    present, or with a non-finite / zero quaternion or a non-finite acceleration, is replaced by
//!    its last good sample (orientation AND acceleration held, as the training data's dropouts are,
//!    crates/imusim noise model); counted in [`Health::held_sensor_samples`] (and
//!    [`Health::non_finite_guards`] when it was present but not finite). A frame more than 1.5
//!    frame periods after the previous one, or not after it, is counted in [`Health::time_gaps`];
//!    the networks run one step per input frame whatever the gap.
//! 2. **Normalisation** ([`layout::normalise_imu`]), identical to `layout.normalize_imu` of the
//!    training code (checked against its golden vectors to 1e-4), with the manifest's `acc_scale`.
//! 3. **Networks** in the manifest's evaluation order, each fed its named inputs (global names:
//!    `x`, `init_pose`, `init_vel`, and the outputs of earlier nets; index selections are inside
//!    the graphs). Recurrent nets carry their state; a net whose outputs or state are not finite
//!    keeps its previous outputs and is re-initialised ([`Health::non_finite_guards`],
//!    [`Health::net_resets`]).
//! 4. **Decoding**: `pose` (15 × 6D of `R_rootᵀ R_j`, the reduced joints) → rotation matrices by
//!    Gram–Schmidt → global rotations `R_j = R_root · rel_j` with `R_root` the **measured** pelvis
//!    segment orientation (layout.py: "the runtime composes them with the measured root rotation")
//!    → local rotations through the parents. Joints the nets do not predict (ankles, feet, wrists,
//!    hands) get the **identity local rotation**, as TransPose/PIP and our training targets assume
//!    (layout.py, FIELD.md). `jvel` (`R_rootᵀ v_j`) → world `v_j = R_root · jvel_j`. `contact`
//!    (already a probability: the graph applies the sigmoid) clamped to [0, 1].
//! 5. **Translation and physics**, per [`Config`]:
//!    - `kinematic`: no physics; the output pose is the networks'; the root moves TransPose-style
//!      ([`translation`]: foot lock from the contact probabilities blended with the VEN root
//!      velocity), then raised where needed so that no heel or toe is below the floor (y = 0; the
//!      velocity estimate alone drifts vertically).
//!    - `old`: PIP-style nets → [`simucap_physics::PhysicsOptimiser`] (dual PD + contact QP) with
//!      the decoded pose, world joint velocities and contacts; the output is the simulated pose
//!      and root, with the contact forces summed per foot.
//!    - `old_tsn`, `full`: as `old`, then the TSN ([`simucap_nets::TsnRunner`], causal, one frame per step with a key/value cache):
//!      per frame the features of `data.tsn_features` — the physics root velocity
//!      `(p(t) − p(t−1)) · fps` (world, m/s) and the six world accelerations / acc_scale — and its
//!      output, the corrected root velocity, integrated `p(t) = p(t−1) + v / fps` into the output
//!      root's **horizontal** translation (x, z); the height stays the physics' (its contacts and
//!      floor keep it grounded, an integrated vertical velocity drifts without bound). The physics
//!      keeps simulating its own trajectory, which stays the TSN's input. The rotations are the
//!      physics'.
//! 6. Forward kinematics of the final pose gives the joint positions. A non-finite result (never
//!    seen; guarded anyway) holds the previous output and is counted.
//!
//! # Allocation
//!
//! Construction and [`Pipeline::reset`] allocate (models, init graphs). [`Pipeline::step`]
//! allocates nothing in our code; `ort`'s `run_binding` builds a small output map per net run
//! (`simucap_nets::recurrent` docs), and the physics optimiser allocates only on a Clarabel
//! fallback. `tests/alloc.rs` measures the total per step with a counting allocator.
//!
//! # Time
//!
//! Time is an argument ([`InputFrame::time_us`]); the only clock read is `std::time::Instant` for
//! [`StageTimings`] (diagnostics; nothing depends on it), as in the physics crate.
#![forbid(unsafe_code)]

mod board;
pub mod layout;
mod pipeline;
pub mod translation;

use glam::{Quat, Vec3};
use simucap_body::{Body, Pose, NUM_JOINTS, NUM_SENSORS};
use std::path::{Path, PathBuf};

pub use layout::{ModelLayout, INPUT_DIM, POSE_DIM, REDUCED_JOINTS, TSN_FEATURES, VEL_DIM};
pub use pipeline::Pipeline;
pub use simucap_calibration::{CalibratedFrame, CalibrationPose};

/// The four trained configurations (models/training/simucap_train/config.py).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Config {
    /// The full method's networks, no physics, TransPose-style translation.
    Kinematic,
    /// PIP-style networks → physics optimiser (the paper's "old method").
    Old,
    /// `Old` + TSN.
    OldTsn,
    /// SIMU-Cap: GFE, VRN, regions, PRN, CFN, VEN → physics → TSN.
    Full,
}

impl Config {
    /// Every configuration, in the ablation table's order.
    pub const ALL: [Config; 4] = [Config::Kinematic, Config::Old, Config::OldTsn, Config::Full];

    /// The name used by the trainer, the model folders and the command line.
    pub fn name(self) -> &'static str {
        match self {
            Config::Kinematic => "kinematic",
            Config::Old => "old",
            Config::OldTsn => "old_tsn",
            Config::Full => "full",
        }
    }

    /// Whether the physics optimiser runs.
    pub fn has_physics(self) -> bool {
        !matches!(self, Config::Kinematic)
    }

    /// Whether the TSN corrects the trajectory.
    pub fn has_tsn(self) -> bool {
        matches!(self, Config::OldTsn | Config::Full)
    }
}

impl std::fmt::Display for Config {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Config {
    type Err = PipelineError;
    fn from_str(s: &str) -> Result<Config, PipelineError> {
        Config::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| PipelineError::UnknownConfig(s.to_string()))
    }
}

/// How to build a [`Pipeline`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PipelineOptions {
    /// Folder holding `<config>/manifest.json` ([`default_models_dir`]).
    pub models_dir: PathBuf,
    pub config: Config,
    /// Explicit ONNX Runtime library, else `simucap_nets`' search order.
    pub ort_library: Option<PathBuf>,
    /// Intra-op threads per session (default 1: per-frame latency).
    pub threads: usize,
}

impl PipelineOptions {
    /// Options for `config` with the default models folder, library search and one thread.
    pub fn new(config: Config) -> PipelineOptions {
        PipelineOptions {
            models_dir: default_models_dir(),
            config,
            ort_library: None,
            threads: 1,
        }
    }
}

/// The default models folder: `$SIMUCAP_MODELS` when set and non-empty; else `models/` of the
/// repository the binary runs from (`<exe>/../../models`, i.e. `target/<profile>/simucap` →
/// `<repo>/models`) when that folder exists; else `./models`.
pub fn default_models_dir() -> PathBuf {
    if let Some(p) = std::env::var_os("SIMUCAP_MODELS").filter(|v| !v.is_empty()) {
        return PathBuf::from(p);
    }
    if let Ok(exe) = std::env::current_exe() {
        if let Some(repo) = exe.parent().and_then(Path::parent).and_then(Path::parent) {
            let m = repo.join("models");
            if m.is_dir() {
                return m;
            }
        }
    }
    PathBuf::from("models")
}

/// The calibration pose standing on the floor (root at `body.offsets[0]`, feet at y = 0): the
/// `initial` pose for [`Pipeline::reset`] after a T-pose or N-pose calibration.
pub fn standing_pose(body: &Body, pose: CalibrationPose) -> Pose {
    let mut p = pose.pose();
    p.root = body.offsets[0];
    p
}

/// One input frame: calibrated bone orientations + accelerations and which sensors are present.
#[derive(Clone, Copy, Debug)]
pub struct InputFrame {
    /// Host or device time, µs (only differences matter: gap detection).
    pub time_us: u64,
    pub frame: CalibratedFrame,
    /// `false` where the sensor's sample is missing this frame ([`simucap_body::Sensor`] order).
    pub present: [bool; NUM_SENSORS],
}

impl InputFrame {
    /// A frame with every sensor present.
    pub fn all_present(time_us: u64, frame: CalibratedFrame) -> InputFrame {
        InputFrame {
            time_us,
            frame,
            present: [true; NUM_SENSORS],
        }
    }
}

/// Wall time of each stage of the last step, ns (diagnostics, `std::time::Instant`).
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimings {
    /// Input holding + normalisation.
    pub normalise_ns: u64,
    /// Every network of the frame (and the decoding of their outputs).
    pub nets_ns: u64,
    /// The physics optimiser step (0 without physics).
    pub physics_ns: u64,
    /// The TSN step (0 without a TSN).
    pub tsn_ns: u64,
    /// The whole step (also translation and forward kinematics).
    pub total_ns: u64,
}

/// Counters since the last [`Pipeline::reset`] (MuJoCo-style: counted, never propagated).
#[derive(Clone, Copy, Debug, Default)]
pub struct Health {
    /// Frames stepped.
    pub frames: u64,
    /// Sensor samples replaced by the sensor's last good sample (missing or not finite).
    pub held_sensor_samples: u64,
    /// Sensors held in the last frame.
    pub sensors_missing_now: u8,
    /// Frames that came more than 1.5 periods after (or not after) the previous one.
    pub time_gaps: u64,
    /// Physics frames that fell back to the kinematic pose (`StepStatus::Kinematic`).
    pub physics_fallbacks: u64,
    /// Non-finite values replaced (inputs, network outputs, decoded values, TSN output, final
    /// pose).
    pub non_finite_guards: u64,
    /// Recurrent nets re-initialised because their state or outputs were not finite, and init
    /// graphs that failed at a reset (the net then starts from zeros).
    pub net_resets: u64,
}

/// The pipeline's output for one frame.
#[derive(Clone, Debug)]
pub struct PoseFrame {
    pub time_us: u64,
    /// Final local rotations (joint → parent; root global), [`simucap_body::Joint`] order.
    pub local: [Quat; NUM_JOINTS],
    /// Global joint positions, metres, y-up.
    pub joints: [Vec3; NUM_JOINTS],
    /// Root translation (global).
    pub root: Vec3,
    /// The root before the TSN: the physics optimiser's (`old`, `old_tsn`, `full`) or the
    /// foot-locked kinematic one (`kinematic`); equal to `root` without a TSN. The TSN's input
    /// trajectory (its velocity is `(physics_root(t) − physics_root(t−1)) · fps`).
    pub physics_root: Vec3,
    /// The networks' (pre-physics) pose, for the viewer's ghost.
    pub kinematic_local: [Quat; NUM_JOINTS],
    /// Foot contact probabilities `[left, right]`.
    pub contact: [f32; 2],
    /// Physics contact forces per foot (N, world, on the body); zero without physics.
    pub contact_force: [Vec3; 2],
    pub timings: StageTimings,
    pub health: Health,
}

/// Why a pipeline could not be built or a frame could not be run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// Finding ONNX Runtime, reading the manifest or loading / checking a model file failed (the
    /// message names the file and what was expected).
    #[error(transparent)]
    Models(#[from] simucap_nets::NetsError),
    /// The configuration's manifest does not exist.
    #[error("no models for configuration {config}: {path} does not exist; train them (`cd models/training && python -m simucap_train --data DATA --out ../../models --config {config}`) or point --models / SIMUCAP_MODELS at a folder holding {config}/manifest.json")]
    ModelsMissing { path: PathBuf, config: &'static str },
    /// The manifest's layout or wiring is not what this runtime implements.
    #[error("manifest {path}: {message}")]
    Layout { path: PathBuf, message: String },
    /// The physics optimiser could not be built.
    #[error("physics optimiser: {0}")]
    Physics(simucap_physics::PhysicsError),
    /// ONNX Runtime failed while running a net.
    #[error("running net {net}: {source}")]
    Inference {
        net: String,
        source: simucap_nets::NetsError,
    },
    /// A configuration name that is none of [`Config::ALL`].
    #[error("unknown configuration {0:?}; one of kinematic, old, old_tsn, full")]
    UnknownConfig(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_names_round_trip() {
        for c in Config::ALL {
            assert_eq!(c.name().parse::<Config>().ok(), Some(c));
            assert_eq!(c.to_string(), c.name());
        }
        assert!("fast".parse::<Config>().is_err());
        assert!(!Config::Kinematic.has_physics() && !Config::Kinematic.has_tsn());
        assert!(Config::Old.has_physics() && !Config::Old.has_tsn());
        assert!(Config::OldTsn.has_tsn() && Config::Full.has_tsn() && Config::Full.has_physics());
    }

    #[test]
    fn standing_pose_puts_the_feet_on_the_floor() {
        let body = Body::default();
        let p = standing_pose(&body, CalibrationPose::NPose);
        let g = simucap_body::forward_kinematics(&body, &p);
        let foot = g.positions[simucap_body::Joint::LAnkle.index()].y;
        assert!((foot - body.ankle_height()).abs() < 1e-3, "{foot}");
    }
}
