//! The host side of the viewer (`live --view`, `replay --view`, `demo`): display detection, the
//! channels between the capture thread and the UI, and the viewer's commands (record, calibrate).
//! The viewer itself is `simucap_viewer`; it runs on the main thread, the capture never waits
//! for it (drop-oldest display queues, a try-locked status).
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use simucap_body::{Sensor, NUM_SENSORS};
use simucap_transport::recording::{RecordingHeader, RecordingWriter};
use simucap_viewer::{
    DisplayQueue, DisplayReceiver, DisplaySender, HostStatus, RecordingStatus, SensorStatus,
    SharedStatus, ViewFrame, ViewerCommand,
};

use super::capture::{Engine, OutFrame};
use super::live::SessionOpts;
use crate::util::{self, SystemClock};

/// Display frames queued for the UI (a few frames: the newest wins).
const DISPLAY_QUEUE: usize = 8;
/// Raw frames queued for the UI's calibration workflow (a few seconds at 60 Hz).
const RAW_QUEUE: usize = 1024;

/// Why no window can open here, if none can (X11 only: the viewer is built with glow on X11).
pub fn check_display() -> Result<()> {
    let set = |k: &str| std::env::var_os(k).is_some_and(|v| !v.is_empty());
    if set("DISPLAY") {
        return Ok(());
    }
    if set("WAYLAND_DISPLAY") {
        bail!("no X11 display: WAYLAND_DISPLAY is set but DISPLAY is not (the viewer needs X11 or XWayland)");
    }
    bail!("no display: DISPLAY is not set (run under X11, or `xvfb-run`, or without --view)")
}

/// Capture-thread side of the viewer.
pub struct LiveFeed {
    frames: DisplaySender<ViewFrame>,
    raw: DisplaySender<simucap_viewer::RawFrame>,
    status: SharedStatus,
    commands: mpsc::Receiver<ViewerCommand>,
    body: simucap_body::Body,
    info: String,
    last_raw_us: Option<u64>,
    last_error: Option<String>,
}

/// UI side of the viewer (main thread).
pub struct ViewEnd {
    frames: DisplayReceiver<ViewFrame>,
    raw: DisplayReceiver<simucap_viewer::RawFrame>,
    status: SharedStatus,
    commands: mpsc::Sender<ViewerCommand>,
    body: simucap_body::Body,
    title: String,
    current: Option<simucap_calibration::Calibration>,
}

/// The channels of a session with the viewer.
pub fn live_channels(opts: &SessionOpts) -> Result<(LiveFeed, ViewEnd)> {
    let (ftx, frx) = DisplayQueue::bounded(DISPLAY_QUEUE);
    let (rtx, rrx) = DisplayQueue::bounded(RAW_QUEUE);
    let (ctx, crx) = mpsc::channel();
    let status = SharedStatus::new(HostStatus {
        sensors: Sensor::ALL
            .iter()
            .map(|s| SensorStatus {
                site: s.name().to_string(),
                ..SensorStatus::default()
            })
            .collect(),
        config: opts.pipeline.config.name().to_string(),
        details: vec![
            (
                "models".to_string(),
                opts.pipeline.models_dir().display().to_string(),
            ),
            ("source".to_string(), format!("{:?}", opts.source)),
        ],
        recording: opts.record.as_ref().map(|p| RecordingStatus {
            path: p.display().to_string(),
            frames: 0,
        }),
        message: None,
        // Filled in by `status()` once the engine has one (file or automatic).
        calibration: None,
    });
    let body = simucap_body::Body::default();
    Ok((
        LiveFeed {
            frames: ftx,
            raw: rtx,
            status: status.clone(),
            commands: crx,
            body: body.clone(),
            info: String::new(),
            last_raw_us: None,
            last_error: None,
        },
        ViewEnd {
            frames: frx,
            raw: rrx,
            status,
            commands: ctx,
            body,
            title: format!("simucap {}", opts.label),
            current: match opts.pipeline.calibration_source()? {
                super::capture::CalibrationSource::Fixed(c) => Some(*c),
                super::capture::CalibrationSource::Auto(_) => None,
            },
        },
    ))
}

/// A pipeline pose as the viewer's frame (ghost = the kinematic pose).
pub fn view_frame(body: &simucap_body::Body, f: &OutFrame) -> ViewFrame {
    let p = &f.pose;
    let t = &p.timings;
    let h = &p.health;
    let frame = ViewFrame {
        time_us: p.time_us,
        local: p.local,
        root: p.root,
        joints: p.joints,
        ghost_joints: None,
        contact: p.contact,
        timings: simucap_viewer::StageTimings {
            normalise_ns: t.normalise_ns,
            nets_ns: t.nets_ns,
            physics_ns: t.physics_ns,
            tsn_ns: t.tsn_ns,
            total_ns: t.total_ns,
        },
        health: simucap_viewer::Health {
            frames: h.frames,
            held_sensor_samples: h.held_sensor_samples,
            sensors_missing_now: h.sensors_missing_now,
            time_gaps: h.time_gaps,
            physics_fallbacks: h.physics_fallbacks,
            non_finite_guards: h.non_finite_guards,
        },
    };
    if p.kinematic_local != p.local {
        frame.with_ghost(body, &p.kinematic_local)
    } else {
        frame
    }
}

impl LiveFeed {
    /// The source's description (for recordings started from the UI).
    pub fn set_info(&mut self, info: &str) {
        self.info = info.to_string();
    }

    /// One pose (never waits; the oldest queued frame is dropped when the UI is behind).
    pub fn pose(&self, f: &OutFrame) {
        self.frames.push(view_frame(&self.body, f));
    }

    /// The newest raw frame (all six sensors present), stamped with the host time it arrived
    /// at, for the UI's calibration workflow.
    pub fn raw(&mut self, engine: &Engine, arrival_us: u64) {
        if let Some(r) = engine.last_raw() {
            if self.last_raw_us != Some(r.time_us) && r.present.iter().all(|&p| p) {
                self.last_raw_us = Some(r.time_us);
                self.raw.push(simucap_viewer::RawFrame {
                    time_us: arrival_us,
                    frame: r.frame,
                });
            }
        }
    }

    /// Whether the window is still open.
    pub fn connected(&self) -> bool {
        self.frames.is_connected()
    }

    /// Once a second: sensor and link status for the panels.
    pub fn status(&self, engine: &Engine, line: &str) {
        let hello = engine.hello().copied();
        let st = engine.status().copied();
        let w = *engine.wire_stats();
        let c = engine.counters();
        let present = engine.last_present();
        let rate = hello.map_or(0.0, |h| f32::from(h.sample_rate_hz));
        let loss = if c.samples + w.lost > 0 {
            w.lost as f32 / (c.samples + w.lost) as f32
        } else {
            0.0
        };
        self.status.update(|s| {
            s.sensors = Sensor::ALL
                .iter()
                .map(|sensor| {
                    let i = sensor.index();
                    SensorStatus {
                        site: sensor.name().to_string(),
                        rate_hz: if present[i] { rate } else { 0.0 },
                        loss,
                        battery: st.map(|x| f32::from(x.battery_pct.min(100)) / 100.0),
                        last_error: if !present[i] && c.samples > 0 {
                            Some("no valid reading in the last sample".into())
                        } else if w.crc_errors > 0 {
                            Some(format!("{} CRC errors on the link", w.crc_errors))
                        } else {
                            None
                        },
                    }
                })
                .collect();
            debug_assert_eq!(s.sensors.len(), NUM_SENSORS);
            s.message = Some(self.last_error.clone().unwrap_or_else(|| line.to_string()));
            s.calibration = engine.calibration().copied();
            if let Some(r) = &mut s.recording {
                r.frames = c.samples;
            }
        });
    }

    /// Handles the viewer's commands (capture thread, between chunks).
    pub fn commands(
        &mut self,
        engine: &mut Engine,
        clock: &SystemClock,
        recorder: &mut Option<(PathBuf, RecordingWriter<BufWriter<std::fs::File>>)>,
    ) -> Result<()> {
        use simucap_transport::Clock;
        while let Ok(cmd) = self.commands.try_recv() {
            match cmd {
                ViewerCommand::StartRecording => {
                    if recorder.is_some() {
                        continue;
                    }
                    let path = PathBuf::from(format!(
                        "simucap-{}.simucap",
                        util::unix_now_us() / 1_000_000
                    ));
                    let file = std::fs::File::create(&path)
                        .with_context(|| format!("cannot create {}", path.display()));
                    match file.and_then(|f| {
                        RecordingWriter::new(
                            BufWriter::new(f),
                            &RecordingHeader::new(util::unix_now_us(), self.info.clone()),
                        )
                        .with_context(|| format!("cannot write {}", path.display()))
                    }) {
                        Ok(w) => {
                            self.status.update(|s| {
                                s.recording = Some(RecordingStatus {
                                    path: path.display().to_string(),
                                    frames: 0,
                                })
                            });
                            *recorder = Some((path, w));
                        }
                        Err(e) => self.last_error = Some(format!("{e:#}")),
                    }
                }
                ViewerCommand::StopRecording => {
                    if let Some((path, w)) = recorder.take() {
                        if let Err(e) = w.finish() {
                            self.last_error = Some(format!("cannot write {}: {e}", path.display()));
                        }
                    }
                    self.status.update(|s| s.recording = None);
                }
                ViewerCommand::SetCalibration(c) => engine.set_calibration(c, clock.now_us()),
            }
        }
        Ok(())
    }
}

/// Runs the viewer on this (the main) thread until its window closes; sets `quit` then.
pub fn run_viewer(v: ViewEnd, quit: Arc<AtomicBool>) -> Result<()> {
    let app = simucap_viewer::ViewerApp::new(simucap_viewer::ViewerSource::Live {
        frames: v.frames,
        commands: v.commands,
        status: v.status,
        calibration: Some(simucap_viewer::CalibrationFeed {
            raw: v.raw,
            body: v.body,
            settings: simucap_viewer::WorkflowSettings::default(),
            current: v.current,
        }),
    });
    let r = simucap_viewer::run_native(app, &v.title);
    quit.store(true, Ordering::SeqCst);
    r.map_err(|e| anyhow::anyhow!("the viewer failed: {e}"))
}

/// Shows a finished take (replay) with the viewer's timeline until the window closes.
pub fn show_take(frames: Vec<ViewFrame>, status: HostStatus, title: &str) -> Result<()> {
    check_display()?;
    let app =
        simucap_viewer::ViewerApp::new(simucap_viewer::ViewerSource::Replay { frames, status });
    simucap_viewer::run_native(app, title).map_err(|e| anyhow::anyhow!("the viewer failed: {e}"))
}

/// `replay FILE --view`: the recording through calibration and the pipeline (as fast as
/// possible), then the viewer's timeline over every pose.
pub fn replay(path: &std::path::Path, pipeline: &super::capture::PipelineArgs) -> Result<()> {
    check_display()?;
    let mut engine = pipeline.engine()?;
    let mut src = simucap_transport::ReplaySource::open(path)?;
    let body = engine.body().clone();
    let mut frames = Vec::new();
    while let Some(chunk) = src
        .next_chunk()
        .with_context(|| format!("cannot read {}", path.display()))?
    {
        engine
            .push_chunk(&chunk, |f| frames.push(view_frame(&body, f)))
            .context("the pipeline failed")?;
    }
    if frames.is_empty() {
        bail!(
            "{}: no poses ({} samples; no calibration: pass --calibration FILE or record a second of \
             standing still in the calibration pose at the start)",
            path.display(),
            engine.counters().samples
        );
    }
    let w = *engine.wire_stats();
    eprintln!(
        "replay: {} poses from {} samples ({} crc errors, {} lost); opening the viewer",
        frames.len(),
        engine.counters().samples,
        w.crc_errors,
        w.lost
    );
    let status = HostStatus {
        sensors: Sensor::ALL
            .iter()
            .map(|s| SensorStatus {
                site: s.name().to_string(),
                rate_hz: engine.hello().map_or(0.0, |h| f32::from(h.sample_rate_hz)),
                ..SensorStatus::default()
            })
            .collect(),
        config: pipeline.config.name().to_string(),
        details: vec![
            ("recording".to_string(), path.display().to_string()),
            (
                "models".to_string(),
                pipeline.models_dir().display().to_string(),
            ),
        ],
        recording: None,
        message: None,
        calibration: engine.calibration().copied(),
    };
    show_take(
        frames,
        status,
        &format!("simucap replay {}", path.display()),
    )
}
