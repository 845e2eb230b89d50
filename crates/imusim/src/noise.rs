//! A seeded, realistic noise model: `(clean frames, fps, seed) => frames as a real device would
//! report them`.
//!
//! # The error model, per sensor (all draws from one seeded ChaCha8 stream per sensor)
//!
//! ```text
//! per sequence:  q_m   = Exp(θ_m · u)               mounting error, θ_m ~ N(0, mounting_std), u uniform
//!                q_cal = Rz_up(ψ_c) · R_h(θ_t)      calibration error: heading ψ_c ~ N(0, cal_heading_std),
//!                                                   tilt θ_t ~ N(0, cal_tilt_std) about a random horizontal axis
//!                b_a(0) ~ N(0, acc_bias_init), b_g(0) ~ N(0, gyro_bias_init)   per axis (turn-on bias)
//! per frame k:   q_true = q · q_m,  f_true = q_m⁻¹ f,  ω_true = q_m⁻¹ ω      the sensor sits rotated on the segment
//!                b(k+1) = b(k) + σ_bw √dt · N(0, I)                          bias random walk (acc, gyro)
//!                g_a(k+1) = φ_a g_a(k) + σ_ga √(1−φ_a²) N(0, I), φ = exp(−dt/τ)   synthesis gap (Gauss–Markov)
//!                f_meas = f_true + b_a + g_a + σ_a √fps · N(0, I)            white noise: density × √bandwidth
//!                ω_meas = ω_true + b_g + g_g + σ_g √fps · N(0, I)
//!                ψ(k+1) = ψ(k) + σ_ψ √dt · N(0, 1)                           heading drift of the on-board fusion
//!                q_est  = Rz_up(ψ) · q_cal · q_true                          what the device reports
//!                a_free = q_est · f_meas − g · up                            the device's free acceleration
//! dropouts:      a burst starts with probability dropout_rate · dt per frame; it lasts 1..=dropout_max_frames
//!                frames (uniform); during it `valid = false` and the last valid sample is held.
//! ```
//!
//! White noise is given as a density (unit/√Hz), so the per-sample standard deviation of a
//! sample averaged over one frame is `density · √fps` (IEEE Std 952-1997: angle / velocity random
//! walk). Random walks are given as `unit/√s`. The free acceleration is recomputed from the
//! noisy specific force and the erroneous orientation, which is how a device with on-board fusion
//! produces it (so a tilt error leaks `g · sin θ` of gravity into it, as it does on real devices).
//!
//! The magnitudes in [`NoiseModel::default`] and where each comes from are documented on the
//! fields and in the crate README (fitted on BROAD where BROAD can measure them).
use crate::synth::{ImuFrame, GRAVITY, UP};
use glam::{Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use simucap_body::NUM_SENSORS;

/// Sensor error magnitudes. See the module docs for the model and [`NoiseModel::default`] for the
/// fitted values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseModel {
    /// Accelerometer white-noise density, m/s²/√Hz.
    pub acc_white: f32,
    /// Gyroscope white-noise density, rad/s/√Hz.
    pub gyro_white: f32,
    /// Accelerometer turn-on bias, standard deviation per axis, m/s².
    pub acc_bias_init: f32,
    /// Gyroscope turn-on bias, standard deviation per axis, rad/s.
    pub gyro_bias_init: f32,
    /// Accelerometer bias random walk, m/s²/√s.
    pub acc_bias_walk: f32,
    /// Gyroscope bias random walk, rad/s/√s.
    pub gyro_bias_walk: f32,
    /// Synthesis gap (what separates synthesised from measured readings beyond sensor noise:
    /// bandwidth, timing and reference error): a first-order Gauss–Markov process per axis on the
    /// accelerometer, stationary standard deviation m/s², ...
    pub acc_gap_std: f32,
    /// ... and its correlation time, s.
    pub acc_gap_tau: f32,
    /// The same on the gyroscope, rad/s ...
    pub gyro_gap_std: f32,
    /// ... and s.
    pub gyro_gap_tau: f32,
    /// Mounting error: standard deviation of the angle of a fixed random rotation per sequence, rad.
    pub mounting_std: f32,
    /// Calibration heading error, standard deviation, rad.
    pub cal_heading_std: f32,
    /// Calibration tilt error, standard deviation, rad.
    pub cal_tilt_std: f32,
    /// Heading random walk of the reported orientation, rad/√s.
    pub heading_walk: f32,
    /// Dropout bursts started per second per sensor.
    pub dropout_rate: f32,
    /// Longest dropout burst, frames.
    pub dropout_max_frames: u32,
    /// Gravity magnitude, m/s² (for recomputing free acceleration).
    pub gravity: f32,
    /// World up axis.
    pub up: Vec3,
}

impl NoiseModel {
    /// No error at all (apply is then the identity on valid frames).
    pub fn none() -> Self {
        NoiseModel {
            acc_white: 0.0,
            gyro_white: 0.0,
            acc_bias_init: 0.0,
            gyro_bias_init: 0.0,
            acc_bias_walk: 0.0,
            gyro_bias_walk: 0.0,
            acc_gap_std: 0.0,
            acc_gap_tau: 0.0,
            gyro_gap_std: 0.0,
            gyro_gap_tau: 0.0,
            mounting_std: 0.0,
            cal_heading_std: 0.0,
            cal_tilt_std: 0.0,
            heading_walk: 0.0,
            dropout_rate: 0.0,
            dropout_max_frames: 0,
            gravity: GRAVITY,
            up: UP,
        }
    }

    /// Apply the model to a whole sequence.
    pub fn apply(&self, frames: &[ImuFrame], fps: f32, seed: u64) -> Vec<ImuFrame> {
        let mut st = self.start(fps, seed);
        frames.iter().map(|f| st.apply_frame(f)).collect()
    }

    /// Start a noise stream (for streaming use; [`NoiseModel::apply`] is this applied to each frame).
    pub fn start(&self, fps: f32, seed: u64) -> NoiseState {
        let sensors = std::array::from_fn(|i| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64 + 1);
            let mount = random_rotation(&mut rng, self.mounting_std);
            let heading = Quat::from_axis_angle(self.up, normal(&mut rng) * self.cal_heading_std);
            let tilt_axis = random_horizontal_axis(&mut rng, self.up);
            let tilt = Quat::from_axis_angle(tilt_axis, normal(&mut rng) * self.cal_tilt_std);
            let acc_bias = normal3(&mut rng) * self.acc_bias_init;
            let gyro_bias = normal3(&mut rng) * self.gyro_bias_init;
            // Gauss–Markov states start in their stationary distribution.
            let acc_gap = normal3(&mut rng) * self.acc_gap_std;
            let gyro_gap = normal3(&mut rng) * self.gyro_gap_std;
            SensorNoise {
                rng,
                acc_gap,
                gyro_gap,
                mount,
                cal: heading * tilt,
                acc_bias,
                gyro_bias,
                heading: 0.0,
                dropout_left: 0,
                last: None,
            }
        });
        NoiseState {
            model: *self,
            fps,
            sensors,
        }
    }
}

/// Running state of [`NoiseModel`] for one sequence (biases, heading drift, dropouts).
#[derive(Clone, Debug)]
pub struct NoiseState {
    model: NoiseModel,
    fps: f32,
    sensors: [SensorNoise; NUM_SENSORS],
}

#[derive(Clone, Debug)]
struct SensorNoise {
    rng: ChaCha8Rng,
    acc_gap: Vec3,
    gyro_gap: Vec3,
    mount: Quat,
    cal: Quat,
    acc_bias: Vec3,
    gyro_bias: Vec3,
    heading: f32,
    dropout_left: u32,
    /// Last valid (ori, free_acc, raw_acc, gyro).
    last: Option<(Quat, Vec3, Vec3, Vec3)>,
}

impl NoiseState {
    /// The fixed per-sequence mounting error of sensor `i` (sensor → segment), for tests and logs.
    pub fn mounting(&self, i: usize) -> Option<Quat> {
        self.sensors.get(i).map(|s| s.mount)
    }

    /// Noisy version of the next clean frame.
    pub fn apply_frame(&mut self, clean: &ImuFrame) -> ImuFrame {
        let m = &self.model;
        let dt = 1.0 / self.fps;
        let sdt = dt.sqrt();
        let sfps = self.fps.sqrt();
        let mut out = *clean;
        for (i, s) in self.sensors.iter_mut().enumerate() {
            let q_true = clean.ori[i] * s.mount;
            let f_true = s.mount.inverse() * clean.raw_acc[i];
            let w_true = s.mount.inverse() * clean.gyro[i];
            s.acc_bias += normal3(&mut s.rng) * (m.acc_bias_walk * sdt);
            s.gyro_bias += normal3(&mut s.rng) * (m.gyro_bias_walk * sdt);
            s.acc_gap = gauss_markov(&mut s.rng, s.acc_gap, m.acc_gap_std, m.acc_gap_tau, dt);
            s.gyro_gap = gauss_markov(&mut s.rng, s.gyro_gap, m.gyro_gap_std, m.gyro_gap_tau, dt);
            let f = f_true + s.acc_bias + s.acc_gap + normal3(&mut s.rng) * (m.acc_white * sfps);
            let w = w_true + s.gyro_bias + s.gyro_gap + normal3(&mut s.rng) * (m.gyro_white * sfps);
            s.heading += normal(&mut s.rng) * (m.heading_walk * sdt);
            let q_est = (Quat::from_axis_angle(m.up, s.heading) * s.cal * q_true).normalize();
            let free = q_est * f - m.gravity * m.up;

            // Dropouts: decide after drawing the noise so the noise stream does not depend on them.
            let u: f32 = s.rng.random();
            if s.dropout_left == 0 && m.dropout_max_frames > 0 && u < m.dropout_rate * dt {
                s.dropout_left = s.rng.random_range(1..=m.dropout_max_frames);
            }
            let valid = clean.valid[i] && s.dropout_left == 0;
            s.dropout_left = s.dropout_left.saturating_sub(1);
            let sample = if valid {
                s.last = Some((q_est, free, f, w));
                (q_est, free, f, w)
            } else {
                s.last.unwrap_or((q_est, free, f, w))
            };
            out.ori[i] = sample.0;
            out.free_acc[i] = sample.1;
            out.raw_acc[i] = sample.2;
            out.gyro[i] = sample.3;
            out.valid[i] = valid;
        }
        out
    }
}

/// First-order Gauss–Markov step, `x' = φ x + σ √(1 − φ²) ν`, `φ = exp(−dt/τ)` (exact
/// discretisation of the Ornstein–Uhlenbeck process; Maybeck, *Stochastic Models, Estimation and
/// Control*, vol. 1, 1979). τ ≤ 0 gives white noise of std σ.
fn gauss_markov(rng: &mut ChaCha8Rng, x: Vec3, std: f32, tau: f32, dt: f32) -> Vec3 {
    let phi = if tau > 0.0 { (-dt / tau).exp() } else { 0.0 };
    x * phi + normal3(rng) * (std * (1.0 - phi * phi).max(0.0).sqrt())
}

fn normal(rng: &mut ChaCha8Rng) -> f32 {
    StandardNormal.sample(rng)
}

fn normal3(rng: &mut ChaCha8Rng) -> Vec3 {
    Vec3::new(normal(rng), normal(rng), normal(rng))
}

/// Rotation about a uniformly random axis by an angle ~ N(0, std).
fn random_rotation(rng: &mut ChaCha8Rng, std: f32) -> Quat {
    let axis = normal3(rng).try_normalize().unwrap_or(Vec3::X);
    Quat::from_axis_angle(axis, normal(rng) * std)
}

fn random_horizontal_axis(rng: &mut ChaCha8Rng, up: Vec3) -> Vec3 {
    let v = normal3(rng);
    (v - v.dot(up) * up)
        .try_normalize()
        .unwrap_or_else(|| up.any_orthonormal_vector())
}

impl Default for NoiseModel {
    /// Magnitudes fitted on BROAD (one myon aktos-t IMU against OptiTrack; 8 trials, 25 min) by
    /// `cargo run -p simucap-imusim --release --example broad_validate` (table in the README,
    /// "Fitted magnitudes"), except where marked ASSUMED (BROAD cannot measure those: one rigid
    /// case, no body, no on-board fusion, no radio).
    fn default() -> Self {
        NoiseModel {
            // Allan deviation on the rest phases, median of σ(τ)·√τ for τ in 0.1–1 s over
            // 8 trials × 3 axes: 1.045e-4 rad/s/√Hz (0.006 °/s/√Hz) and 2.889e-3 m/s²/√Hz.
            gyro_white: 1.045e-4,
            acc_white: 2.889e-3,
            // RMS per axis of the rest-phase means: gyro 4.0e-3 rad/s (a bias measured without
            // any reference); acc 6.1e-2 m/s² is an upper bound (it also holds the
            // optical-to-IMU tilt error projected onto gravity).
            gyro_bias_init: 4.0e-3,
            acc_bias_init: 6.1e-2,
            // First vs last rest phase (~110–150 s apart), √(mean Δb² / Δt): gyro 5.6e-6
            // rad/s/√s; acc 7.4e-4 m/s²/√s (upper bound, same caveat as above).
            gyro_bias_walk: 5.6e-6,
            acc_bias_walk: 7.4e-4,
            // 60 Hz residual measured − synthesised (n = 4) on the movement frames of the 5
            // undisturbed trials, trial bias removed, minus (in quadrature) the same residual at
            // rest: acc 1.091 m/s², gyro 0.116 rad/s per axis; lag-1 autocorrelation 0.674 and
            // 0.514 → τ = −(1/60 s)/ln ρ₁ = 42.2 ms and 25.1 ms. An upper bound of the synthesis
            // gap: it includes the optical reference's error in motion and, for fast motion,
            // mostly the high-frequency content that the n = 4 stencil smooths away (README).
            // [`NoiseModel::sensor_only`] leaves it out.
            acc_gap_std: 1.091,
            acc_gap_tau: 0.0422,
            gyro_gap_std: 0.116,
            gyro_gap_tau: 0.0251,
            // ASSUMED: strap mounting is repeatable to a few degrees after a T-pose calibration;
            // 5° per-sequence standard deviation (the Wahba fit on BROAD gives 0.1–0.4° for the
            // sensor in its own rigid case, which is not the same thing).
            mounting_std: 5f32.to_radians(),
            // ASSUMED: heading from a "face forward" calibration 3°, tilt from gravity 1°.
            cal_heading_std: 3f32.to_radians(),
            cal_tilt_std: 1f32.to_radians(),
            // Heading drift of gyro-only integration (bias from the first rest phase) against the
            // optical reference, √(mean ψ_end² / T) over the 5 undisturbed trials (1.0–4.7° in
            // 106–122 s): 4.9e-3 rad/√s (0.28 °/√s). A magnetometer-free (6-axis) fusion drifts
            // like this in heading; with a magnetometer in a clean field it drifts less. The drift
            // grows with the amount of rotation (gyro scale error): the fast combined trial 30
            // drifted 16.7° in 114 s.
            heading_walk: 4.9e-3,
            // ASSUMED: one short radio dropout (≤ 6 frames = 0.1 s at 60 Hz) per 20 s per sensor.
            dropout_rate: 0.05,
            dropout_max_frames: 6,
            gravity: GRAVITY,
            up: UP,
        }
    }
}

impl NoiseModel {
    /// [`NoiseModel::default`] without the synthesis-gap term (sensor errors only).
    pub fn sensor_only() -> Self {
        NoiseModel {
            acc_gap_std: 0.0,
            gyro_gap_std: 0.0,
            ..Self::default()
        }
    }
}
