//! The built-in performer as a simulated device: a [`SensorModel`] whose six sensors measure what
//! IMUs strapped to the procedural performer would (the main demo on a fresh machine).
//!
//! (device time t) => performer poses at [`SIM_FPS`] => `StreamingSynth` (orientation, free and raw
//! acceleration, gyroscope; TransPose second difference) => optional `NoiseModel` (seeded) =>
//! interpolated to `t` (slerp for orientation, linear for the vectors) => one `SampleRepr`.
//!
//! The synthesiser outputs a frame `n` frames after its pose was pushed (it needs future poses for
//! the centred second difference); the model simply runs the performer that far ahead of the
//! device clock, so the sample at `t` describes the motion at `t`. Sensors are in
//! `simucap_body::Sensor` order, world frame y-up (`WorldFrame::Simucap`), orientation sensor →
//! world. Dropouts of the noise model clear the sensor's valid bits.
use glam::{Quat, Vec3};
use simucap_body::{Body, NUM_SENSORS};
use simucap_imusim::{ImuFrame, NoiseModel, NoiseState, StreamingSynth};
use simucap_performer::Performer;
use simucap_transport::SensorModel;
use simucap_wire::{capability, fields, BodySite, HelloRepr, SampleRepr, SensorSample, WorldFrame};

/// Internal simulation rate of the performer and the synthesiser, Hz (the project's rate).
pub const SIM_FPS: f32 = 60.0;

/// Sites in `simucap_body::Sensor` order.
const SITES: [BodySite; NUM_SENSORS] = [
    BodySite::Pelvis,
    BodySite::LeftLowerLeg,
    BodySite::RightLowerLeg,
    BodySite::Head,
    BodySite::LeftForearm,
    BodySite::RightForearm,
];

/// The performer device model.
pub struct PerformerModel {
    device_id: u64,
    performer: Performer,
    synth: StreamingSynth,
    noise: Option<NoiseState>,
    /// Synthesised frames not yet passed by the device clock: (frame index, frame).
    frames: std::collections::VecDeque<(u64, ImuFrame)>,
    /// Index of the next frame the synthesiser will emit.
    next_index: u64,
}

impl std::fmt::Debug for PerformerModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PerformerModel")
            .field("device_id", &self.device_id)
            .field("activity", &self.performer.activity())
            .field("noisy", &self.noise.is_some())
            .finish()
    }
}

impl PerformerModel {
    /// A performer of `body`, script seed `seed`; `noise_seed` adds the default noise model.
    pub fn new(body: &Body, seed: u64, noise_seed: Option<u64>, device_id: u64) -> PerformerModel {
        PerformerModel {
            device_id,
            performer: Performer::new(body, seed),
            synth: StreamingSynth::new(body.clone(), SIM_FPS),
            noise: noise_seed.map(|s| NoiseModel::default().start(SIM_FPS, s)),
            frames: std::collections::VecDeque::new(),
            next_index: 0,
        }
    }

    /// The activity the performer is doing now (at the newest simulated frame).
    pub fn activity(&self) -> &'static str {
        self.performer.activity().name()
    }

    /// Synthesise until frame `k` exists.
    fn ensure(&mut self, k: u64) {
        while self.next_index <= k {
            let pose = self.performer.step(1.0 / SIM_FPS);
            if let Some(f) = self.synth.push(&pose) {
                let f = match &mut self.noise {
                    Some(n) => n.apply_frame(&f),
                    None => f,
                };
                self.frames.push_back((self.next_index, f));
                self.next_index += 1;
            }
        }
    }

    fn frame(&self, k: u64) -> Option<&ImuFrame> {
        let first = self.frames.front()?.0;
        self.frames
            .get(usize::try_from(k.checked_sub(first)?).ok()?)
            .map(|(_, f)| f)
    }
}

impl SensorModel for PerformerModel {
    fn hello(&self) -> HelloRepr {
        let mut h = HelloRepr {
            fw_major: 0,
            fw_minor: 1,
            fw_patch: 0,
            device_id: self.device_id,
            sample_rate_hz: 0,
            capabilities: capability::ORIENTATION
                | capability::FREE_ACC
                | capability::RAW_ACC
                | capability::GYRO
                | capability::STATUS
                | capability::SET_RATE,
            world_frame: WorldFrame::Simucap,
            sensor_count: NUM_SENSORS as u8,
            ..HelloRepr::default()
        };
        h.sites[..NUM_SENSORS].copy_from_slice(&SITES);
        h.set_name(b"simucap built-in performer");
        h
    }

    fn sample(&mut self, t_us: u64) -> SampleRepr {
        let fields = fields::ORIENTATION | fields::FREE_ACC | fields::RAW_ACC | fields::GYRO;
        // Frame position of t; interpolate between frames k and k + 1.
        let x = t_us as f64 * 1e-6 * f64::from(SIM_FPS);
        let k = x.floor() as u64;
        let w = (x - k as f64) as f32;
        self.ensure(k + 1);
        // Drop frames the clock has passed.
        while self.frames.front().is_some_and(|(i, _)| *i < k) {
            self.frames.pop_front();
        }
        let mut s = SampleRepr::new(t_us, NUM_SENSORS as u8, fields);
        let (Some(a), Some(b)) = (self.frame(k).copied(), self.frame(k + 1).copied()) else {
            return s; // cannot happen after `ensure`; an all-invalid sample is the safe answer
        };
        for i in 0..NUM_SENSORS {
            let valid = a.valid[i] && b.valid[i];
            let q: Quat = a.ori[i].slerp(b.ori[i], w).normalize();
            let lerp = |u: Vec3, v: Vec3| (u + (v - u) * w).to_array();
            if let Some(sensor) = s.sensors.get_mut(i) {
                *sensor = SensorSample {
                    valid: if valid { fields } else { 0 },
                    error: false,
                    orientation: [q.w, q.x, q.y, q.z],
                    free_acc: lerp(a.free_acc[i], b.free_acc[i]),
                    raw_acc: lerp(a.raw_acc[i], b.raw_acc[i]),
                    gyro: lerp(a.gyro[i], b.gyro[i]),
                    mag: [0.0; 3],
                };
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use simucap_imusim::synthesize;

    #[test]
    fn samples_match_batch_synthesis_at_frame_times() {
        let body = Body::default();
        let mut m = PerformerModel::new(&body, 3, None, 1);
        let poses = simucap_performer::generate(&body, 3, 5.0, SIM_FPS);
        let batch = synthesize(&body, &poses, SIM_FPS);
        for k in [0usize, 1, 10, 100, 200] {
            let t_us = (k as f64 / f64::from(SIM_FPS) * 1e6).round() as u64;
            let s = m.sample(t_us);
            let q = s.sensors[4].orientation;
            let q = Quat::from_xyzw(q[1], q[2], q[3], q[0]);
            assert!(q.dot(batch[k].ori[4]).abs() > 1.0 - 1e-4, "frame {k}");
            // Interior frames: the streaming stencil equals the batch one.
            if k >= 4 {
                let acc = Vec3::from_array(s.sensors[1].free_acc);
                assert!(
                    (acc - batch[k].free_acc[1]).length() < 1e-2,
                    "frame {k}: {acc} vs {}",
                    batch[k].free_acc[1]
                );
            }
            assert_eq!(
                s.sensors[0].valid,
                fields::ORIENTATION | fields::FREE_ACC | fields::RAW_ACC | fields::GYRO
            );
        }
        let h = m.hello();
        assert_eq!(h.sensor_count, 6);
        assert_eq!(h.world_frame, WorldFrame::Simucap);
    }

    #[test]
    fn at_rest_in_tpose_the_accelerometer_reads_gravity() {
        let mut m = PerformerModel::new(&Body::default(), 1, None, 1);
        let s = m.sample(500_000); // 0.5 s: still in the T-pose
        let raw = Vec3::from_array(s.sensors[0].raw_acc);
        assert!((raw - Vec3::new(0.0, 9.81, 0.0)).length() < 0.05, "{raw}");
    }

    #[test]
    fn noisy_model_is_deterministic() {
        let body = Body::default();
        let mut a = PerformerModel::new(&body, 2, Some(5), 1);
        let mut b = PerformerModel::new(&body, 2, Some(5), 1);
        for i in 0..200u64 {
            assert_eq!(a.sample(i * 10_000), b.sample(i * 10_000));
        }
    }
}
