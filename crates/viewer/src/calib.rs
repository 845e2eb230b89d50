//! The calibration workflow behind the calibration panel: choose a pose, count down, collect
//! frames of standing still while showing live stillness feedback, then calibrate (or reset the
//! heading). All maths is `simucap_calibration`'s ([`assess_stillness`], [`calibrate`],
//! [`Calibration::heading_reset`]); this module only sequences it.
//!
//! Two clocks, both passed in (nothing here reads the clock): the countdown runs on the UI's time
//! (`now_s`, seconds), the collection window on the host time of the frames (`time_us`), so a
//! hiccup of the UI does not shorten the window of data.

use std::collections::VecDeque;

use simucap_body::Body;
use simucap_calibration::{
    assess_stillness, calibrate, Calibration, CalibrationError, CalibrationOptions,
    CalibrationPose, Quality, SensorFrame,
};

use crate::model::RawFrame;

/// What a run of the workflow computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CalibrationTask {
    /// A full calibration in this pose.
    Calibrate(CalibrationPose),
    /// Re-estimate the heading of the current calibration (stand facing forward).
    HeadingReset,
}

/// Where the workflow is.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibrationStage {
    /// Nothing running.
    Idle,
    /// Get into the pose; collection starts when the countdown ends.
    Countdown {
        task: CalibrationTask,
        started_s: f64,
    },
    /// Collecting frames of standing still.
    Collecting {
        task: CalibrationTask,
        started_s: f64,
        frames: Vec<SensorFrame>,
        first_us: Option<u64>,
        last_us: Option<u64>,
    },
    /// Finished: the calibration (also in [`CalibrationWorkflow::calibration`]) or why not.
    Done {
        task: CalibrationTask,
        result: Result<CalibrationSummary, String>,
    },
}

/// What the result panel shows of a finished run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationSummary {
    pub calibration: Calibration,
    /// For a heading reset: the change of yaw, radians.
    pub heading_change: Option<f32>,
}

/// Workflow settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorkflowSettings {
    /// Countdown before collecting, seconds.
    pub countdown_s: f64,
    /// Data collected for a calibration, seconds of host time.
    pub collect_s: f64,
    /// Window of the live stillness feedback, seconds of host time.
    pub feedback_s: f64,
    /// Give up collecting when no frames arrive for this long after the countdown (UI time), s.
    pub no_data_timeout_s: f64,
    /// Calibration options (thresholds, heading source, minimum frames).
    pub options: CalibrationOptions,
}

impl Default for WorkflowSettings {
    fn default() -> Self {
        WorkflowSettings {
            countdown_s: 3.0,
            collect_s: 2.0,
            feedback_s: 1.0,
            no_data_timeout_s: 3.0,
            options: CalibrationOptions::default(),
        }
    }
}

/// The calibration workflow state.
#[derive(Clone, Debug)]
pub struct CalibrationWorkflow {
    body: Body,
    pub settings: WorkflowSettings,
    /// Pose chosen in the panel.
    pub pose: CalibrationPose,
    stage: CalibrationStage,
    recent: VecDeque<RawFrame>,
    feedback: Option<Result<Quality, String>>,
    calibration: Option<Calibration>,
    frames_seen: u64,
}

impl CalibrationWorkflow {
    /// A workflow for `body` (only its skeleton is used, for the pose's bone orientations),
    /// starting from `current` if the host already has a calibration.
    pub fn new(
        body: Body,
        settings: WorkflowSettings,
        current: Option<Calibration>,
    ) -> CalibrationWorkflow {
        CalibrationWorkflow {
            body,
            settings,
            pose: current.map_or(CalibrationPose::TPose, |c| c.pose),
            stage: CalibrationStage::Idle,
            recent: VecDeque::new(),
            feedback: None,
            calibration: current,
            frames_seen: 0,
        }
    }

    pub fn stage(&self) -> &CalibrationStage {
        &self.stage
    }

    /// The calibration in use (the last successful one, or the host's).
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// Follows the host's calibration (`HostStatus::calibration`: e.g. the automatic one the host
    /// made at the start, after this workflow was built). Ignored while a countdown or collection
    /// runs, so a run in progress is never changed under the user.
    pub fn follow_host(&mut self, host: Option<&Calibration>) {
        let running = matches!(
            self.stage,
            CalibrationStage::Countdown { .. } | CalibrationStage::Collecting { .. }
        );
        if let (false, Some(c)) = (running, host) {
            if self.calibration.as_ref() != Some(c) {
                self.calibration = Some(*c);
                self.pose = c.pose;
            }
        }
    }

    /// Live stillness over the last [`WorkflowSettings::feedback_s`] of frames (`None` before
    /// any frame arrived; `Err` with the reason if the frames are unusable).
    pub fn feedback(&self) -> Option<&Result<Quality, String>> {
        self.feedback.as_ref()
    }

    /// Raw frames received so far.
    pub fn frames_seen(&self) -> u64 {
        self.frames_seen
    }

    /// Starts `task` now (restarts if one is running). A heading reset without a calibration ends
    /// at once with an error.
    pub fn start(&mut self, task: CalibrationTask, now_s: f64) {
        if task == CalibrationTask::HeadingReset && self.calibration.is_none() {
            self.stage = CalibrationStage::Done {
                task,
                result: Err("heading reset needs a calibration first".into()),
            };
            return;
        }
        if let CalibrationTask::Calibrate(pose) = task {
            self.pose = pose;
        }
        self.stage = CalibrationStage::Countdown {
            task,
            started_s: now_s,
        };
    }

    /// Abandons the current run.
    pub fn cancel(&mut self) {
        self.stage = CalibrationStage::Idle;
    }

    /// Seconds left in the countdown, if counting down.
    pub fn countdown_left(&self, now_s: f64) -> Option<f64> {
        match self.stage {
            CalibrationStage::Countdown { started_s, .. } => {
                Some((self.settings.countdown_s - (now_s - started_s)).max(0.0))
            }
            _ => None,
        }
    }

    /// Fraction of the collection window filled, if collecting.
    pub fn collect_progress(&self) -> Option<f64> {
        match &self.stage {
            CalibrationStage::Collecting {
                first_us, last_us, ..
            } => Some(match (first_us, last_us) {
                (Some(a), Some(b)) => {
                    ((b.saturating_sub(*a)) as f64 * 1e-6 / self.settings.collect_s).min(1.0)
                }
                _ => 0.0,
            }),
            _ => None,
        }
    }

    /// Feeds one raw frame (in host-time order; older-than-newest frames are ignored for the
    /// feedback window but still collected).
    pub fn push(&mut self, f: RawFrame) {
        self.frames_seen += 1;
        let newest = self
            .recent
            .back()
            .map_or(f.time_us, |b| b.time_us.max(f.time_us));
        self.recent.push_back(f);
        let window_us = (self.settings.feedback_s.max(0.0) * 1e6) as u64;
        while self
            .recent
            .front()
            .is_some_and(|a| newest.saturating_sub(a.time_us) > window_us)
        {
            self.recent.pop_front();
        }
        if let CalibrationStage::Collecting {
            frames,
            first_us,
            last_us,
            ..
        } = &mut self.stage
        {
            frames.push(f.frame);
            first_us.get_or_insert(f.time_us);
            *last_us = Some(last_us.map_or(f.time_us, |l| l.max(f.time_us)));
        }
    }

    /// Advances the workflow to UI time `now_s`: updates the stillness feedback, ends the
    /// countdown, and finishes a collection. Returns a new calibration for the host when one
    /// was just computed.
    pub fn update(&mut self, now_s: f64) -> Option<Calibration> {
        if !self.recent.is_empty() {
            let frames: Vec<SensorFrame> = self.recent.iter().map(|r| r.frame).collect();
            self.feedback = Some(
                assess_stillness(&frames, &self.settings.options.stillness)
                    .map_err(|e| e.to_string()),
            );
        }
        match &mut self.stage {
            CalibrationStage::Countdown { task, started_s } => {
                if now_s - *started_s >= self.settings.countdown_s {
                    self.stage = CalibrationStage::Collecting {
                        task: *task,
                        started_s: now_s,
                        frames: Vec::new(),
                        first_us: None,
                        last_us: None,
                    };
                }
                None
            }
            CalibrationStage::Collecting {
                task,
                started_s,
                frames,
                first_us,
                last_us,
            } => {
                let task = *task;
                let span_s = match (first_us, last_us) {
                    (Some(a), Some(b)) => b.saturating_sub(*a) as f64 * 1e-6,
                    _ => 0.0,
                };
                if span_s >= self.settings.collect_s {
                    let frames = std::mem::take(frames);
                    let result = self.finish(task, &frames);
                    let new = result.as_ref().ok().map(|s| s.calibration);
                    self.stage = CalibrationStage::Done { task, result };
                    new
                } else if frames.is_empty() && now_s - *started_s > self.settings.no_data_timeout_s
                {
                    self.stage = CalibrationStage::Done {
                        task,
                        result: Err(format!(
                            "no sensor frames arrived for {:.0} s: is the device streaming?",
                            self.settings.no_data_timeout_s
                        )),
                    };
                    None
                } else {
                    None
                }
            }
            CalibrationStage::Idle | CalibrationStage::Done { .. } => None,
        }
    }

    fn finish(
        &mut self,
        task: CalibrationTask,
        frames: &[SensorFrame],
    ) -> Result<CalibrationSummary, String> {
        let opts = &self.settings.options;
        let text = |e: CalibrationError| e.to_string();
        match task {
            CalibrationTask::Calibrate(pose) => {
                let c = calibrate(frames, pose, &self.body, opts).map_err(text)?;
                self.calibration = Some(c);
                Ok(CalibrationSummary {
                    calibration: c,
                    heading_change: None,
                })
            }
            CalibrationTask::HeadingReset => {
                let Some(mut c) = self.calibration else {
                    return Err("heading reset needs a calibration first".into());
                };
                let delta = c
                    .heading_reset(frames, &opts.stillness, opts.min_frames)
                    .map_err(text)?;
                self.calibration = Some(c);
                Ok(CalibrationSummary {
                    calibration: c,
                    heading_change: Some(delta),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};
    use simucap_body::{Sensor, NUM_SENSORS};

    /// Frames of a subject standing in `pose` with sensors mounted by `mount` (sensor → bone) in a
    /// device world turned by `yaw` about +y, at 60 Hz, with a sway of `sway_deg` (a slow sine).
    fn frames(
        pose: CalibrationPose,
        yaw: f32,
        sway_deg: f32,
        n: usize,
        t0_us: u64,
    ) -> Vec<RawFrame> {
        let body = Body::new(1.75, 70.0);
        let bones = pose.bone_orientations(&body);
        let mount = |s: usize| Quat::from_rotation_x(0.1 * s as f32) * Quat::from_rotation_z(0.05);
        (0..n)
            .map(|i| {
                let sway = Quat::from_rotation_x(sway_deg.to_radians() * (i as f32 * 0.3).sin());
                let mut orientation = [Quat::IDENTITY; NUM_SENSORS];
                for s in 0..NUM_SENSORS {
                    // R_bone = R_w2b R_sensor R_s2b, R_s2b = mount^-1 => R_sensor = R_w2b^-1 R_bone mount.
                    orientation[s] =
                        (Quat::from_rotation_y(-yaw) * sway * bones[s] * mount(s)).normalize();
                }
                RawFrame {
                    time_us: t0_us + i as u64 * 16_667,
                    frame: SensorFrame {
                        orientation,
                        acceleration: [Vec3::new(0.01, 0.0, 0.0); NUM_SENSORS],
                    },
                }
            })
            .collect()
    }

    /// Default settings: the heading comes from the pelvis sensor's +z, which the mountings
    /// above keep horizontal.
    fn settings() -> WorkflowSettings {
        WorkflowSettings::default()
    }

    #[test]
    fn countdown_then_collection_then_a_calibration() {
        let mut w = CalibrationWorkflow::new(Body::new(1.75, 70.0), settings(), None);
        w.start(CalibrationTask::Calibrate(CalibrationPose::NPose), 10.0);
        assert_eq!(w.update(11.0), None);
        assert_eq!(w.countdown_left(11.0), Some(2.0));
        // Frames during the countdown feed the feedback but are not collected.
        for f in frames(CalibrationPose::NPose, 0.3, 0.1, 30, 0) {
            w.push(f);
        }
        assert_eq!(w.update(12.0), None);
        let q = w.feedback().expect("feedback").as_ref().expect("usable");
        assert!(q.still);
        assert_eq!(w.update(13.0), None);
        assert!(matches!(w.stage(), CalibrationStage::Collecting { .. }));
        // 2.5 s of data at 60 Hz.
        for f in frames(CalibrationPose::NPose, 0.3, 0.1, 150, 1_000_000) {
            w.push(f);
        }
        let c = w.update(15.5).expect("a calibration");
        assert_eq!(c.pose, CalibrationPose::NPose);
        assert!(c.quality.still && c.quality.frames == 150);
        // The calibration maps the raw frames back onto the N-pose's bones.
        let body = Body::new(1.75, 70.0);
        let bones = CalibrationPose::NPose.bone_orientations(&body);
        let raw = frames(CalibrationPose::NPose, 0.3, 0.0, 1, 0)[0].frame;
        let out = c.apply(&raw);
        for s in Sensor::ALL {
            let err = simucap_calibration::rotation_angle(out.bone[s.index()], bones[s.index()]);
            assert!(err.to_degrees() < 0.5, "{s:?}: {}°", err.to_degrees());
        }
        assert!(matches!(
            w.stage(),
            CalibrationStage::Done { result: Ok(_), .. }
        ));
        assert_eq!(w.calibration(), Some(&c));
    }

    #[test]
    fn moving_subject_is_reported_not_calibrated() {
        let mut w = CalibrationWorkflow::new(Body::new(1.75, 70.0), settings(), None);
        w.start(CalibrationTask::Calibrate(CalibrationPose::TPose), 0.0);
        w.update(3.0);
        for f in frames(CalibrationPose::TPose, 0.0, 15.0, 150, 0) {
            w.push(f);
        }
        assert_eq!(w.update(6.0), None);
        let q = w.feedback().expect("feedback").as_ref().expect("usable");
        assert!(!q.still, "15° sway is not still");
        match w.stage() {
            CalibrationStage::Done { result: Err(e), .. } => {
                assert!(e.contains("not standing still"), "{e}")
            }
            s => panic!("expected an error, got {s:?}"),
        }
        assert!(w.calibration().is_none());
    }

    #[test]
    fn heading_reset_needs_a_calibration_and_then_recovers_the_drift() {
        let mut w = CalibrationWorkflow::new(Body::new(1.75, 70.0), settings(), None);
        w.start(CalibrationTask::HeadingReset, 0.0);
        assert!(matches!(
            w.stage(),
            CalibrationStage::Done { result: Err(_), .. }
        ));
        // Calibrate at yaw 0.3, then the device world drifts to yaw 0.5 (T-pose facing forward).
        w.start(CalibrationTask::Calibrate(CalibrationPose::TPose), 0.0);
        w.update(3.0);
        for f in frames(CalibrationPose::TPose, 0.3, 0.1, 150, 0) {
            w.push(f);
        }
        let c = w.update(5.0).expect("calibration");
        w.start(CalibrationTask::HeadingReset, 6.0);
        w.update(9.0);
        for f in frames(CalibrationPose::TPose, 0.5, 0.1, 150, 10_000_000) {
            w.push(f);
        }
        let r = w.update(12.0).expect("reset");
        match w.stage() {
            CalibrationStage::Done {
                result:
                    Ok(CalibrationSummary {
                        heading_change: Some(d),
                        ..
                    }),
                ..
            } => assert!((d - 0.2).abs() < 0.01, "yaw change {d}"),
            s => panic!("{s:?}"),
        }
        assert!((r.heading_yaw - c.heading_yaw - 0.2).abs() < 0.01);
    }

    #[test]
    fn no_frames_times_out_with_a_message() {
        let mut w = CalibrationWorkflow::new(Body::new(1.75, 70.0), settings(), None);
        w.start(CalibrationTask::Calibrate(CalibrationPose::TPose), 0.0);
        w.update(3.0);
        assert_eq!(w.update(5.0), None);
        assert!(matches!(w.stage(), CalibrationStage::Collecting { .. }));
        w.update(6.5);
        match w.stage() {
            CalibrationStage::Done { result: Err(e), .. } => {
                assert!(e.contains("no sensor frames"))
            }
            s => panic!("{s:?}"),
        }
    }

    #[test]
    fn bad_frames_give_feedback_errors_not_panics() {
        let mut w = CalibrationWorkflow::new(Body::new(1.75, 70.0), settings(), None);
        let mut f = frames(CalibrationPose::TPose, 0.0, 0.0, 1, 0)[0];
        f.frame.orientation[2] = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
        w.push(f);
        w.update(0.0);
        assert!(matches!(w.feedback(), Some(Err(e)) if e.contains("not finite")));
    }

    /// The panel follows the host's calibration when it appears later (the host's automatic
    /// calibration at the start), but never during a run.
    #[test]
    fn follows_the_hosts_calibration_when_idle() {
        let mut w = CalibrationWorkflow::new(Body::new(1.75, 70.0), settings(), None);
        w.start(CalibrationTask::Calibrate(CalibrationPose::NPose), 0.0);
        for f in frames(CalibrationPose::NPose, 0.3, 0.1, 30, 0) {
            w.push(f);
        }
        let _ = w.update(4.0);
        for f in frames(CalibrationPose::NPose, 0.3, 0.1, 150, 1_000_000) {
            w.push(f);
        }
        let host = w.update(6.5).expect("a calibration");
        let mut fresh = CalibrationWorkflow::new(Body::new(1.75, 70.0), settings(), None);
        assert!(fresh.calibration().is_none());
        fresh.follow_host(None);
        assert!(fresh.calibration().is_none());
        fresh.follow_host(Some(&host));
        assert_eq!(fresh.calibration(), Some(&host));
        assert_eq!(fresh.pose, CalibrationPose::NPose);
        // During a countdown the host's calibration does not replace the panel's state.
        let mut busy = CalibrationWorkflow::new(Body::new(1.75, 70.0), settings(), None);
        busy.start(CalibrationTask::Calibrate(CalibrationPose::TPose), 0.0);
        busy.follow_host(Some(&host));
        assert!(busy.calibration().is_none());
    }
}
