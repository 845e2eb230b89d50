//! egui_kittest snapshot tests of the viewer (rendered by wgpu on Mesa's llvmpipe, headless), and
//! UI-level tests of its controls.
//!
//! Snapshots: `tests/snapshots/*.png` (update with `UPDATE_SNAPSHOTS=1 cargo test -p
//! simucap-viewer --test snapshots`). The comparison tolerates small rasterisation differences
//! between machines (per-pixel threshold and a small failed-pixel budget, [`options`]), so each
//! snapshot test also checks the picture's content directly: the skeleton's left and right colours
//! must cover a minimum area, and an empty scene must not contain them.

mod common;

use std::sync::mpsc;

use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};
use simucap_calibration::CalibrationPose;
use simucap_viewer::scene::{LEFT_COLOUR, RIGHT_COLOUR};
use simucap_viewer::{
    egui, CalibrationFeed, CalibrationStage, DisplayQueue, DisplaySender, HostStatus, RawFrame,
    SharedStatus, ViewFrame, ViewerApp, ViewerCommand, ViewerSource, WorkflowSettings,
};

const SIZE: [f32; 2] = [1200.0, 760.0];

fn options() -> SnapshotOptions {
    // Per-pixel YIQ threshold 1.0 (kittest's default is 0.6) and at most 600 of 912 000 pixels
    // (0.07 %) beyond it: enough for anti-aliasing differences between Mesa versions, far too
    // little to hide a moved bone (one bone is thousands of pixels).
    SnapshotOptions::new().threshold(1.0).max_failed_pixels(600)
}

fn harness(app: ViewerApp) -> Harness<'static, ViewerApp> {
    Harness::builder()
        .with_size(egui::Vec2::from(SIZE))
        .with_pixels_per_point(1.0)
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app)
}

/// Pixels within a small colour distance of `c` (anti-aliased edges excluded).
fn pixels_like(img: &image::RgbaImage, c: egui::Color32) -> usize {
    img.pixels()
        .filter(|p| {
            let d = |a: u8, b: u8| (i32::from(a) - i32::from(b)).abs();
            d(p[0], c.r()) + d(p[1], c.g()) + d(p[2], c.b()) < 30
        })
        .count()
}

struct Live {
    frames: DisplaySender<ViewFrame>,
    raw: DisplaySender<RawFrame>,
    commands: mpsc::Receiver<ViewerCommand>,
    status: SharedStatus,
    app: ViewerApp,
}

fn live(with_calibration: bool) -> Live {
    let (frames, frames_rx) = DisplayQueue::bounded(8);
    let (raw, raw_rx) = DisplayQueue::bounded(1024);
    let (commands_tx, commands) = mpsc::channel();
    let status = SharedStatus::new(common::fixture_status());
    let app = ViewerApp::new(ViewerSource::Live {
        frames: frames_rx,
        commands: commands_tx,
        status: status.clone(),
        calibration: with_calibration.then(|| CalibrationFeed {
            raw: raw_rx,
            body: common::body(),
            settings: WorkflowSettings::default(),
            current: None,
        }),
    });
    Live {
        frames,
        raw,
        commands,
        status,
        app,
    }
}

#[test]
fn t_pose_live() {
    let l = live(false);
    // A second of frames so the latency panel has a window.
    for i in 0..60u64 {
        let mut f = common::t_pose_frame();
        f.time_us += i * 16_667;
        f.timings = common::fixture_timings(i);
        f.health = common::fixture_health(i + 1);
        l.frames.push(f);
    }
    let mut h = harness(l.app);
    h.run_steps(2);
    assert_eq!(
        h.state().frames_received(),
        8,
        "the queue kept the newest 8"
    );
    assert!(h.query_by_label("left_forearm").is_some());
    assert!(h.query_by_label("CRC x2").is_some());
    let img = h.render().expect("render");
    let (left, right) = (
        pixels_like(&img, LEFT_COLOUR),
        pixels_like(&img, RIGHT_COLOUR),
    );
    assert!(
        left > 1500 && right > 1500,
        "left {left} px, right {right} px"
    );
    h.snapshot_options("t_pose_live", &options());
}

#[test]
fn empty_live_view_has_no_skeleton_pixels() {
    // The check the snapshot tests rely on can fail: without a frame there is no skeleton.
    let l = live(false);
    let mut h = harness(l.app);
    h.run_steps(2);
    let img = h.render().expect("render");
    let (left, right) = (
        pixels_like(&img, LEFT_COLOUR),
        pixels_like(&img, RIGHT_COLOUR),
    );
    assert!(left < 50 && right < 50, "left {left} px, right {right} px");
}

#[test]
fn walking_replay_with_contacts() {
    let (frames, walk) = common::performer_take(7, 20.0);
    let walk = walk.expect("the performer walks within 20 s with seed 7");
    assert!(walk < frames.len());
    let t_walk = frames[walk].time_us;
    let contact = frames[walk].contact;
    let mut app = ViewerApp::new(ViewerSource::Replay {
        frames,
        status: HostStatus {
            config: "performer (no pipeline)".into(),
            ..HostStatus::default()
        },
    });
    let p = app.playback_mut().expect("replay");
    p.playing = false;
    p.seek_s(t_walk as f64 * 1e-6);
    let mut h = harness(app);
    h.run_steps(2);
    let shown = h.state().current_frame().expect("a frame").time_us;
    assert_eq!(shown, t_walk);
    // Walking: at least one foot on the floor.
    assert!(contact.iter().any(|&c| c > 0.5), "{contact:?}");
    assert!(h.query_by_label_contains("frame ").is_some());
    let img = h.render().expect("render");
    let (left, right) = (
        pixels_like(&img, LEFT_COLOUR),
        pixels_like(&img, RIGHT_COLOUR),
    );
    assert!(
        left > 1000 && right > 1000,
        "left {left} px, right {right} px"
    );
    h.snapshot_options("walking_replay", &options());

    // Play advances the playhead; Pause stops it.
    h.get_by_label("Play").click();
    h.run_steps(4);
    let t1 = h.state().current_frame().expect("frame").time_us;
    assert!(t1 > t_walk, "playing moved from {t_walk} to {t1}");
    h.get_by_label("Pause").click();
    h.run_steps(1);
    let t2 = h.state().current_frame().expect("frame").time_us;
    h.run_steps(3);
    assert_eq!(h.state().current_frame().expect("frame").time_us, t2);
}

#[test]
fn calibration_countdown_then_calibrates_from_the_ui() {
    let l = live(true);
    for f in common::standing_raw(CalibrationPose::TPose, 0.2, 60, 0) {
        l.raw.push(f);
    }
    l.frames.push(common::t_pose_frame());
    let raw = l.raw;
    let commands = l.commands;
    let mut h = harness(l.app);
    h.run_steps(1);
    h.get_by_label("Calibrate").click();
    // kittest steps 0.25 s: 5 steps into the 3 s countdown.
    h.run_steps(5);
    assert!(matches!(
        h.state().calibration_workflow().expect("feed").stage(),
        CalibrationStage::Countdown { .. }
    ));
    assert!(h.query_by_label("Get into the T-pose").is_some());
    assert!(h.query_by_label("Standing still").is_some());
    h.snapshot_options("calibration_countdown", &options());

    // Finish the countdown, then stream 2.5 s of standing still: the UI calibrates and sends it.
    h.run_steps(8);
    for f in common::standing_raw(CalibrationPose::TPose, 0.2, 150, 2_000_000) {
        raw.push(f);
    }
    h.run_steps(2);
    let sent: Vec<ViewerCommand> = commands.try_iter().collect();
    let c = match sent.as_slice() {
        [ViewerCommand::SetCalibration(c)] => *c,
        other => panic!("expected one SetCalibration, got {other:?}"),
    };
    assert_eq!(c.pose, CalibrationPose::TPose);
    assert!(c.quality.still);
    assert!(h
        .query_by_label_contains("Calibrated in the T-pose")
        .is_some());
}

#[test]
fn moving_subject_gets_stand_still_feedback() {
    let l = live(true);
    for f in common::standing_raw(CalibrationPose::TPose, 12.0, 60, 0) {
        l.raw.push(f);
    }
    let mut h = harness(l.app);
    h.run_steps(2);
    assert!(h.query_by_label_contains("Stand still!").is_some());
}

#[test]
fn record_and_stop_send_commands_and_follow_the_host_status() {
    let l = live(false);
    let mut h = harness(l.app);
    h.run_steps(1);
    h.get_by_label("Record").click();
    h.run_steps(1);
    assert_eq!(
        l.commands.try_recv().ok(),
        Some(ViewerCommand::StartRecording)
    );
    // The button reflects the host's state, not a guess.
    assert!(h.query_by_label("Stop recording").is_none());
    l.status.update(|s| {
        s.recording = Some(simucap_viewer::RecordingStatus {
            path: "take.simucap".into(),
            frames: 120,
        })
    });
    h.run_steps(1);
    h.get_by_label("Stop recording").click();
    h.run_steps(1);
    assert_eq!(
        l.commands.try_recv().ok(),
        Some(ViewerCommand::StopRecording)
    );
    drop(l.frames);
    h.run_steps(1);
    assert!(h.query_by_label("source ended").is_some());
}
