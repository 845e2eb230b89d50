//! simucap's viewer (layer 4; the only library crate with UI dependencies): a live or replay
//! window with a 3D skeleton, sensor / latency / health / configuration panels, the calibration
//! workflow, record / stop, and a replay timeline.
//!
//! # Why it is built this way
//!
//! - **eframe with glow, scene drawn with egui painter shapes.** The 3D view projects the joints
//!   with a pinhole camera ([`camera`]) and paints bones, joints, floor grid, trail and contact
//!   rings as 2D shapes back to front ([`scene`]). Two dozen bones need no GPU mesh pipeline,
//!   and plain shapes appear in egui_kittest snapshots, which glow paint callbacks do not.
//! - **The UI never blocks the capture.** Pose frames reach the viewer through a
//!   [`DisplayQueue`]: bounded, drop-oldest, newest wins. Recording is the host's job on its own
//!   lossless path; the viewer only sends [`ViewerCommand`]s (over `std::sync::mpsc`, which never
//!   blocks the sender) and shows the host's [`HostStatus`], which it reads with `try_lock`.
//! - **Own display types.** [`ViewFrame`] mirrors the pipeline's pose frame (timings, health,
//!   contacts, the kinematic ghost) so this crate does not depend on the pipeline; the host
//!   converts (see [`ViewFrame::from_pose`] and [`ViewFrame::with_ghost`]).
//! - **Calibration maths is `simucap_calibration`'s.** The panel only sequences countdown,
//!   collection and the call ([`calib`]); the stillness feedback is
//!   `simucap_calibration::assess_stillness` over the last second of raw frames.
//!
//! # Using it from a host (the CLI)
//!
//! ```no_run
//! use std::sync::mpsc;
//! use simucap_body::{Body, Pose};
//! use simucap_viewer::{
//!     run_native, CalibrationFeed, DisplayQueue, HostStatus, SharedStatus, ViewFrame, ViewerApp,
//!     ViewerCommand, ViewerSource, WorkflowSettings,
//! };
//!
//! let body = Body::new(1.75, 70.0);
//! let (frames_tx, frames_rx) = DisplayQueue::bounded::<ViewFrame>(8);
//! let (raw_tx, raw_rx) = DisplayQueue::bounded(1024);
//! let (commands_tx, commands_rx) = mpsc::channel::<ViewerCommand>();
//! let status = SharedStatus::new(HostStatus { config: "full".into(), ..HostStatus::default() });
//!
//! // The capture thread: pipeline step -> ViewFrame -> push (never waits for the UI).
//! let host_status = status.clone();
//! let host_body = body.clone();
//! std::thread::spawn(move || {
//!     let mut t_us = 0u64;
//!     loop {
//!         // ... read sensors, push raw frames for calibration:
//!         // raw_tx.push(simucap_viewer::RawFrame { time_us: t_us, frame: sensor_frame });
//!         // ... run the pipeline, then:
//!         let pose = Pose::rest(host_body.offsets[0]);
//!         let frame = ViewFrame::from_pose(&host_body, t_us, &pose);
//!         // frame = frame.with_ghost(&host_body, &pose_frame.kinematic_local);
//!         frames_tx.push(frame);
//!         while let Ok(cmd) = commands_rx.try_recv() {
//!             match cmd {
//!                 ViewerCommand::StartRecording => { /* open a recording; report it: */
//!                     host_status.update(|s| s.recording = Some(Default::default()));
//!                 }
//!                 ViewerCommand::StopRecording => host_status.update(|s| s.recording = None),
//!                 ViewerCommand::SetCalibration(_c) => { /* use it for the next frames */ }
//!             }
//!         }
//!         if !frames_tx.is_connected() { break } // window closed
//!         # let _ = &raw_tx;
//!         t_us += 16_667;
//!         std::thread::sleep(std::time::Duration::from_micros(16_667));
//!     }
//! });
//!
//! let app = ViewerApp::new(ViewerSource::Live {
//!     frames: frames_rx,
//!     commands: commands_tx,
//!     status,
//!     calibration: Some(CalibrationFeed {
//!         raw: raw_rx,
//!         body,
//!         settings: WorkflowSettings::default(),
//!         current: None,
//!     }),
//! });
//! if simucap_viewer::display_available() {
//!     run_native(app, "simucap live")?;
//! }
//! # Ok::<(), simucap_viewer::ViewerError>(())
//! ```
//!
//! A replay is `ViewerSource::Replay { frames: Vec<ViewFrame>, status: HostStatus }`: the
//! timeline plays, pauses (space), steps, scrubs and changes speed over the frames' `time_us`.
#![forbid(unsafe_code)]

mod app;
pub mod calib;
pub mod camera;
mod model;
pub mod playback;
mod queue;
pub mod scene;
mod stats;

pub use app::{CalibrationFeed, ViewOptions, ViewerApp, ViewerSource};
pub use calib::{CalibrationStage, CalibrationTask, CalibrationWorkflow, WorkflowSettings};
pub use camera::OrbitCamera;
pub use eframe::egui;
pub use model::{
    Health, HostStatus, RawFrame, RecordingStatus, SensorStatus, SharedStatus, StageTimings,
    ViewFrame, ViewerCommand,
};
pub use playback::Playback;
pub use queue::{DisplayQueue, DisplayReceiver, DisplaySender};
pub use stats::{LatencyWindow, StageSummary};

/// Why the window could not be shown.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ViewerError {
    /// eframe could not open a window or set up OpenGL (no display, no GL driver, ...).
    #[error(
        "could not open the viewer window (is there a display? DISPLAY={display:?}): {source}"
    )]
    Window {
        display: Option<String>,
        #[source]
        source: eframe::Error,
    },
}

/// Whether a window can plausibly be opened (`DISPLAY` or `WAYLAND_DISPLAY` is set). A host uses
/// it to fall back to headless output; [`run_native`] still reports any failure to open.
pub fn display_available() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// Opens the viewer window (glow renderer) and runs it until the window closes. Blocks the
/// calling thread (on most platforms it must be the main thread).
pub fn run_native(app: ViewerApp, title: &str) -> Result<(), ViewerError> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(title)
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([640.0, 400.0]),
        renderer: eframe::Renderer::Glow,
        ..Default::default()
    };
    eframe::run_native(title, options, Box::new(move |_cc| Ok(Box::new(app)))).map_err(|source| {
        ViewerError::Window {
            display: std::env::var("DISPLAY").ok(),
            source,
        }
    })
}
