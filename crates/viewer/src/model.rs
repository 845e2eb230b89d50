//! The viewer's own display model: what the host sends it, independent of the pipeline crate (so
//! the viewer builds and tests alone; the host converts its pose frames into [`ViewFrame`]s).

use std::sync::{Arc, Mutex};

use glam::{Quat, Vec3};
use simucap_body::{forward_kinematics, Body, Pose, NUM_JOINTS};
use simucap_calibration::{Calibration, SensorFrame};

/// Per-stage latency of one pipeline frame, nanoseconds (the pipeline's stage names).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StageTimings {
    pub normalise_ns: u64,
    pub nets_ns: u64,
    pub physics_ns: u64,
    pub tsn_ns: u64,
    /// Whole `step`, including what the stages above do not cover.
    pub total_ns: u64,
}

impl StageTimings {
    /// Number of stages in [`StageTimings::stages`].
    pub const COUNT: usize = 5;

    /// `(name, ns)` per stage, in pipeline order, `total` last.
    pub fn stages(&self) -> [(&'static str, u64); Self::COUNT] {
        [
            ("normalise", self.normalise_ns),
            ("nets", self.nets_ns),
            ("physics", self.physics_ns),
            ("tsn", self.tsn_ns),
            ("total", self.total_ns),
        ]
    }
}

/// Numerical-health counters of the pipeline (cumulative since the take started, except
/// `sensors_missing_now`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Health {
    pub frames: u64,
    pub held_sensor_samples: u64,
    pub sensors_missing_now: u8,
    pub time_gaps: u64,
    pub physics_fallbacks: u64,
    pub non_finite_guards: u64,
}

impl Health {
    /// `(label, value)` rows for the health panel.
    pub fn rows(&self) -> [(&'static str, u64); 6] {
        [
            ("frames", self.frames),
            ("held sensor samples", self.held_sensor_samples),
            ("sensors missing now", u64::from(self.sensors_missing_now)),
            ("time gaps", self.time_gaps),
            ("physics fallbacks", self.physics_fallbacks),
            ("non-finite guards", self.non_finite_guards),
        ]
    }
}

/// One pose to display. Joint arrays are in `simucap_body::Joint` order; positions are global,
/// metres, y-up.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewFrame {
    /// Host time of the frame, µs.
    pub time_us: u64,
    /// Local joint rotations (joint → parent; the root's is global).
    pub local: [Quat; NUM_JOINTS],
    /// Root translation (global).
    pub root: Vec3,
    /// Global joint positions (what is drawn).
    pub joints: [Vec3; NUM_JOINTS],
    /// Global joint positions of the kinematic (pre-physics) pose, drawn as a ghost if present.
    pub ghost_joints: Option<[Vec3; NUM_JOINTS]>,
    /// Foot contact probabilities `[left, right]`, 0..1.
    pub contact: [f32; 2],
    /// Pipeline stage timings of this frame.
    pub timings: StageTimings,
    /// Pipeline health counters at this frame.
    pub health: Health,
}

impl ViewFrame {
    /// A frame from local rotations and the root position; joint positions by `simucap_body`'s
    /// forward kinematics. Contacts, timings and health start at zero, no ghost.
    pub fn from_pose(body: &Body, time_us: u64, pose: &Pose) -> ViewFrame {
        ViewFrame {
            time_us,
            local: pose.local,
            root: pose.root,
            joints: forward_kinematics(body, pose).positions,
            ghost_joints: None,
            contact: [0.0; 2],
            timings: StageTimings::default(),
            health: Health::default(),
        }
    }

    /// Adds the kinematic (pre-physics) pose as a ghost: its local rotations with this frame's
    /// root (the networks' pose before the physics optimiser moves it).
    pub fn with_ghost(mut self, body: &Body, kinematic_local: &[Quat; NUM_JOINTS]) -> ViewFrame {
        let pose = Pose {
            local: *kinematic_local,
            root: self.root,
        };
        self.ghost_joints = Some(forward_kinematics(body, &pose).positions);
        self
    }
}

/// One sensor's link status, as the host measures it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorStatus {
    /// Body site (e.g. `simucap_body::Sensor::name()`).
    pub site: String,
    /// Measured sample rate, Hz.
    pub rate_hz: f32,
    /// Packet loss, 0..1.
    pub loss: f32,
    /// Battery level, 0..1, if the device reports it.
    pub battery: Option<f32>,
    /// Last error the host saw for this sensor (CRC, gap, ...).
    pub last_error: Option<String>,
}

/// An open recording (the host's; the viewer only shows it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordingStatus {
    pub path: String,
    /// Frames written so far.
    pub frames: u64,
}

/// Everything about the host the panels show, other than per-frame data.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HostStatus {
    /// Per-sensor status, `simucap_body::Sensor` order.
    pub sensors: Vec<SensorStatus>,
    /// Pipeline configuration name (`kinematic`, `old`, `old_tsn`, `full`).
    pub config: String,
    /// Further configuration lines for the panel (`(key, value)`: models dir, source, rate, ...).
    pub details: Vec<(String, String)>,
    /// The recording in progress, if any.
    pub recording: Option<RecordingStatus>,
    /// A message for the status bar (e.g. the host's last error).
    pub message: Option<String>,
    /// The calibration the host applies now (from a file, its automatic one once done, or the
    /// last one the UI sent); `None` while it has none. The calibration panel follows it.
    pub calibration: Option<Calibration>,
}

/// Host status shared between the host (writer) and the viewer (reader).
///
/// The viewer only ever `try_lock`s it: if the host holds the lock, the viewer shows the copy it
/// read last, so the UI never waits on the host.
#[derive(Clone, Debug, Default)]
pub struct SharedStatus(Arc<Mutex<HostStatus>>);

impl SharedStatus {
    pub fn new(status: HostStatus) -> SharedStatus {
        SharedStatus(Arc::new(Mutex::new(status)))
    }

    /// Host side: change the status (waits for the lock; the viewer holds it only to clone).
    pub fn update(&self, f: impl FnOnce(&mut HostStatus)) {
        let mut guard = match self.0.lock() {
            Ok(g) => g,
            Err(poisoned) => poisoned.into_inner(),
        };
        f(&mut guard);
    }

    /// Viewer side: a copy of the status, or `None` if the lock is busy right now.
    pub fn try_snapshot(&self) -> Option<HostStatus> {
        match self.0.try_lock() {
            Ok(g) => Some(g.clone()),
            Err(std::sync::TryLockError::Poisoned(p)) => Some(p.into_inner().clone()),
            Err(std::sync::TryLockError::WouldBlock) => None,
        }
    }
}

/// What the viewer asks of the host (sent over a `std::sync::mpsc` channel; sending never blocks).
#[derive(Clone, Debug, PartialEq)]
#[allow(
    clippy::large_enum_variant,
    reason = "a few commands per take, moved once through a channel; the calibration is plain data"
)]
pub enum ViewerCommand {
    /// Start a recording (the host picks the path and reports it in [`HostStatus::recording`]).
    StartRecording,
    /// Stop the recording in progress.
    StopRecording,
    /// Use this calibration from now on (after a calibration or a heading reset in the UI).
    SetCalibration(Calibration),
}

/// One raw (uncalibrated) sensor frame for the calibration workflow, with its host time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawFrame {
    /// Host time, µs.
    pub time_us: u64,
    pub frame: SensorFrame,
}
