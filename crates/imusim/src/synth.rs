//! Clean IMU synthesis: `(body, poses, fps) => per-sensor orientation, free acceleration, raw
//! accelerometer, gyroscope`.
//!
//! # Maths
//!
//! - **Orientation** of sensor `i` (sensor frame → world): `q_i = q_seg · q_mount`, the global
//!   rotation of the sensor's segment times its mounting rotation (FIELD.md, "Synthesising IMU
//!   readings"; `GlobalPose::sensor_orientation`).
//! - **Free acceleration** (world frame, gravity removed, m/s²): the second difference of the sensor
//!   site's global position, TransPose (Yi et al., SIGGRAPH 2021), appendix C:
//!   `a(t) = (p(t-n) + p(t+n) - 2 p(t)) / (n dt)²`, with `n = 4` at 60 Hz because it "produces
//!   accelerations most similar to real sensor measurements". At other frame rates we keep the same
//!   time window (`n = round(4 · fps / 60)`, at least 1). Near the ends `n` shrinks to
//!   `min(n, t, N-1-t)` so the stencil stays centred; the very first and last frames (where it is
//!   0) get zero acceleration. FIELD.md describes TransPose as using n = 1 near the ends; we let n
//!   grow back one frame at a time instead, which keeps the smoothing continuous.
//!   The stencil is exact for quadratic motion and, for a sinusoid of angular frequency `w`, scales
//!   the amplitude by `sinc²(w n dt / 2)` (a low-pass: with n = 4 at 60 Hz the gain is 0.5 at
//!   about 6.6 Hz).
//! - **Raw accelerometer** (sensor frame, with gravity): an accelerometer measures specific force,
//!   `f = R^T (a + g · up)`, so a sensor at rest reads `+9.81 m/s²` along its own up axis
//!   (specific force, as in any strapdown text, e.g. Titterton & Weston, *Strapdown Inertial
//!   Navigation Technology*, 2nd ed., 2004).
//! - **Gyroscope** (sensor frame, rad/s): central difference on SO(3),
//!   `ω(t) = Log(q(t-1)^{-1} q(t+1)) / (2 dt)`, one-sided at the ends (Solà, Deray & Atchuthan,
//!   *A micro Lie theory for state estimation in robotics*, 2018, the "right minus" operator). The right
//!   difference gives the body-frame (sensor-frame) rate, which is what a strapdown gyro measures;
//!   it is exact for a constant rate.
//!
//! The per-track functions ([`second_difference`], [`angular_velocity`], [`specific_force`],
//! [`synthesize_track`]) take any up vector, so the same code synthesises BROAD (ENU, z-up) for the
//! validation and our y-up bodies for training.
use glam::{Quat, Vec3};
use simucap_body::{forward_kinematics, Body, Pose, NUM_SENSORS};
use std::collections::VecDeque;

/// Standard gravity magnitude used throughout, m/s².
pub const GRAVITY: f32 = 9.81;
/// The project's world up axis (y-up, see `simucap_body`).
pub const UP: Vec3 = Vec3::Y;
/// Second-difference half-window at 60 Hz (TransPose appendix C).
pub const N_AT_60HZ: usize = 4;

/// One frame of synthesised IMU readings for the six sensors, in [`simucap_body::Sensor`] order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuFrame {
    /// Sensor orientation, sensor frame → world (y-up).
    pub ori: [Quat; NUM_SENSORS],
    /// Free acceleration, world frame, gravity removed, m/s².
    pub free_acc: [Vec3; NUM_SENSORS],
    /// Accelerometer reading (specific force), sensor frame, includes gravity, m/s².
    pub raw_acc: [Vec3; NUM_SENSORS],
    /// Gyroscope reading, sensor frame, rad/s.
    pub gyro: [Vec3; NUM_SENSORS],
    /// `false` where the sample is missing (dropout); the other fields then hold the last valid
    /// sample.
    pub valid: [bool; NUM_SENSORS],
}

/// Synthesis settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SynthConfig {
    /// Second-difference half-window, frames.
    pub n: usize,
    /// Gravity magnitude, m/s².
    pub gravity: f32,
    /// World up axis (unit).
    pub up: Vec3,
}

impl SynthConfig {
    /// TransPose's setting scaled to `fps`: `n = max(1, round(4 fps / 60))`, g = 9.81, y-up.
    pub fn for_fps(fps: f32) -> Self {
        SynthConfig {
            n: default_n(fps),
            gravity: GRAVITY,
            up: UP,
        }
    }
}

/// `n = max(1, round(4 · fps / 60))`: the same 67 ms half-window as n = 4 at 60 Hz.
pub fn default_n(fps: f32) -> usize {
    let n = (N_AT_60HZ as f32 * fps / 60.0).round();
    if n.is_finite() && n >= 1.0 {
        n as usize
    } else {
        1
    }
}

/// The half-window actually used at frame `t` of `len` frames: `min(n, t, len-1-t)`.
#[inline]
pub fn effective_n(n: usize, t: usize, len: usize) -> usize {
    n.min(t).min(len.saturating_sub(1).saturating_sub(t))
}

/// Second difference `(p(t-m) + p(t+m) - 2 p(t)) / (m dt)²` with `m = effective_n(n, t, len)`;
/// zero where `m = 0` (a single frame).
pub fn second_difference(p: &[Vec3], dt: f32, n: usize) -> Vec<Vec3> {
    (0..p.len())
        .map(|t| second_difference_at(p, t, dt, n))
        .collect()
}

fn second_difference_at(p: &[Vec3], t: usize, dt: f32, n: usize) -> Vec3 {
    let m = effective_n(n, t, p.len());
    if m == 0 {
        return Vec3::ZERO;
    }
    let h = m as f32 * dt;
    (p[t - m] + p[t + m] - 2.0 * p[t]) / (h * h)
}

/// `Log(a^{-1} b)` as a rotation vector (shortest path), radians.
#[inline]
pub fn rotation_vector_between(a: Quat, b: Quat) -> Vec3 {
    let mut d = a.inverse() * b;
    if d.w < 0.0 {
        d = -d;
    }
    d.normalize().to_scaled_axis()
}

/// Body-frame angular velocity by the SO(3) central difference (one-sided at the ends), rad/s.
pub fn angular_velocity(q: &[Quat], dt: f32) -> Vec<Vec3> {
    (0..q.len())
        .map(|t| angular_velocity_at(q, t, dt))
        .collect()
}

fn angular_velocity_at(q: &[Quat], t: usize, dt: f32) -> Vec3 {
    let len = q.len();
    if len < 2 {
        return Vec3::ZERO;
    }
    let (a, b) = (t.saturating_sub(1), (t + 1).min(len - 1));
    rotation_vector_between(q[a], q[b]) / ((b - a) as f32 * dt)
}

/// Specific force in the sensor frame: `R^T (a + g · up)`.
#[inline]
pub fn specific_force(ori: Quat, free_acc: Vec3, gravity: f32, up: Vec3) -> Vec3 {
    ori.inverse() * (free_acc + gravity * up)
}

/// Synthesised readings of one rigid sensor track.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackSample {
    pub free_acc: Vec3,
    pub raw_acc: Vec3,
    pub gyro: Vec3,
}

/// Synthesise one sensor from its global orientations (sensor → world) and positions (same
/// length; extra samples of the longer slice are ignored).
pub fn synthesize_track(
    ori: &[Quat],
    pos: &[Vec3],
    dt: f32,
    cfg: &SynthConfig,
) -> Vec<TrackSample> {
    let len = ori.len().min(pos.len());
    let (ori, pos) = (&ori[..len], &pos[..len]);
    (0..len)
        .map(|t| {
            let free_acc = second_difference_at(pos, t, dt, cfg.n);
            TrackSample {
                free_acc,
                raw_acc: specific_force(ori[t], free_acc, cfg.gravity, cfg.up),
                gyro: angular_velocity_at(ori, t, dt),
            }
        })
        .collect()
}

/// Per-frame sensor orientations and positions from forward kinematics.
pub fn sensor_tracks(
    body: &Body,
    poses: &[Pose],
) -> (Vec<[Quat; NUM_SENSORS]>, Vec<[Vec3; NUM_SENSORS]>) {
    poses.iter().map(|pose| sensor_state(body, pose)).unzip()
}

fn sensor_state(body: &Body, pose: &Pose) -> ([Quat; NUM_SENSORS], [Vec3; NUM_SENSORS]) {
    let g = forward_kinematics(body, pose);
    (
        body.sensors.map(|s| g.sensor_orientation(&s)),
        body.sensors.map(|s| g.sensor_position(&s)),
    )
}

/// Clean synthesis at `fps` with TransPose's n (4 at 60 Hz), g = 9.81, y-up.
pub fn synthesize(body: &Body, poses: &[Pose], fps: f32) -> Vec<ImuFrame> {
    synthesize_with(body, poses, fps, &SynthConfig::for_fps(fps))
}

/// Clean synthesis with explicit settings.
pub fn synthesize_with(body: &Body, poses: &[Pose], fps: f32, cfg: &SynthConfig) -> Vec<ImuFrame> {
    let (ori, pos) = sensor_tracks(body, poses);
    let dt = 1.0 / fps;
    (0..ori.len())
        .map(|t| frame_at(&ori, &pos, t, 0, ori.len(), dt, cfg))
        .collect()
}

/// The frame at global index `t` from a window of tracks whose first element is global index
/// `first`, in a sequence of `len` frames (the window must hold `t ± effective_n` and `t ± 1`).
fn frame_at(
    ori: &[[Quat; NUM_SENSORS]],
    pos: &[[Vec3; NUM_SENSORS]],
    t: usize,
    first: usize,
    len: usize,
    dt: f32,
    cfg: &SynthConfig,
) -> ImuFrame {
    let m = effective_n(cfg.n, t, len);
    let (a, b) = (t.saturating_sub(1), (t + 1).min(len.saturating_sub(1)));
    let mut f = ImuFrame {
        ori: ori[t - first],
        free_acc: [Vec3::ZERO; NUM_SENSORS],
        raw_acc: [Vec3::ZERO; NUM_SENSORS],
        gyro: [Vec3::ZERO; NUM_SENSORS],
        valid: [true; NUM_SENSORS],
    };
    for i in 0..NUM_SENSORS {
        if m > 0 {
            let h = m as f32 * dt;
            f.free_acc[i] =
                (pos[t - m - first][i] + pos[t + m - first][i] - 2.0 * pos[t - first][i]) / (h * h);
        }
        f.raw_acc[i] = specific_force(f.ori[i], f.free_acc[i], cfg.gravity, cfg.up);
        if b > a {
            f.gyro[i] = rotation_vector_between(ori[a - first][i], ori[b - first][i])
                / ((b - a) as f32 * dt);
        }
    }
    f
}

/// Streaming synthesis for a live simulated device: push poses one at a time; frame `t` comes out
/// once pose `t + n` has arrived (a delay of `n` frames, 4 at 60 Hz = 67 ms); [`finish`] flushes the
/// last `n` frames with the shrunk stencil. The output equals [`synthesize_with`] on the whole
/// sequence, frame for frame, except that the *first* frames use the shrunk stencil
/// `min(n, t)` exactly as the batch form does, and the stream does not know its end until
/// [`finish`].
///
/// [`finish`]: StreamingSynth::finish
#[derive(Clone, Debug)]
pub struct StreamingSynth {
    body: Body,
    cfg: SynthConfig,
    dt: f32,
    /// Window of sensor states, global indices `first ..= first + len - 1`.
    ori: VecDeque<[Quat; NUM_SENSORS]>,
    pos: VecDeque<[Vec3; NUM_SENSORS]>,
    first: usize,
    /// Number of poses pushed.
    pushed: usize,
    /// Next frame index to emit.
    next: usize,
}

impl StreamingSynth {
    /// TransPose settings for `fps`.
    pub fn new(body: Body, fps: f32) -> Self {
        Self::with_config(body, fps, SynthConfig::for_fps(fps))
    }

    pub fn with_config(body: Body, fps: f32, cfg: SynthConfig) -> Self {
        let cap = 2 * cfg.n.max(1) + 2;
        StreamingSynth {
            body,
            cfg,
            dt: 1.0 / fps,
            ori: VecDeque::with_capacity(cap),
            pos: VecDeque::with_capacity(cap),
            first: 0,
            pushed: 0,
            next: 0,
        }
    }

    /// Output delay in frames (= n).
    pub fn delay(&self) -> usize {
        self.cfg.n.max(1)
    }

    /// Push the next pose; returns the frame `pushed - 1 - n` once it is complete.
    pub fn push(&mut self, pose: &Pose) -> Option<ImuFrame> {
        let (o, p) = sensor_state(&self.body, pose);
        self.ori.push_back(o);
        self.pos.push_back(p);
        self.pushed += 1;
        let d = self.delay();
        if self.pushed > d {
            let t = self.next;
            // Not the end yet: pretend the sequence is infinitely long so the stencil is only
            // limited at the start (`len` large enough not to shrink `t + n`).
            let f = self.emit(t, usize::MAX);
            self.next += 1;
            self.trim();
            Some(f)
        } else {
            None
        }
    }

    /// End of the stream: the remaining frames, with the stencil shrunk at the end.
    pub fn finish(&mut self) -> Vec<ImuFrame> {
        let len = self.pushed;
        let mut out = Vec::with_capacity(len.saturating_sub(self.next));
        while self.next < len {
            out.push(self.emit(self.next, len));
            self.next += 1;
        }
        self.ori.clear();
        self.pos.clear();
        self.first = self.pushed;
        out
    }

    fn emit(&mut self, t: usize, len: usize) -> ImuFrame {
        // `make_contiguous` only moves elements when the ring has wrapped (no allocation).
        let o = self.ori.make_contiguous();
        let o: &[_] = o;
        let (dt, first, cfg) = (self.dt, self.first, self.cfg);
        let p = self.pos.make_contiguous();
        frame_at(o, p, t, first, len, dt, &cfg)
    }

    /// Drop states no future frame needs (frame `next` needs `next - n` and `next - 1`).
    fn trim(&mut self) {
        let keep_from = self.next.saturating_sub(self.delay());
        while self.first < keep_from {
            self.ori.pop_front();
            self.pos.pop_front();
            self.first += 1;
        }
    }
}
