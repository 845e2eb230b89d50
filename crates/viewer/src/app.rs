//! The viewer application: panels around the 3D view, live or replay.

use std::collections::VecDeque;
use std::sync::mpsc::Sender;
use std::time::Duration;

use eframe::egui::{
    self, Align, Align2, Color32, FontId, Layout, PointerButton, RichText, Sense, Ui, Vec2,
};
use glam::Vec3;
use simucap_body::{Body, Sensor, NUM_SENSORS};
use simucap_calibration::{rotation_angle, Calibration, CalibrationPose, Quality};

use crate::calib::{CalibrationStage, CalibrationTask, CalibrationWorkflow, WorkflowSettings};
use crate::camera::OrbitCamera;
use crate::model::{Health, HostStatus, RawFrame, SharedStatus, ViewFrame, ViewerCommand};
use crate::playback::{Playback, SPEEDS};
use crate::queue::DisplayReceiver;
use crate::scene::{
    scene_shapes, SceneOptions, TrailPoint, LEFT_COLOUR, RIGHT_COLOUR, TRAIL_SECONDS,
};
use crate::stats::LatencyWindow;

const OK_COLOUR: Color32 = Color32::from_rgb(110, 200, 120);
const WARN_COLOUR: Color32 = Color32::from_rgb(240, 170, 60);
const ERROR_COLOUR: Color32 = Color32::from_rgb(235, 90, 80);
const VIEW_BACKGROUND: Color32 = Color32::from_rgb(24, 27, 33);

/// Raw frames and what calibrating needs, for the calibration panel of a live viewer.
#[derive(Debug)]
pub struct CalibrationFeed {
    /// Raw (uncalibrated) sensor frames from the host, drained every UI frame. Size it for a
    /// few seconds of data (e.g. 1024 at 60 Hz): the UI takes everything each frame, so drops
    /// only happen if the UI stalls for that long.
    pub raw: DisplayReceiver<RawFrame>,
    /// The performer's body (its skeleton gives the calibration pose's bone orientations).
    pub body: Body,
    pub settings: WorkflowSettings,
    /// The host's calibration in use, if any (enables the heading reset).
    pub current: Option<Calibration>,
}

/// Where the viewer's frames come from.
#[derive(Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "built once per window and moved into the app; boxing would only add noise for the host"
)]
pub enum ViewerSource {
    /// A running capture: display frames (lossy, newest wins), commands back to the host,
    /// the host's status, and optionally raw frames for the calibration workflow.
    Live {
        frames: DisplayReceiver<ViewFrame>,
        commands: Sender<ViewerCommand>,
        status: SharedStatus,
        calibration: Option<CalibrationFeed>,
    },
    /// A finished take, with a timeline.
    Replay {
        frames: Vec<ViewFrame>,
        status: HostStatus,
    },
}

/// Display toggles (the toolbar's check boxes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewOptions {
    /// Keep the camera's target over the root.
    pub follow_root: bool,
    /// Show the ghost beside the pose (offset to the camera's right) instead of overlaid.
    pub ghost_beside: bool,
    pub scene: SceneOptions,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            follow_root: true,
            ghost_beside: false,
            scene: SceneOptions::default(),
        }
    }
}

enum Mode {
    Live {
        frames: DisplayReceiver<ViewFrame>,
        commands: Sender<ViewerCommand>,
        status: SharedStatus,
        received: u64,
    },
    Replay {
        frames: Vec<ViewFrame>,
        playback: Playback,
        shown: Option<usize>,
    },
}

/// The viewer: an `eframe::App`, also usable inside any egui `Ui` via [`ViewerApp::show`].
pub struct ViewerApp {
    mode: Mode,
    camera: OrbitCamera,
    options: ViewOptions,
    current: Option<ViewFrame>,
    trail: VecDeque<TrailPoint>,
    latency: LatencyWindow,
    status: HostStatus,
    calibration: Option<(DisplayReceiver<RawFrame>, CalibrationWorkflow)>,
    notice: Option<String>,
}

impl ViewerApp {
    /// A viewer over `source`.
    pub fn new(source: ViewerSource) -> ViewerApp {
        let (mode, status, calibration) = match source {
            ViewerSource::Live {
                frames,
                commands,
                status,
                calibration,
            } => {
                let snapshot = status.try_snapshot().unwrap_or_default();
                let calibration = calibration.map(|feed| {
                    (
                        feed.raw,
                        CalibrationWorkflow::new(feed.body, feed.settings, feed.current),
                    )
                });
                (
                    Mode::Live {
                        frames,
                        commands,
                        status,
                        received: 0,
                    },
                    snapshot,
                    calibration,
                )
            }
            ViewerSource::Replay { frames, status } => {
                let playback = Playback::new(frames.iter().map(|f| f.time_us));
                (
                    Mode::Replay {
                        frames,
                        playback,
                        shown: None,
                    },
                    status,
                    None,
                )
            }
        };
        ViewerApp {
            mode,
            camera: OrbitCamera::default(),
            options: ViewOptions::default(),
            current: None,
            trail: VecDeque::new(),
            latency: LatencyWindow::default(),
            status,
            calibration,
            notice: None,
        }
    }

    pub fn camera(&self) -> &OrbitCamera {
        &self.camera
    }

    pub fn camera_mut(&mut self) -> &mut OrbitCamera {
        &mut self.camera
    }

    pub fn options_mut(&mut self) -> &mut ViewOptions {
        &mut self.options
    }

    /// The frame on screen.
    pub fn current_frame(&self) -> Option<&ViewFrame> {
        self.current.as_ref()
    }

    /// The replay timeline (`None` for a live viewer).
    pub fn playback_mut(&mut self) -> Option<&mut Playback> {
        match &mut self.mode {
            Mode::Replay { playback, .. } => Some(playback),
            Mode::Live { .. } => None,
        }
    }

    /// The calibration workflow (`None` without a calibration feed).
    pub fn calibration_workflow(&self) -> Option<&CalibrationWorkflow> {
        self.calibration.as_ref().map(|(_, w)| w)
    }

    /// Frames received from the live queue so far (0 for a replay).
    pub fn frames_received(&self) -> u64 {
        match &self.mode {
            Mode::Live { received, .. } => *received,
            Mode::Replay { .. } => 0,
        }
    }

    /// Runs one UI frame inside `ui` (the whole window: toolbar, panels, 3D view).
    pub fn show(&mut self, ui: &mut Ui) {
        let (now_s, dt_s) = ui.input(|i| (i.time, f64::from(i.stable_dt)));
        self.poll(now_s, dt_s);
        if self.wants_repaint() {
            ui.ctx().request_repaint_after(Duration::from_millis(15));
        }
        if ui.input(|i| i.key_pressed(egui::Key::Space)) {
            if let Some(p) = self.playback_mut() {
                p.playing = !p.playing;
            }
        }

        egui::Panel::top("simucap_toolbar").show(ui, |ui| self.toolbar(ui));
        if matches!(self.mode, Mode::Replay { .. }) {
            egui::Panel::bottom("simucap_timeline").show(ui, |ui| self.timeline(ui));
        }
        egui::Panel::left("simucap_info")
            .default_size(300.0)
            .resizable(true)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.info_panels(ui));
            });
        if self.calibration.is_some() {
            egui::Panel::right("simucap_calibration")
                .default_size(280.0)
                .resizable(true)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| self.calibration_panel(ui, now_s));
                });
        }
        egui::CentralPanel::no_frame().show(ui, |ui| self.view_3d(ui));
    }

    fn wants_repaint(&self) -> bool {
        match &self.mode {
            // New frames may arrive at any time; the calibration countdown runs on the UI clock.
            Mode::Live { .. } => true,
            Mode::Replay { playback, .. } => playback.playing,
        }
    }

    /// Takes what arrived since the last UI frame (never waits).
    fn poll(&mut self, now_s: f64, dt_s: f64) {
        match &mut self.mode {
            Mode::Live {
                frames,
                status,
                received,
                ..
            } => {
                if let Some(s) = status.try_snapshot() {
                    self.status = s;
                }
                for f in frames.drain() {
                    *received += 1;
                    if self.trail.back().is_some_and(|b| f.time_us < b.time_us) {
                        self.trail.clear(); // a new take
                    }
                    self.latency.push(f.time_us, f.timings);
                    self.trail.push_back(TrailPoint {
                        time_us: f.time_us,
                        position: f.root,
                    });
                    self.current = Some(f);
                }
                let horizon = (TRAIL_SECONDS * 1e6) as u64;
                if let Some(newest) = self.trail.back().map(|b| b.time_us) {
                    while self
                        .trail
                        .front()
                        .is_some_and(|a| newest.saturating_sub(a.time_us) > horizon)
                    {
                        self.trail.pop_front();
                    }
                }
            }
            Mode::Replay {
                frames,
                playback,
                shown,
            } => {
                playback.advance(dt_s);
                let index = playback.index();
                if index != *shown {
                    *shown = index;
                    self.trail.clear();
                    self.latency.clear();
                    if let Some(i) = index {
                        let now = frames[i].time_us;
                        let horizon = (TRAIL_SECONDS * 1e6) as u64;
                        let start = frames[..=i]
                            .iter()
                            .rposition(|f| now.saturating_sub(f.time_us) > horizon)
                            .map_or(0, |k| k + 1);
                        for f in &frames[start..=i] {
                            self.trail.push_back(TrailPoint {
                                time_us: f.time_us,
                                position: f.root,
                            });
                        }
                        let from = (i + 1).saturating_sub(LatencyWindow::CAPACITY);
                        for f in &frames[from..=i] {
                            self.latency.push(f.time_us, f.timings);
                        }
                        self.current = Some(frames[i].clone());
                    } else {
                        self.current = None;
                    }
                }
            }
        }
        let mut new_calibration = None;
        if let Some((raw, workflow)) = &mut self.calibration {
            workflow.follow_host(self.status.calibration.as_ref());
            for f in raw.drain() {
                workflow.push(f);
            }
            new_calibration = workflow.update(now_s);
        }
        if let Some(c) = new_calibration {
            self.send(ViewerCommand::SetCalibration(c));
        }
        if self.options.follow_root {
            if let Some(f) = &self.current {
                if f.root.is_finite() {
                    self.camera.target.x = f.root.x;
                    self.camera.target.z = f.root.z;
                }
            }
        }
    }

    fn send(&mut self, command: ViewerCommand) {
        if let Mode::Live { commands, .. } = &self.mode {
            if commands.send(command).is_err() {
                self.notice =
                    Some("the capture host has stopped; commands are not delivered".into());
            }
        }
    }

    fn toolbar(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            ui.label(RichText::new("simucap").strong());
            let live = matches!(self.mode, Mode::Live { .. });
            if live {
                ui.colored_label(OK_COLOUR, "LIVE");
                ui.separator();
                let recording = self.status.recording.clone();
                match recording {
                    Some(r) => {
                        if ui
                            .button(RichText::new("Stop recording").color(ERROR_COLOUR))
                            .clicked()
                        {
                            self.send(ViewerCommand::StopRecording);
                        }
                        ui.label(format!("{} ({} frames)", r.path, r.frames));
                    }
                    None => {
                        if ui.button("Record").clicked() {
                            self.send(ViewerCommand::StartRecording);
                        }
                    }
                }
            } else {
                ui.colored_label(WARN_COLOUR, "REPLAY");
            }
            ui.separator();
            ui.checkbox(&mut self.options.follow_root, "Follow root");
            ui.checkbox(&mut self.options.scene.ghost, "Ghost");
            ui.checkbox(&mut self.options.ghost_beside, "Beside");
            ui.checkbox(&mut self.options.scene.trail, "Trail");
            ui.checkbox(&mut self.options.scene.grid, "Grid");
            if ui.button("Reset view").clicked() {
                let target = self.camera.target;
                self.camera = OrbitCamera::default();
                if self.options.follow_root {
                    self.camera.target.x = target.x;
                    self.camera.target.z = target.z;
                }
            }
            ui.with_layout(Layout::right_to_left(Align::Center), |ui| {
                if let Some(hz) = self.latency.rate_hz() {
                    ui.label(format!("{hz:.1} poses/s"));
                }
                if let Mode::Live { frames, .. } = &self.mode {
                    if frames.is_disconnected() {
                        ui.colored_label(ERROR_COLOUR, "source ended");
                    }
                }
            });
        });
        for message in [self.notice.as_ref(), self.status.message.as_ref()]
            .into_iter()
            .flatten()
        {
            ui.colored_label(WARN_COLOUR, message);
        }
    }

    fn info_panels(&mut self, ui: &mut Ui) {
        egui::CollapsingHeader::new("Sensors")
            .default_open(true)
            .show(ui, |ui| {
                if self.status.sensors.is_empty() {
                    ui.weak("no sensor status from the host");
                    return;
                }
                egui::Grid::new("sensor_grid")
                    .striped(true)
                    .num_columns(5)
                    .show(ui, |ui| {
                        for h in ["site", "Hz", "loss", "battery", "error"] {
                            ui.strong(h);
                        }
                        ui.end_row();
                        for s in &self.status.sensors {
                            ui.label(&s.site);
                            let rate = RichText::new(format!("{:.1}", s.rate_hz));
                            ui.label(if s.rate_hz > 0.0 {
                                rate
                            } else {
                                rate.color(ERROR_COLOUR)
                            });
                            let loss = RichText::new(format!("{:.1}%", 100.0 * s.loss));
                            ui.label(if s.loss > 0.02 {
                                loss.color(WARN_COLOUR)
                            } else {
                                loss
                            });
                            match s.battery {
                                Some(b) => {
                                    let t = RichText::new(format!("{:.0}%", 100.0 * b));
                                    ui.label(if b < 0.15 { t.color(WARN_COLOUR) } else { t })
                                }
                                None => ui.weak("-"),
                            };
                            match &s.last_error {
                                Some(e) => ui.colored_label(WARN_COLOUR, e),
                                None => ui.weak("-"),
                            };
                            ui.end_row();
                        }
                    });
            });

        egui::CollapsingHeader::new("Pipeline latency")
            .default_open(true)
            .show(ui, |ui| {
                if self.latency.is_empty() {
                    ui.weak("no frames yet");
                    return;
                }
                let summary = self.latency.summary();
                if summary.iter().all(|(_, s)| s.p99_ns == 0) {
                    ui.weak("these frames carry no pipeline timings");
                    return;
                }
                ui.weak(format!("over the last {} frames (µs)", self.latency.len()));
                egui::Grid::new("latency_grid")
                    .striped(true)
                    .num_columns(4)
                    .show(ui, |ui| {
                        for h in ["stage", "last", "median", "p99"] {
                            ui.strong(h);
                        }
                        ui.end_row();
                        for (name, s) in summary {
                            ui.label(name);
                            for ns in [s.last_ns, s.median_ns, s.p99_ns] {
                                ui.monospace(format!("{:>7.0}", ns as f64 / 1000.0));
                            }
                            ui.end_row();
                        }
                    });
                if let Mode::Live { frames, .. } = &self.mode {
                    ui.weak(format!(
                        "display queue: {} dropped of {} (drop-oldest, capacity {})",
                        frames.dropped(),
                        frames.pushed(),
                        frames.capacity()
                    ));
                }
            });

        egui::CollapsingHeader::new("Health")
            .default_open(true)
            .show(ui, |ui| match &self.current {
                None => {
                    ui.weak("no frames yet");
                }
                Some(f) if f.health == Health::default() => {
                    ui.weak("these frames carry no health counters");
                }
                Some(f) => {
                    egui::Grid::new("health_grid")
                        .striped(true)
                        .num_columns(2)
                        .show(ui, |ui| {
                            for (i, (name, v)) in f.health.rows().into_iter().enumerate() {
                                ui.label(name);
                                let text = RichText::new(v.to_string()).monospace();
                                // Everything but the frame count is a problem when non-zero.
                                ui.label(if i > 0 && v > 0 {
                                    text.color(WARN_COLOUR)
                                } else {
                                    text
                                });
                                ui.end_row();
                            }
                        });
                }
            });

        egui::CollapsingHeader::new("Configuration")
            .default_open(true)
            .show(ui, |ui| {
                egui::Grid::new("config_grid")
                    .num_columns(2)
                    .show(ui, |ui| {
                        ui.label("pipeline");
                        ui.strong(if self.status.config.is_empty() {
                            "-"
                        } else {
                            self.status.config.as_str()
                        });
                        ui.end_row();
                        for (k, v) in &self.status.details {
                            ui.label(k);
                            ui.label(v);
                            ui.end_row();
                        }
                    });
            });
    }

    fn calibration_panel(&mut self, ui: &mut Ui, now_s: f64) {
        let mut start = None;
        let mut cancel = false;
        {
            let Some((_, w)) = &mut self.calibration else {
                return;
            };
            ui.heading("Calibration");
            let running = matches!(
                w.stage(),
                CalibrationStage::Countdown { .. } | CalibrationStage::Collecting { .. }
            );
            ui.add_enabled_ui(!running, |ui| {
                ui.horizontal(|ui| {
                    ui.radio_value(&mut w.pose, CalibrationPose::TPose, "T-pose");
                    ui.radio_value(&mut w.pose, CalibrationPose::NPose, "N-pose");
                });
                ui.horizontal(|ui| {
                    if ui.button("Calibrate").clicked() {
                        start = Some(CalibrationTask::Calibrate(w.pose));
                    }
                    let can_reset = w.calibration().is_some();
                    if ui
                        .add_enabled(can_reset, egui::Button::new("Heading reset"))
                        .on_hover_text("stand facing forward; re-estimates the heading only")
                        .clicked()
                    {
                        start = Some(CalibrationTask::HeadingReset);
                    }
                });
            });
            ui.separator();
            let pose_name = |p: CalibrationPose| match p {
                CalibrationPose::TPose => "T-pose",
                CalibrationPose::NPose => "N-pose",
            };
            let task_text = |t: CalibrationTask| match t {
                CalibrationTask::Calibrate(p) => format!("Get into the {}", pose_name(p)),
                CalibrationTask::HeadingReset => "Stand facing forward".to_string(),
            };
            match w.stage().clone() {
                CalibrationStage::Idle => {
                    ui.weak(match w.calibration() {
                        Some(_) => "calibrated; recalibrate or reset the heading at any time",
                        None => "not calibrated: choose a pose and press Calibrate",
                    });
                }
                CalibrationStage::Countdown { task, .. } => {
                    let left = w.countdown_left(now_s).unwrap_or(0.0);
                    ui.label(RichText::new(task_text(task)).strong());
                    ui.label(
                        RichText::new(format!("{}", left.ceil() as u32))
                            .size(44.0)
                            .strong()
                            .color(WARN_COLOUR),
                    );
                    let total = w.settings.countdown_s.max(1e-6);
                    ui.add(egui::ProgressBar::new((1.0 - left / total) as f32).text("countdown"));
                    cancel |= ui.button("Cancel").clicked();
                }
                CalibrationStage::Collecting { task, .. } => {
                    ui.label(RichText::new(task_text(task)).strong());
                    ui.label(
                        RichText::new("Hold still ...")
                            .size(26.0)
                            .strong()
                            .color(OK_COLOUR),
                    );
                    let p = w.collect_progress().unwrap_or(0.0);
                    ui.add(egui::ProgressBar::new(p as f32).show_percentage());
                    cancel |= ui.button("Cancel").clicked();
                }
                CalibrationStage::Done { result, task } => match result {
                    Ok(summary) => {
                        ui.colored_label(
                            OK_COLOUR,
                            match task {
                                CalibrationTask::Calibrate(p) => {
                                    format!("Calibrated in the {} and applied", pose_name(p))
                                }
                                CalibrationTask::HeadingReset => "Heading reset applied".into(),
                            },
                        );
                        if let Some(d) = summary.heading_change {
                            ui.label(format!("heading changed by {:+.1}°", d.to_degrees()));
                        }
                    }
                    Err(e) => {
                        ui.colored_label(ERROR_COLOUR, "Calibration failed:");
                        ui.label(RichText::new(e).color(ERROR_COLOUR));
                    }
                },
            }
            ui.separator();
            ui.strong("Stillness (last second)");
            match w.feedback() {
                None => {
                    ui.weak(format!(
                        "no sensor frames yet ({} received)",
                        w.frames_seen()
                    ));
                }
                Some(Err(e)) => {
                    ui.colored_label(ERROR_COLOUR, e);
                }
                Some(Ok(q)) => stillness_view(ui, q, &w.settings.options.stillness),
            }
            if let Some(c) = w.calibration() {
                ui.separator();
                calibration_view(ui, c);
            }
        }
        if let Some((_, w)) = &mut self.calibration {
            if let Some(task) = start {
                w.start(task, now_s);
            }
            if cancel {
                w.cancel();
            }
        }
    }

    fn timeline(&mut self, ui: &mut Ui) {
        let Mode::Replay {
            playback, frames, ..
        } = &mut self.mode
        else {
            return;
        };
        ui.horizontal(|ui| {
            let label = if playback.playing { "Pause" } else { "Play" };
            if ui.button(label).clicked() {
                playback.playing = !playback.playing;
            }
            if ui.button("<").on_hover_text("previous frame").clicked() {
                playback.step_frames(-1);
            }
            if ui.button(">").on_hover_text("next frame").clicked() {
                playback.step_frames(1);
            }
            let mut speed = playback.speed;
            egui::ComboBox::from_label("speed")
                .selected_text(format!("{speed}x"))
                .show_ui(ui, |ui| {
                    for s in SPEEDS {
                        ui.selectable_value(&mut speed, s, format!("{s}x"));
                    }
                });
            playback.speed = speed;
            ui.checkbox(&mut playback.looping, "Loop");
            let frame_text = match playback.index() {
                Some(i) => format!("frame {} / {}", i + 1, frames.len()),
                None => "empty take".to_string(),
            };
            ui.label(frame_text);
        });
        let duration = playback.duration_s();
        let mut t = playback.position_s();
        ui.spacing_mut().slider_width = (ui.available_width() - 120.0).max(100.0);
        let response = ui.add(
            egui::Slider::new(&mut t, 0.0..=duration.max(1e-6))
                .text("time (s)")
                .fixed_decimals(2)
                // `Always` would round the playhead to the display precision every frame;
                // `seek_s` clamps instead.
                .clamping(egui::SliderClamping::Never),
        );
        if response.changed() {
            playback.seek_s(t);
        }
    }

    fn view_3d(&mut self, ui: &mut Ui) {
        let size = ui.available_size().max(Vec2::splat(32.0));
        let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
        response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "3D view"));
        let shift = ui.input(|i| i.modifiers.shift);
        let delta = response.drag_delta();
        if response.dragged_by(PointerButton::Primary) && !shift {
            self.camera.orbit(delta);
        } else if response.dragged_by(PointerButton::Secondary)
            || response.dragged_by(PointerButton::Middle)
            || (response.dragged_by(PointerButton::Primary) && shift)
        {
            self.options.follow_root = false;
            self.camera.pan(delta, rect.height());
        }
        if response.hovered() {
            let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            if scroll != 0.0 {
                self.camera.zoom((scroll * 0.002).exp());
            }
            if zoom != 1.0 {
                self.camera.zoom(zoom);
            }
        }
        if response.double_clicked() {
            let target = self.camera.target;
            self.camera = OrbitCamera {
                target,
                ..OrbitCamera::default()
            };
        }

        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, VIEW_BACKGROUND);
        let projector = self.camera.projector(rect);
        let mut scene = self.options.scene;
        if self.options.ghost_beside {
            let (s, c) = self.camera.yaw.sin_cos();
            scene.ghost_offset = Vec3::new(c, 0.0, -s) * 0.9;
        }
        let trail: Vec<TrailPoint> = self.trail.iter().copied().collect();
        let grid_centre = self.camera.target;
        painter.extend(scene_shapes(
            &projector,
            self.current.as_ref(),
            &trail,
            grid_centre,
            &scene,
        ));

        let font = FontId::proportional(14.0);
        let text_colour = ui.visuals().text_color();
        let corner = rect.left_top() + Vec2::new(10.0, 8.0);
        match &self.current {
            None => {
                let msg = match self.mode {
                    Mode::Live { .. } => "waiting for pose frames ...",
                    Mode::Replay { .. } => "the take has no frames",
                };
                painter.text(rect.center(), Align2::CENTER_CENTER, msg, font, text_colour);
            }
            Some(f) => {
                painter.text(
                    corner,
                    Align2::LEFT_TOP,
                    format!("t = {:.2} s", f.time_us as f64 * 1e-6),
                    font.clone(),
                    text_colour,
                );
                let contact = |c: f32| {
                    if c.is_finite() {
                        c.clamp(0.0, 1.0)
                    } else {
                        0.0
                    }
                };
                painter.text(
                    corner + Vec2::new(0.0, 20.0),
                    Align2::LEFT_TOP,
                    format!("left foot contact {:.2}", contact(f.contact[0])),
                    font.clone(),
                    LEFT_COLOUR,
                );
                painter.text(
                    corner + Vec2::new(0.0, 40.0),
                    Align2::LEFT_TOP,
                    format!("right foot contact {:.2}", contact(f.contact[1])),
                    font.clone(),
                    RIGHT_COLOUR,
                );
                if self.options.scene.ghost && f.ghost_joints.is_some() {
                    painter.text(
                        corner + Vec2::new(0.0, 60.0),
                        Align2::LEFT_TOP,
                        "ghost: kinematic (pre-physics) pose",
                        font.clone(),
                        Color32::from_gray(150),
                    );
                }
            }
        }
        painter.text(
            rect.left_bottom() + Vec2::new(10.0, -8.0),
            Align2::LEFT_BOTTOM,
            "drag: orbit   right/shift-drag: pan   scroll: zoom   double-click: reset",
            FontId::proportional(12.0),
            Color32::from_gray(120),
        );
    }
}

fn stillness_view(ui: &mut Ui, q: &Quality, t: &simucap_calibration::StillnessThresholds) {
    if q.still {
        ui.colored_label(OK_COLOUR, "Standing still");
    } else {
        let (s, ratio) = q.worst(t);
        ui.colored_label(
            WARN_COLOUR,
            RichText::new(format!(
                "Stand still! {} is moving ({ratio:.1}x the limit)",
                s.name().replace('_', " ")
            ))
            .strong(),
        );
    }
    egui::Grid::new("stillness_grid")
        .striped(true)
        .num_columns(3)
        .show(ui, |ui| {
            for h in ["sensor", "spread °", "acc std"] {
                ui.strong(h);
            }
            ui.end_row();
            for s in Sensor::ALL {
                let sq = q.sensors[s.index()];
                let ok = sq.angular_spread_deg <= t.max_angular_spread_deg
                    && sq.acc_std <= t.max_acc_std;
                ui.colored_label(if ok { OK_COLOUR } else { WARN_COLOUR }, s.name());
                ui.monospace(format!("{:.2}", sq.angular_spread_deg));
                ui.monospace(format!("{:.3}", sq.acc_std));
                ui.end_row();
            }
        });
}

fn calibration_view(ui: &mut Ui, c: &Calibration) {
    ui.strong(format!(
        "Calibration in use ({}), heading {:.1}°",
        match c.pose {
            CalibrationPose::TPose => "T-pose",
            CalibrationPose::NPose => "N-pose",
        },
        c.heading_yaw.to_degrees()
    ));
    egui::Grid::new("calibration_grid")
        .striped(true)
        .num_columns(3)
        .show(ui, |ui| {
            for h in ["sensor", "mounting °", "spread °"] {
                ui.strong(h);
            }
            ui.end_row();
            for i in 0..NUM_SENSORS {
                let s = Sensor::ALL[i];
                ui.label(s.name());
                let offset = rotation_angle(glam::Quat::IDENTITY, c.sensor_to_bone[i]).to_degrees();
                ui.monospace(format!("{offset:.1}"));
                ui.monospace(format!("{:.2}", c.quality.sensors[i].angular_spread_deg));
                ui.end_row();
            }
        });
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }
}
