//! The capture engine shared by `live`, `export`, `replay --view` and `demo` (not a command itself):
//!
//! ```text
//! Chunk (bytes + host arrival time) → wire::StreamDecoder → Hello / Sample / Status
//!   Sample → SensorMap (device sites → simucap_body::Sensor order, device world frame → y-up)
//!          → Resampler (device time line → the pipeline's frame rate, causal interpolation)
//!          → calibration (a file, or automatic from the first second of standing still)
//!          → Pipeline::step → PoseFrame
//! ```
//!
//! Nothing here reads the clock or does IO: bytes and times come in, poses come out, so a live
//! device, a recording and the in-process simulated device ([`SimLink`]) run the same code.
//!
//! # Mapping samples to sensors
//!
//! The device's Hello names the body site of each sensor slot and its world frame (SPEC §6.1).
//! Sensor `s` of the pipeline takes the first slot whose site is `s`'s site. Until a Hello has been
//! seen (a host that attached to a running UDP stream), a Sample with at least six sensors is read
//! in `Sensor` order and [`Engine::assumed_order`] says so. A sensor is *present* in a sample when it
//! carries valid orientation and free acceleration, no error flag, a finite orientation of norm
//! within 10 % of 1 and a finite acceleration below [`MAX_ACC`]; an absent sensor keeps its last
//! value and is flagged to the pipeline (which holds it).
//!
//! World frames: ENU (x east, y north, z up) and NED (x north, y east, z down) are rotated into
//! simucap's y-up frame with east → +x and up → +y (so north → −z); the heading itself is arbitrary
//! and removed by calibration.
//!
//! # Resampling
//!
//! The pipeline runs at a fixed rate (`fps`). Frame `k` of a take is at device time
//! `origin + k / fps`; when a Sample at device time `t` arrives, every frame time in
//! `(t_prev, t]` is emitted, interpolated between the previous sample and this one (slerp,
//! linear), which adds at most one sample period of delay and nothing when the device runs at
//! `fps` (frame times then coincide with sample times). A device-time jump larger than
//! [`MAX_GAP_US`] (frames lost on the link) or a device restart (a new Hello; its clock starts at
//! zero again) re-anchors the frame grid at the next sample; the output time line
//! ([`OutFrame`]`::time_us`, and the pipeline's `time_us`) stays monotonic and keeps the length of
//! the gap, so the pipeline sees it. Samples older than the last one (reordered on the link) are
//! counted and skipped.
//!
//! # Automatic calibration
//!
//! [`AutoCalibrator`] keeps a sliding window of the last second of frames with all six sensors
//! present and calibrates ([`simucap_calibration::calibrate`]) from the first window that is still
//! by [`StillnessThresholds::default`]. The built-in performer starts with 2 s of T-pose, so
//! `--sim` and `demo` calibrate from their first second. After calibration the pipeline is reset
//! from the calibration pose, and every later frame is a pose.
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;

use glam::{Mat3, Quat, Vec3};
use simucap_body::{Body, Pose, Sensor, NUM_SENSORS};
use simucap_calibration::{
    assess_stillness, calibrate, Calibration, CalibrationOptions, CalibrationPose, SensorFrame,
    StillnessThresholds,
};
use simucap_pipeline::{
    default_models_dir, Config, InputFrame, Pipeline, PipelineOptions, PoseFrame,
};
use simucap_transport::sim::SimDevice;
use simucap_transport::{Chunk, Clock, Poll, Source};
use simucap_wire::{
    fields, BodySite, Event, HelloRepr, Message, SampleRepr, StatusRepr, StreamDecoder,
    StreamStats, WorldFrame,
};

use crate::sim_performer::PerformerModel;

/// Largest free acceleration accepted as a reading, m/s² (anything above is a broken value).
pub const MAX_ACC: f32 = 2000.0;
/// A device-time step larger than this re-anchors the frame grid instead of interpolating, µs.
pub const MAX_GAP_US: u64 = 250_000;
/// Seconds of standing still the automatic calibration uses.
pub const AUTO_CALIBRATION_SECONDS: f64 = 1.0;

/// The site each [`Sensor`] is strapped to (the wire protocol's names).
pub const fn site_of(s: Sensor) -> BodySite {
    match s {
        Sensor::Pelvis => BodySite::Pelvis,
        Sensor::LeftLowerLeg => BodySite::LeftLowerLeg,
        Sensor::RightLowerLeg => BodySite::RightLowerLeg,
        Sensor::Head => BodySite::Head,
        Sensor::LeftForearm => BodySite::LeftForearm,
        Sensor::RightForearm => BodySite::RightForearm,
    }
}

/// Rotation from a device world frame to simucap's (y up, east = +x, north = −z).
pub fn world_rotation(w: WorldFrame) -> Quat {
    match w {
        WorldFrame::Simucap => Quat::IDENTITY,
        // Columns: images of the device's x, y, z axes in simucap coordinates.
        WorldFrame::Enu => Quat::from_mat3(&Mat3::from_cols(Vec3::X, -Vec3::Z, Vec3::Y)),
        WorldFrame::Ned => Quat::from_mat3(&Mat3::from_cols(-Vec3::Z, Vec3::X, -Vec3::Y)),
    }
}

/// Device sensor slots → [`Sensor`] order, and the world-frame rotation (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorMap {
    /// For each sensor, the device's slot carrying it.
    pub slot: [Option<usize>; NUM_SENSORS],
    /// Device world → simucap world.
    pub world: Quat,
}

impl SensorMap {
    /// The map a Hello describes.
    pub fn from_hello(h: &HelloRepr) -> SensorMap {
        let mut slot = [None; NUM_SENSORS];
        for s in Sensor::ALL {
            slot[s.index()] = h.sites().iter().position(|&x| x == site_of(s));
        }
        SensorMap {
            slot,
            world: world_rotation(h.world_frame),
        }
    }

    /// Slots 0..6 in [`Sensor`] order, simucap world frame (no Hello seen).
    pub fn assumed() -> SensorMap {
        SensorMap {
            slot: [0, 1, 2, 3, 4, 5].map(Some),
            world: Quat::IDENTITY,
        }
    }

    /// Sensors the device does not carry.
    pub fn missing(&self) -> Vec<&'static str> {
        Sensor::ALL
            .iter()
            .filter(|s| self.slot[s.index()].is_none())
            .map(|s| s.name())
            .collect()
    }

    /// Reads one sample into `frame` (absent sensors keep their previous value); returns which
    /// sensors are present.
    pub fn read(&self, s: &SampleRepr, frame: &mut SensorFrame) -> [bool; NUM_SENSORS] {
        let mut present = [false; NUM_SENSORS];
        let sensors = s.sensors();
        let need = fields::ORIENTATION | fields::FREE_ACC;
        for i in 0..NUM_SENSORS {
            let Some(x) = self.slot[i].and_then(|k| sensors.get(k)) else {
                continue;
            };
            if x.error || x.valid & need != need {
                continue;
            }
            let [w, qx, qy, qz] = x.orientation;
            let q = Quat::from_xyzw(qx, qy, qz, w);
            let a = Vec3::from_array(x.free_acc);
            let n = q.length();
            if !q.is_finite() || !(0.9..=1.1).contains(&n) || !a.is_finite() || a.length() > MAX_ACC
            {
                continue;
            }
            frame.orientation[i] = (self.world * (q / n)).normalize();
            frame.acceleration[i] = self.world * a;
            present[i] = true;
        }
        present
    }
}

/// One frame on the pipeline's grid, before calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawFrame {
    /// Output time line, µs (monotonic; see the module docs).
    pub time_us: u64,
    /// Sensor readings, simucap world frame, [`Sensor`] order.
    pub frame: SensorFrame,
    /// Which sensors are present.
    pub present: [bool; NUM_SENSORS],
}

/// Device samples → frames at a fixed rate (see the module docs).
#[derive(Clone, Debug)]
pub struct Resampler {
    fps: f64,
    /// Last sample: (device time, frame).
    prev: Option<(u64, RawFrame)>,
    /// Device time of frame 0 of the current grid, and the output time it maps to.
    origin_dev_us: u64,
    origin_out_us: u64,
    /// Next frame index on the current grid.
    next_k: u64,
    /// Output time of the last frame emitted.
    last_out_us: Option<u64>,
    restart_pending: bool,
    /// Host time of the previous sample (to size restarts).
    prev_host_us: u64,
    /// Re-anchors after a gap, restarts, samples skipped as late.
    pub gaps: u64,
    pub restarts: u64,
    pub late: u64,
}

impl Resampler {
    /// Frames at `fps` Hz.
    pub fn new(fps: f64) -> Resampler {
        Resampler {
            fps,
            prev: None,
            origin_dev_us: 0,
            origin_out_us: 0,
            next_k: 0,
            last_out_us: None,
            restart_pending: false,
            prev_host_us: 0,
            gaps: 0,
            restarts: 0,
            late: 0,
        }
    }

    /// The frame period, µs.
    pub fn period_us(&self) -> f64 {
        1e6 / self.fps
    }

    /// The device restarted (a Hello): its clock starts again; the next sample re-anchors.
    pub fn restart(&mut self) {
        if self.prev.is_some() {
            self.restart_pending = true;
        }
    }

    fn frame_dev_us(&self, k: u64) -> u64 {
        self.origin_dev_us + (k as f64 * self.period_us()).round() as u64
    }

    fn anchor(&mut self, dev_us: u64, out_us: u64) {
        self.origin_dev_us = dev_us;
        self.origin_out_us = out_us;
        self.next_k = 0;
    }

    /// One sample at device time `dev_us`, received at host time `host_us`; frames due are appended
    /// to `out`.
    pub fn push(
        &mut self,
        dev_us: u64,
        host_us: u64,
        frame: &SensorFrame,
        present: [bool; NUM_SENSORS],
        out: &mut Vec<RawFrame>,
    ) {
        let cur = RawFrame {
            time_us: 0,
            frame: *frame,
            present,
        };
        let period = self.period_us().round() as u64;
        let Some((prev_dev, prev)) = self.prev else {
            self.anchor(dev_us, 0);
            self.prev = Some((dev_us, cur));
            self.prev_host_us = host_us;
            self.emit_through(dev_us, None, &cur, out);
            return;
        };
        if self.restart_pending || dev_us <= prev_dev {
            if !self.restart_pending {
                self.late += 1;
                return;
            }
            // A restarted device clock: continue the output line after the host-time pause.
            self.restart_pending = false;
            self.restarts += 1;
            let last = self.last_out_us.unwrap_or(0);
            let pause = host_us.saturating_sub(self.prev_host_us).max(period);
            self.anchor(dev_us, last + pause);
            self.prev = Some((dev_us, cur));
            self.prev_host_us = host_us;
            self.emit_through(dev_us, None, &cur, out);
            return;
        }
        if dev_us - prev_dev > MAX_GAP_US {
            self.gaps += 1;
            // The grid restarts at this sample, the output keeps the gap's length.
            let out_us = self.origin_out_us + (dev_us - self.origin_dev_us);
            let last = self.last_out_us.unwrap_or(0);
            self.anchor(dev_us, out_us.max(last + period));
            self.prev = Some((dev_us, cur));
            self.prev_host_us = host_us;
            self.emit_through(dev_us, None, &cur, out);
            return;
        }
        self.emit_through(dev_us, Some((prev_dev, &prev)), &cur, out);
        self.prev = Some((dev_us, cur));
        self.prev_host_us = host_us;
    }

    /// Emits every frame with device time ≤ `dev_us`, interpolating from `prev`.
    fn emit_through(
        &mut self,
        dev_us: u64,
        prev: Option<(u64, &RawFrame)>,
        cur: &RawFrame,
        out: &mut Vec<RawFrame>,
    ) {
        loop {
            let t = self.frame_dev_us(self.next_k);
            if t > dev_us {
                break;
            }
            let mut f = *cur;
            if let Some((pd, p)) = prev {
                if t >= pd && dev_us > pd {
                    let w = (t - pd) as f32 / (dev_us - pd) as f32;
                    for i in 0..NUM_SENSORS {
                        if p.present[i] && cur.present[i] {
                            f.frame.orientation[i] = p.frame.orientation[i]
                                .slerp(cur.frame.orientation[i], w)
                                .normalize();
                            f.frame.acceleration[i] =
                                p.frame.acceleration[i].lerp(cur.frame.acceleration[i], w);
                        }
                    }
                }
            }
            f.time_us = self.origin_out_us + (t - self.origin_dev_us);
            if let Some(last) = self.last_out_us {
                f.time_us = f.time_us.max(last + 1);
            }
            self.last_out_us = Some(f.time_us);
            self.next_k += 1;
            out.push(f);
        }
    }
}

/// Automatic calibration from the first second of standing still (see the module docs).
#[derive(Clone, Debug)]
pub struct AutoCalibrator {
    pose: CalibrationPose,
    need: usize,
    window: std::collections::VecDeque<SensorFrame>,
    scratch: Vec<SensorFrame>,
    /// Frames seen, and the last stillness verdict (for progress messages).
    pub frames_seen: u64,
    pub last_worst: Option<(Sensor, f32)>,
}

impl AutoCalibrator {
    /// Calibrates in `pose` from `seconds` of frames at `fps`.
    pub fn new(pose: CalibrationPose, fps: f64, seconds: f64) -> AutoCalibrator {
        let need = ((fps * seconds).round() as usize).max(2);
        AutoCalibrator {
            pose,
            need,
            window: std::collections::VecDeque::with_capacity(need + 1),
            scratch: Vec::with_capacity(need),
            frames_seen: 0,
            last_worst: None,
        }
    }

    /// Frames in the window, and the window size.
    pub fn progress(&self) -> (usize, usize) {
        (self.window.len(), self.need)
    }

    /// Adds one frame; returns the calibration once a still window is found.
    pub fn push(&mut self, f: &RawFrame, body: &Body) -> Option<Calibration> {
        self.frames_seen += 1;
        if !f.present.iter().all(|&p| p) {
            self.window.clear();
            return None;
        }
        self.window.push_back(f.frame);
        if self.window.len() > self.need {
            self.window.pop_front();
        }
        if self.window.len() < self.need {
            return None;
        }
        self.scratch.clear();
        self.scratch.extend(self.window.iter().copied());
        let thresholds = StillnessThresholds::default();
        match assess_stillness(&self.scratch, &thresholds) {
            Ok(q) if q.still => {}
            Ok(q) => {
                self.last_worst = Some(q.worst(&thresholds));
                return None;
            }
            Err(_) => return None,
        }
        let opts = CalibrationOptions {
            min_frames: self.need,
            ..CalibrationOptions::default()
        };
        match calibrate(&self.scratch, self.pose, body, &opts) {
            Ok(c) => Some(c),
            Err(_) => {
                // e.g. the pelvis forward axis is vertical: keep looking.
                self.window.clear();
                None
            }
        }
    }
}

/// Automatic calibration progress: (frames in the window, frames needed, the sensor moving most
/// and its ratio to the stillness limit).
pub type CalibrationProgress = (usize, usize, Option<(Sensor, f32)>);

/// Where the calibration comes from.
#[derive(Clone, Debug)]
pub enum CalibrationSource {
    /// A calibration file (`simucap_calibration::Calibration::from_json`).
    Fixed(Box<Calibration>),
    /// Automatic, from the first still second in this pose.
    Auto(CalibrationPose),
}

#[derive(Clone, Debug)]
enum CalState {
    Waiting(Calibration),
    Auto(AutoCalibrator),
    Ready(Calibration),
}

/// One pose out of the engine, with what the caller needs to report it.
#[derive(Clone, Debug)]
pub struct OutFrame {
    /// Index of the pose since calibration (0, 1, …).
    pub index: u64,
    /// The pipeline's output (its `time_us` is the output time line, µs).
    pub pose: PoseFrame,
    /// Which sensors were present in this frame.
    pub present: [bool; NUM_SENSORS],
    /// Host arrival time of the bytes that completed this frame, µs (the caller's clock).
    pub arrival_us: u64,
    /// Host latency, µs: arrival to pose (0 from the engine; the caller measures and fills it in).
    pub latency_us: u64,
}

/// What happened in the stream besides poses (for status lines and the viewer).
#[derive(Clone, Copy, Debug, Default)]
pub struct EngineCounters {
    /// Sample frames decoded.
    pub samples: u64,
    /// Frames on the pipeline's grid.
    pub frames: u64,
    /// Poses produced.
    pub poses: u64,
    /// Resampler re-anchors after lost samples, device restarts, late samples skipped.
    pub gaps: u64,
    pub restarts: u64,
    pub late: u64,
    /// Host time (µs) at which calibration completed.
    pub calibrated_at_us: Option<u64>,
}

// One reused Vec per engine holds these: no allocation per frame, so no boxing.
#[allow(clippy::large_enum_variant)]
enum Decoded {
    Hello(HelloRepr),
    Sample(SampleRepr),
    Status(StatusRepr),
}

/// The capture engine (see the module docs).
pub struct Engine {
    body: Body,
    decoder: StreamDecoder,
    events: Vec<Decoded>,
    map: Option<SensorMap>,
    assumed_order: bool,
    hold: SensorFrame,
    resampler: Resampler,
    grid: Vec<RawFrame>,
    cal: CalState,
    pipeline: Pipeline,
    hello: Option<HelloRepr>,
    status: Option<StatusRepr>,
    counters: EngineCounters,
    last_present: [bool; NUM_SENSORS],
    last_raw: Option<RawFrame>,
    fps: f64,
}

impl Engine {
    /// An engine running `pipeline` on `body`, at the rate of the pipeline's models
    /// (`ModelLayout::fps`, from the manifest).
    pub fn new(pipeline: Pipeline, body: Body, cal: CalibrationSource) -> Engine {
        let fps = pipeline.layout().fps;
        let cal = match cal {
            CalibrationSource::Fixed(c) => CalState::Waiting(*c),
            CalibrationSource::Auto(p) => {
                CalState::Auto(AutoCalibrator::new(p, fps, AUTO_CALIBRATION_SECONDS))
            }
        };
        Engine {
            body,
            decoder: StreamDecoder::new(),
            events: Vec::with_capacity(16),
            map: None,
            assumed_order: false,
            hold: SensorFrame {
                orientation: [Quat::IDENTITY; NUM_SENSORS],
                acceleration: [Vec3::ZERO; NUM_SENSORS],
            },
            resampler: Resampler::new(fps),
            fps,
            grid: Vec::with_capacity(16),
            cal,
            pipeline,
            hello: None,
            status: None,
            counters: EngineCounters::default(),
            last_present: [false; NUM_SENSORS],
            last_raw: None,
        }
    }

    /// The pipeline's frame rate, Hz (poses come out at this rate).
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// The body the pipeline runs on.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// The pipeline.
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// The wire decoder's counters (CRC errors, lost frames, duplicates, ...).
    pub fn wire_stats(&self) -> &StreamStats {
        self.decoder.stats()
    }

    /// The device's last Hello.
    pub fn hello(&self) -> Option<&HelloRepr> {
        self.hello.as_ref()
    }

    /// The device's last Status.
    pub fn status(&self) -> Option<&StatusRepr> {
        self.status.as_ref()
    }

    /// Whether samples are being read in [`Sensor`] order because no Hello has been seen.
    pub fn assumed_order(&self) -> bool {
        self.assumed_order
    }

    /// Counters.
    pub fn counters(&self) -> EngineCounters {
        let mut c = self.counters;
        c.gaps = self.resampler.gaps;
        c.restarts = self.resampler.restarts;
        c.late = self.resampler.late;
        c
    }

    /// The calibration once there is one in use.
    pub fn calibration(&self) -> Option<&Calibration> {
        match &self.cal {
            CalState::Ready(c) => Some(c),
            _ => None,
        }
    }

    /// While calibrating automatically: (frames in the window, needed, the sensor moving most and
    /// its ratio to the stillness limit).
    pub fn calibration_progress(&self) -> Option<CalibrationProgress> {
        match &self.cal {
            CalState::Auto(a) => {
                let (n, need) = a.progress();
                Some((n, need, a.last_worst))
            }
            _ => None,
        }
    }

    /// Sensors present in the last sample.
    pub fn last_present(&self) -> [bool; NUM_SENSORS] {
        self.last_present
    }

    /// The last frame on the pipeline's grid before calibration (raw readings in the simucap world
    /// frame; what a calibration workflow averages).
    pub fn last_raw(&self) -> Option<&RawFrame> {
        self.last_raw.as_ref()
    }

    /// Uses `c` from the next frame on and restarts the pipeline from its pose (the subject is
    /// expected to be holding it, as after a calibration or heading reset).
    pub fn set_calibration(&mut self, c: Calibration, now_us: u64) {
        self.start(c, now_us);
    }

    /// Feeds one chunk of bytes received at host time `chunk.t_us`; `on_pose` sees every pose
    /// produced. Bad bytes are counted by the decoder, never an error; the error is the pipeline's.
    pub fn push_chunk(
        &mut self,
        chunk: &Chunk,
        mut on_pose: impl FnMut(&OutFrame),
    ) -> Result<(), simucap_pipeline::PipelineError> {
        self.events.clear();
        let events = &mut self.events;
        self.decoder.push(&chunk.bytes, |ev| {
            if let Event::Frame { message, .. } = ev {
                match message {
                    Message::Hello(h) => events.push(Decoded::Hello(*h)),
                    Message::Sample(s) => events.push(Decoded::Sample(*s)),
                    Message::Status(s) => events.push(Decoded::Status(*s)),
                    _ => {}
                }
            }
        });
        let events = std::mem::take(&mut self.events);
        let mut result = Ok(());
        for ev in &events {
            match ev {
                Decoded::Hello(h) => {
                    self.map = Some(SensorMap::from_hello(h));
                    self.assumed_order = false;
                    self.hello = Some(*h);
                    self.resampler.restart();
                }
                Decoded::Status(s) => self.status = Some(*s),
                Decoded::Sample(s) => {
                    if let Err(e) = self.sample(s, chunk.t_us, &mut on_pose) {
                        result = Err(e);
                        break;
                    }
                }
            }
        }
        self.events = events;
        result
    }

    fn sample(
        &mut self,
        s: &SampleRepr,
        arrival_us: u64,
        on_pose: &mut impl FnMut(&OutFrame),
    ) -> Result<(), simucap_pipeline::PipelineError> {
        let map = match self.map {
            Some(m) => m,
            None if s.sensor_count as usize >= NUM_SENSORS => {
                self.assumed_order = true;
                SensorMap::assumed()
            }
            None => return Ok(()),
        };
        self.counters.samples += 1;
        let present = map.read(s, &mut self.hold);
        self.last_present = present;
        self.grid.clear();
        let mut grid = std::mem::take(&mut self.grid);
        self.resampler
            .push(s.timestamp_us, arrival_us, &self.hold, present, &mut grid);
        let mut result = Ok(());
        for f in &grid {
            if let Err(e) = self.frame(f, arrival_us, on_pose) {
                result = Err(e);
                break;
            }
        }
        self.grid = grid;
        result
    }

    fn frame(
        &mut self,
        f: &RawFrame,
        arrival_us: u64,
        on_pose: &mut impl FnMut(&OutFrame),
    ) -> Result<(), simucap_pipeline::PipelineError> {
        self.counters.frames += 1;
        self.last_raw = Some(*f);
        let cal = match &mut self.cal {
            CalState::Ready(c) => *c,
            CalState::Waiting(c) => {
                let c = *c;
                self.start(c, arrival_us);
                c
            }
            CalState::Auto(a) => {
                if let Some(c) = a.push(f, &self.body) {
                    self.start(c, arrival_us);
                }
                // The calibration frames themselves are not poses.
                return Ok(());
            }
        };
        let input = InputFrame {
            time_us: f.time_us,
            frame: cal.apply(&f.frame),
            present: f.present,
        };
        let pose = self.pipeline.step(&input)?;
        let out = OutFrame {
            index: self.counters.poses,
            pose: pose.clone(),
            present: f.present,
            arrival_us,
            latency_us: 0,
        };
        self.counters.poses += 1;
        on_pose(&out);
        Ok(())
    }

    fn start(&mut self, c: Calibration, now_us: u64) {
        self.pipeline
            .reset(&simucap_pipeline::standing_pose(&self.body, c.pose));
        self.cal = CalState::Ready(c);
        self.counters.calibrated_at_us = Some(now_us);
    }
}

/// The built-in performer as an in-process device: [`SimDevice`] encodes real protocol frames, this
/// source hands them over as chunks when they are due (real time on the caller's clock). It powers
/// on at the first poll.
pub struct SimLink {
    dev: SimDevice<PerformerModel>,
    buf: Vec<u8>,
}

impl SimLink {
    /// The performer (script seed `seed`, clean IMUs) at `rate_hz`.
    pub fn new(body: &Body, seed: u64, rate_hz: u16) -> Result<SimLink, simucap_transport::Error> {
        let model = PerformerModel::new(body, seed, None, 0x5349_4d55_5045_5246);
        Ok(SimLink {
            dev: SimDevice::new(model, rate_hz)?,
            buf: Vec::with_capacity(4096),
        })
    }

    /// The description written into recordings.
    pub fn info(&self, seed: u64) -> String {
        format!(
            "source=sim\nmodel=performer\nperformer_seed={seed}\nrate_hz={}",
            self.dev.rate_hz()
        )
    }
}

impl Source for SimLink {
    fn poll(
        &mut self,
        clock: &dyn Clock,
        timeout: Duration,
    ) -> Result<Poll, simucap_transport::Error> {
        let mut now = clock.now_us();
        if !self.dev.is_on() {
            self.dev.power_on(now);
        }
        let due = self.dev.next_due_us();
        if due > now {
            let wait = Duration::from_micros(due - now).min(timeout);
            std::thread::sleep(wait);
            now = clock.now_us();
        }
        self.buf.clear();
        let buf = &mut self.buf;
        self.dev.poll(now, |f| buf.extend_from_slice(f))?;
        if self.buf.is_empty() {
            return Ok(Poll::Idle);
        }
        // The bytes exist once the device has synthesised and encoded them: that is their arrival.
        Ok(Poll::Data(Chunk {
            t_us: clock.now_us(),
            bytes: self.buf.clone(),
        }))
    }
}

/// Pipeline and calibration flags shared by `live`, `export`, `replay --view` and `demo`.
#[derive(clap::Args, Debug, Clone)]
pub struct PipelineArgs {
    /// Pipeline configuration: kinematic, old, old_tsn or full.
    #[arg(long, value_name = "NAME", default_value = "full", value_parser = parse_config, help_heading = "Pipeline")]
    pub config: Config,
    /// Folder holding <config>/manifest.json and the ONNX models (default: $SIMUCAP_MODELS, else
    /// the repository's models/).
    #[arg(long, value_name = "DIR", help_heading = "Pipeline")]
    pub models: Option<PathBuf>,
    /// Calibration file (JSON, `simucap_calibration` format). Default: calibrate automatically
    /// from the first second of standing still in --calibration-pose.
    #[arg(long, value_name = "FILE", help_heading = "Pipeline")]
    pub calibration: Option<PathBuf>,
    /// The pose held at the start for the automatic calibration.
    #[arg(long, value_enum, value_name = "POSE", default_value_t = PoseArg::TPose, help_heading = "Pipeline")]
    pub calibration_pose: PoseArg,
}

/// `--calibration-pose` values.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseArg {
    /// Arms straight out to the sides.
    #[value(name = "t-pose", alias = "t")]
    TPose,
    /// Arms hanging down at the sides.
    #[value(name = "n-pose", alias = "n")]
    NPose,
}

impl PoseArg {
    /// The calibration crate's pose.
    pub fn pose(self) -> CalibrationPose {
        match self {
            PoseArg::TPose => CalibrationPose::TPose,
            PoseArg::NPose => CalibrationPose::NPose,
        }
    }
}

fn parse_config(s: &str) -> std::result::Result<Config, String> {
    Config::ALL
        .into_iter()
        .find(|c| c.name() == s)
        .ok_or_else(|| {
            format!(
                "unknown configuration '{s}' (one of {})",
                Config::ALL.map(Config::name).join(", ")
            )
        })
}

impl PipelineArgs {
    /// The models folder in use.
    pub fn models_dir(&self) -> PathBuf {
        self.models.clone().unwrap_or_else(default_models_dir)
    }

    /// Loads the pipeline (checks the manifest and models) for `body`.
    pub fn pipeline(&self, body: &Body) -> anyhow::Result<Pipeline> {
        let dir = self.models_dir();
        let opts = PipelineOptions {
            models_dir: dir.clone(),
            config: self.config,
            ort_library: None,
            threads: 1,
        };
        Pipeline::new(&opts, body).with_context(|| {
            format!(
                "cannot load the {} pipeline from {} (pass --models DIR)",
                self.config,
                dir.display()
            )
        })
    }

    /// Where the calibration comes from (reads and checks the file if one is given).
    pub fn calibration_source(&self) -> anyhow::Result<CalibrationSource> {
        match &self.calibration {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read {}", path.display()))?;
                let c = Calibration::from_json(&text)
                    .with_context(|| format!("{} is not a calibration file", path.display()))?;
                Ok(CalibrationSource::Fixed(Box::new(c)))
            }
            None => Ok(CalibrationSource::Auto(self.calibration_pose.pose())),
        }
    }

    /// A ready engine: pipeline and calibration for the default body.
    pub fn engine(&self) -> anyhow::Result<Engine> {
        let cal = self.calibration_source()?;
        let body = Body::default();
        let pipeline = self.pipeline(&body)?;
        Ok(Engine::new(pipeline, body, cal))
    }
}

/// Local rotations and root of a pose frame, as a body pose (for takes and the viewer).
pub fn body_pose(p: &PoseFrame) -> Pose {
    Pose {
        local: p.local,
        root: p.root,
    }
}

/// Collects the poses of a take on a fixed frame grid: a frame missing from the output (a gap on
/// the link) repeats the previous pose, so frame `f` of the take is at `f / fps` seconds.
#[derive(Clone, Debug)]
pub struct TakeCollector {
    fps: f64,
    t0_us: Option<u64>,
    poses: Vec<Pose>,
    /// Frames filled by holding the previous pose.
    pub held: u64,
}

impl TakeCollector {
    /// An empty take at `fps`.
    pub fn new(fps: f64) -> TakeCollector {
        TakeCollector {
            fps,
            t0_us: None,
            poses: Vec::new(),
            held: 0,
        }
    }

    /// Adds the pose at output time `time_us`.
    pub fn push(&mut self, time_us: u64, pose: Pose) {
        let t0 = *self.t0_us.get_or_insert(time_us);
        let idx = ((time_us.saturating_sub(t0)) as f64 * self.fps * 1e-6).round() as usize;
        while self.poses.len() < idx {
            let Some(last) = self.poses.last().copied() else {
                break;
            };
            self.poses.push(last);
            self.held += 1;
        }
        if idx < self.poses.len() {
            if let Some(last) = self.poses.last_mut() {
                *last = pose;
            }
        } else {
            self.poses.push(pose);
        }
    }

    /// Frames so far.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether no pose was collected.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// The take on `body`.
    pub fn into_take(self, body: Body) -> simucap_export::Take {
        simucap_export::Take::new(body, self.fps as f32, self.poses)
    }
}

/// Writes `take` to `path` in the format its extension names (`.glb` or `.bvh`); returns the bytes
/// written.
pub fn write_take(take: &simucap_export::Take, path: &std::path::Path) -> anyhow::Result<u64> {
    let format = simucap_export::Format::from_path(path)
        .with_context(|| format!("{}: the file name must end in .glb or .bvh", path.display()))?;
    crate::util::ensure_parent(path)?;
    let mut buf = Vec::new();
    format
        .write(take, &mut buf)
        .with_context(|| format!("cannot export {}", path.display()))?;
    std::fs::write(path, &buf).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(buf.len() as u64)
}

/// One pose as a JSON object on one line (the `live --out` format; see `live --help`):
/// `{"frame":N,"time_us":T,"root":[x,y,z],"local":[[x,y,z,w]×24],"joints":[[x,y,z]×24],
/// "contact":[l,r],"contact_force":[[x,y,z],[x,y,z]],"present":[b×6],"latency_us":L,
/// "timings_ns":{"normalise":..,"nets":..,"physics":..,"tsn":..,"total":..}}`.
/// Non-finite numbers (which the pipeline never returns) are written as `null`.
pub fn pose_json(out: &mut String, f: &OutFrame) {
    use std::fmt::Write;
    fn num(out: &mut String, x: f32) {
        if x.is_finite() {
            let _ = write!(out, "{x}");
        } else {
            out.push_str("null");
        }
    }
    fn arr(out: &mut String, xs: &[f32]) {
        out.push('[');
        for (i, &x) in xs.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            num(out, x);
        }
        out.push(']');
    }
    let p = &f.pose;
    let _ = write!(
        out,
        "{{\"frame\":{},\"time_us\":{},\"root\":",
        f.index, p.time_us
    );
    arr(out, &p.root.to_array());
    out.push_str(",\"local\":[");
    for (j, q) in p.local.iter().enumerate() {
        if j > 0 {
            out.push(',');
        }
        arr(out, &q.to_array());
    }
    out.push_str("],\"joints\":[");
    for (j, v) in p.joints.iter().enumerate() {
        if j > 0 {
            out.push(',');
        }
        arr(out, &v.to_array());
    }
    out.push_str("],\"contact\":");
    arr(out, &p.contact);
    out.push_str(",\"contact_force\":[");
    arr(out, &p.contact_force[0].to_array());
    out.push(',');
    arr(out, &p.contact_force[1].to_array());
    out.push_str("],\"present\":[");
    for (i, b) in f.present.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push_str(if *b { "true" } else { "false" });
    }
    let t = &p.timings;
    let _ = write!(
        out,
        "],\"latency_us\":{},\"timings_ns\":{{\"normalise\":{},\"nets\":{},\"physics\":{},\"tsn\":{},\"total\":{}}}}}",
        f.latency_us, t.normalise_ns, t.nets_ns, t.physics_ns, t.tsn_ns, t.total_ns
    );
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod tests {
    use super::*;

    #[test]
    fn world_frames_map_up_to_y_and_east_to_x() {
        let enu = world_rotation(WorldFrame::Enu);
        assert!((enu * Vec3::Z - Vec3::Y).length() < 1e-6); // up
        assert!((enu * Vec3::X - Vec3::X).length() < 1e-6); // east
        assert!((enu * Vec3::Y + Vec3::Z).length() < 1e-6); // north
        let ned = world_rotation(WorldFrame::Ned);
        assert!((ned * Vec3::Z + Vec3::Y).length() < 1e-6); // down
        assert!((ned * Vec3::Y - Vec3::X).length() < 1e-6); // east
        assert!((ned * Vec3::X + Vec3::Z).length() < 1e-6); // north
        assert!((enu.length() - 1.0).abs() < 1e-6 && (ned.length() - 1.0).abs() < 1e-6);
    }

    fn sample_with(n: u8, q: [f32; 4], valid: u8) -> SampleRepr {
        let f = fields::ORIENTATION | fields::FREE_ACC;
        let mut s = SampleRepr::new(0, n, f);
        for (i, x) in s.sensors.iter_mut().take(n as usize).enumerate() {
            x.valid = valid;
            x.orientation = q;
            x.free_acc = [i as f32, 0.0, 0.0];
        }
        s
    }

    #[test]
    fn hello_sites_pick_slots_and_bad_values_are_absent() {
        let mut h = HelloRepr {
            sensor_count: 6,
            ..HelloRepr::default()
        };
        // Device order: head, pelvis, right forearm, left forearm, right leg, left leg.
        let order = [
            BodySite::Head,
            BodySite::Pelvis,
            BodySite::RightForearm,
            BodySite::LeftForearm,
            BodySite::RightLowerLeg,
            BodySite::LeftLowerLeg,
        ];
        h.sites[..6].copy_from_slice(&order);
        let map = SensorMap::from_hello(&h);
        assert_eq!(
            map.slot,
            [Some(1), Some(5), Some(4), Some(0), Some(3), Some(2)]
        );
        let all = fields::ORIENTATION | fields::FREE_ACC;
        let mut s = sample_with(6, [1.0, 0.0, 0.0, 0.0], all);
        s.sensors[0].orientation = [f32::NAN, 0.0, 0.0, 0.0]; // head: NaN
        s.sensors[2].error = true; // right forearm: error flag
        s.sensors[3].valid = fields::ORIENTATION; // left forearm: no acceleration
        s.sensors[4].free_acc = [1e9, 0.0, 0.0]; // right leg: absurd
        let mut frame = SensorFrame {
            orientation: [Quat::IDENTITY; 6],
            acceleration: [Vec3::ZERO; 6],
        };
        let p = map.read(&s, &mut frame);
        assert_eq!(p, [true, true, false, false, false, false]);
        assert_eq!(frame.acceleration[Sensor::LeftLowerLeg.index()].x, 5.0);
        // A 5-sensor device without a head: the head is never present.
        h.sensor_count = 5;
        h.sites[..5].copy_from_slice(&order[1..]);
        let map = SensorMap::from_hello(&h);
        assert_eq!(map.missing(), vec![Sensor::Head.name()]);
    }

    fn frame_at(angle: f32) -> SensorFrame {
        SensorFrame {
            orientation: [Quat::from_rotation_y(angle); 6],
            acceleration: [Vec3::new(angle, 0.0, 0.0); 6],
        }
    }

    #[test]
    fn resampler_at_the_device_rate_passes_samples_through() {
        let mut r = Resampler::new(60.0);
        let mut out = Vec::new();
        for k in 0..120u64 {
            let t = k * 1_000_000 / 60;
            r.push(t, t, &frame_at(k as f32 * 0.01), [true; 6], &mut out);
        }
        assert_eq!(out.len(), 120);
        for (k, f) in out.iter().enumerate() {
            assert!((f.frame.acceleration[0].x - k as f32 * 0.01).abs() < 1e-5);
            assert!(f.time_us.abs_diff(k as u64 * 1_000_000 / 60) <= 1);
        }
    }

    #[test]
    fn resampler_interpolates_100hz_to_60hz_and_keeps_gaps() {
        let mut r = Resampler::new(60.0);
        let mut out = Vec::new();
        // Linear motion in time: acc.x = t in seconds.
        let at = |t: u64| frame_at(t as f32 * 1e-6);
        for k in 0..100u64 {
            let t = k * 10_000;
            r.push(t, t, &at(t), [true; 6], &mut out);
        }
        // 0.99 s of samples: frames at 0, 1/60, ..., 59/60.
        assert_eq!(out.len(), 60);
        for (k, f) in out.iter().enumerate() {
            let t = k as f32 / 60.0;
            assert!((f.frame.acceleration[2].x - t).abs() < 1e-4, "{k}");
            let q = Quat::from_rotation_y(t);
            assert!(f.frame.orientation[2].dot(q).abs() > 1.0 - 1e-6);
        }
        // A 1 s hole: the grid restarts, the output time keeps the gap.
        out.clear();
        r.push(2_000_000, 2_000_000, &at(2_000_000), [true; 6], &mut out);
        assert_eq!(r.gaps, 1);
        assert_eq!(out.len(), 1);
        assert!(
            out[0].time_us.abs_diff(2_000_000) < 20_000,
            "{}",
            out[0].time_us
        );
        // Late sample: skipped.
        out.clear();
        r.push(1_500_000, 2_100_000, &at(0), [true; 6], &mut out);
        assert_eq!((r.late, out.len()), (1, 0));
        // Restart: device clock at 0 again, output continues after the host pause.
        r.restart();
        r.push(0, 2_600_000, &at(0), [true; 6], &mut out);
        assert_eq!(r.restarts, 1);
        assert!(
            out[0].time_us > 2_000_000 + 500_000 - 1,
            "{}",
            out[0].time_us
        );
    }

    #[test]
    fn absent_sensors_are_not_interpolated() {
        let mut r = Resampler::new(60.0);
        let mut out = Vec::new();
        let mut present = [true; 6];
        r.push(0, 0, &frame_at(0.0), present, &mut out);
        present[3] = false;
        r.push(20_000, 20_000, &frame_at(1.0), present, &mut out);
        let f = out.last().copied().unwrap();
        assert!(!f.present[3] && f.present[0]);
        // frame 1 at 16 667 µs: present sensors interpolated, the absent one held at the new value
        assert!((f.frame.acceleration[0].x - 0.8333).abs() < 1e-3);
        assert_eq!(f.frame.acceleration[3].x, 1.0);
    }

    #[test]
    fn auto_calibration_needs_a_still_second_of_all_sensors() {
        let body = Body::default();
        let mut a = AutoCalibrator::new(CalibrationPose::TPose, 60.0, 1.0);
        let mut t = 0;
        let mut f = |angle: f32, present: [bool; 6]| {
            t += 16_667;
            RawFrame {
                time_us: t,
                frame: frame_at(angle),
                present,
            }
        };
        // Moving: no calibration.
        for k in 0..120 {
            assert!(a.push(&f(k as f32 * 0.05, [true; 6]), &body).is_none());
        }
        assert!(a.last_worst.is_some());
        // Still but one sensor missing halfway: the window restarts.
        for k in 0..80 {
            let mut p = [true; 6];
            p[4] = k != 40;
            assert!(a.push(&f(0.3, p), &body).is_none());
        }
        let mut got = None;
        for _ in 0..60 {
            got = got.or(a.push(&f(0.3, [true; 6]), &body));
        }
        let c = got.expect("a still second calibrates");
        assert_eq!(c.pose, CalibrationPose::TPose);
        // frame_at's pelvis axis +z is rotated by 0.3 rad about y: the heading undoes it.
        assert!((c.heading_yaw + 0.3).abs() < 1e-4, "{}", c.heading_yaw);
    }
}
