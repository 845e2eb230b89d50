//! A simulated device: a sensor model encoded into real protocol bytes.
//!
//! [`SimDevice`] behaves like firmware (SPEC §6, §9): after power-on it sends Hello, then a Sample at
//! the configured rate and a Status once a second; it answers Ping (Pong), Get info (Hello),
//! Start / Stop / Set rate / Heading reset (Ack) when it has a back channel. Every frame is produced
//! by [`simucap_wire::encode_frame`] (COBS + delimiter), so a host cannot tell it from hardware.
//!
//! What the sensors measure comes from a [`SensorModel`]; [`DemoModel`] is a deterministic one.
//! Host time is an argument (`now_us`): the device clock is `now_us - power_on_us`, and the caller
//! decides whether time runs in real time (the CLI sleeps until [`SimDevice::next_due_us`]) or as
//! fast as possible (tests).
use glam::{Quat, Vec3};
use simucap_wire::{
    capability, encode_frame, fields, AckRepr, AckResult, BodySite, Event, HelloRepr, Message,
    PongRepr, SampleRepr, SensorSample, StatusRepr, StreamDecoder, WorldFrame, MAX_ENCODED_LEN,
    MAX_SENSORS,
};

use crate::Error;

/// What a simulated device's sensors measure. Keep implementations deterministic for a given
/// construction (seed), so simulated sessions are reproducible.
///
/// The device calls [`SensorModel::hello`] whenever it sends a Hello (it overwrites
/// `sample_rate_hz` with its current rate) and [`SensorModel::sample`] once per sample period with the
/// device time of that sample, in increasing order; `t_us` starts at 0 at power-on and restarts at 0
/// when the device is powered on again.
pub trait SensorModel {
    /// Device description: sensor count, body sites, name, capabilities, world frame.
    fn hello(&self) -> HelloRepr;
    /// All sensors at device time `t_us` (the device sets `timestamp_us` to `t_us`).
    fn sample(&mut self, t_us: u64) -> SampleRepr;
    /// Housekeeping at device time `t_us`; the default reports a full battery and no sensor errors.
    fn status(&mut self, t_us: u64) -> StatusRepr {
        let n = self.hello().sensor_count;
        StatusRepr {
            timestamp_us: t_us,
            battery_pct: 100,
            battery_mv: 4100,
            temperature_cdeg: 2500,
            dropped_samples: 0,
            sensor_count: n,
            sensor_errors: [0; MAX_SENSORS],
        }
    }
}

impl<M: SensorModel + ?Sized> SensorModel for Box<M> {
    fn hello(&self) -> HelloRepr {
        (**self).hello()
    }
    fn sample(&mut self, t_us: u64) -> SampleRepr {
        (**self).sample(t_us)
    }
    fn status(&mut self, t_us: u64) -> StatusRepr {
        (**self).status(t_us)
    }
}

/// A deterministic six-sensor model: each sensor turns at a constant rate about its own fixed axis,
/// and the whole body moves with a sinusoidal free acceleration (each sensor a different phase).
///
/// Sensors are in `simucap_body::Sensor` order (pelvis, left lower leg, right lower leg, head, left
/// forearm, right forearm). All five fields are consistent with one another: for a rotation about a
/// fixed axis `n` at rate `w`, `q(t) = (cos(wt/2), n sin(wt/2))` and the body-frame angular velocity
/// is `w n`; the accelerometer measures the specific force `R^T (a + g_up)` with `g_up = (0, 9.81, 0)`
/// (y up), the magnetometer `R^T m` for a fixed world field `m`.
#[derive(Debug, Clone)]
pub struct DemoModel {
    device_id: u64,
    /// Per sensor: rotation axis (unit) and rate, rad/s.
    spins: [(Vec3, f32); 6],
}

/// Standard gravity, m/s² (the accelerometer's reading at rest, pointing up).
const GRAVITY: f32 = 9.81;
/// The world magnetic field of the demo model, µT (y up; a horizontal north component and a vertical
/// one, roughly mid-latitude).
const WORLD_MAG: Vec3 = Vec3::new(0.0, -40.0, 20.0);
/// Free acceleration amplitude (m/s²) and frequency (Hz) of the demo motion.
const ACC_AMPLITUDE: f32 = 2.0;
const ACC_FREQ_HZ: f32 = 0.5;

impl DemoModel {
    /// The demo model; `device_id` goes into the Hello.
    pub fn new(device_id: u64) -> Self {
        let axes = [
            (Vec3::Y, 0.5),
            (Vec3::X, 1.0),
            (Vec3::X, -1.0),
            (Vec3::new(0.0, 1.0, 1.0).normalize(), 0.8),
            (Vec3::Z, 1.5),
            (Vec3::Z, -1.5),
        ];
        DemoModel {
            device_id,
            spins: axes,
        }
    }

    /// The sites of the six sensors, in `simucap_body::Sensor` order.
    pub const SITES: [BodySite; 6] = [
        BodySite::Pelvis,
        BodySite::LeftLowerLeg,
        BodySite::RightLowerLeg,
        BodySite::Head,
        BodySite::LeftForearm,
        BodySite::RightForearm,
    ];
}

impl Default for DemoModel {
    fn default() -> Self {
        Self::new(0x5349_4d55_4341_5031) // "SIMUCAP1"
    }
}

impl SensorModel for DemoModel {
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
                | capability::MAG
                | capability::STATUS
                | capability::SET_RATE,
            world_frame: WorldFrame::Simucap,
            sensor_count: 6,
            ..HelloRepr::default()
        };
        h.sites[..6].copy_from_slice(&Self::SITES);
        h.set_name(b"simucap demo device");
        h
    }

    fn sample(&mut self, t_us: u64) -> SampleRepr {
        let t = (t_us as f64 * 1e-6) as f32;
        let mut s = SampleRepr::new(t_us, 6, fields::ALL);
        for (i, (axis, rate)) in self.spins.iter().enumerate() {
            // Wrap the angle in f64 first so long sessions keep f32 precision.
            let angle = ((t_us as f64 * 1e-6 * *rate as f64) % std::f64::consts::TAU) as f32;
            let q = Quat::from_axis_angle(*axis, angle);
            let phase = i as f32 * std::f32::consts::FRAC_PI_3;
            let a = ACC_AMPLITUDE * (std::f32::consts::TAU * ACC_FREQ_HZ * t + phase).sin();
            let free_acc = Vec3::new(a, 0.5 * a, 0.0);
            let inv = q.inverse();
            let raw_acc = inv * (free_acc + Vec3::new(0.0, GRAVITY, 0.0));
            let gyro = *axis * *rate;
            let mag = inv * WORLD_MAG;
            if let Some(sensor) = s.sensors.get_mut(i) {
                *sensor = SensorSample {
                    valid: fields::ALL,
                    error: false,
                    orientation: [q.w, q.x, q.y, q.z],
                    free_acc: free_acc.to_array(),
                    raw_acc: raw_acc.to_array(),
                    gyro: gyro.to_array(),
                    mag: mag.to_array(),
                };
            }
        }
        s
    }
}

/// Highest rate [`SimDevice`] accepts (Set rate above it is answered `InvalidArgument`).
pub const MAX_SIM_RATE_HZ: u16 = 2000;

/// Counters of a [`SimDevice`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimStats {
    /// Frames emitted (all types).
    pub frames: u64,
    /// Sample frames emitted.
    pub samples: u64,
    /// Status frames emitted.
    pub statuses: u64,
    /// Hello frames emitted.
    pub hellos: u64,
    /// Commands received (valid frames of host → device types).
    pub commands: u64,
    /// Samples skipped because the caller fell more than a second behind.
    pub skipped_samples: u64,
}

/// A simulated device (see the module docs).
#[derive(Debug)]
pub struct SimDevice<M> {
    model: M,
    rate_hz: u16,
    streaming: bool,
    seq: u16,
    /// Host time of power-on; `None` before [`SimDevice::power_on`].
    power_on_us: Option<u64>,
    hello_pending: bool,
    /// Device time and sample index where the current rate took effect.
    epoch_us: u64,
    next_k: u64,
    next_status_us: u64,
    decoder: StreamDecoder,
    stats: SimStats,
}

impl<M: SensorModel> SimDevice<M> {
    /// A device that will stream `model` at `rate_hz` once powered on.
    pub fn new(model: M, rate_hz: u16) -> Result<Self, Error> {
        if rate_hz == 0 || rate_hz > MAX_SIM_RATE_HZ {
            return Err(Error::InvalidArgument(format!(
                "rate must be 1..={MAX_SIM_RATE_HZ} Hz, got {rate_hz}"
            )));
        }
        Ok(SimDevice {
            model,
            rate_hz,
            streaming: true,
            seq: 0,
            power_on_us: None,
            hello_pending: false,
            epoch_us: 0,
            next_k: 0,
            next_status_us: 0,
            decoder: StreamDecoder::new(),
            stats: SimStats::default(),
        })
    }

    /// Powers the device on (or resets it) at host time `now_us`: device time restarts at 0, the next
    /// frame is a Hello, streaming is on.
    pub fn power_on(&mut self, now_us: u64) {
        self.power_on_us = Some(now_us);
        self.hello_pending = true;
        self.streaming = true;
        self.epoch_us = 0;
        self.next_k = 0;
        self.next_status_us = 0;
        self.decoder.reset();
    }

    /// Whether [`SimDevice::power_on`] was called.
    pub fn is_on(&self) -> bool {
        self.power_on_us.is_some()
    }

    /// The current sample rate.
    pub fn rate_hz(&self) -> u16 {
        self.rate_hz
    }

    /// Whether samples are being sent (Stop turns it off, Start on).
    pub fn is_streaming(&self) -> bool {
        self.streaming
    }

    /// Counters.
    pub fn stats(&self) -> &SimStats {
        &self.stats
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }

    fn device_time(&self, now_us: u64) -> u64 {
        now_us.saturating_sub(self.power_on_us.unwrap_or(now_us))
    }

    fn sample_time(&self, k: u64) -> u64 {
        self.epoch_us + k * 1_000_000 / self.rate_hz as u64
    }

    /// Host time at which the next frame is due (`u64::MAX` when off or stopped with nothing due).
    pub fn next_due_us(&self) -> u64 {
        let Some(on) = self.power_on_us else {
            return u64::MAX;
        };
        if self.hello_pending {
            return on;
        }
        let status = on + self.next_status_us;
        if self.streaming {
            status.min(on + self.sample_time(self.next_k))
        } else {
            status
        }
    }

    fn emit(&mut self, msg: &Message, out: &mut dyn FnMut(&[u8])) -> Result<(), Error> {
        let mut buf = [0u8; MAX_ENCODED_LEN];
        let n = encode_frame(self.seq, msg, &mut buf)?;
        self.seq = self.seq.wrapping_add(1);
        self.stats.frames += 1;
        out(buf.get(..n).unwrap_or(&[]));
        Ok(())
    }

    fn hello_message(&self) -> Message {
        let mut h = self.model.hello();
        h.sample_rate_hz = self.rate_hz;
        Message::Hello(h)
    }

    /// Emits every frame due at host time `now_us`, each as one encoded frame (COBS + delimiter)
    /// passed to `out`. Does nothing before power-on.
    pub fn poll(&mut self, now_us: u64, mut out: impl FnMut(&[u8])) -> Result<(), Error> {
        if self.power_on_us.is_none() {
            return Ok(());
        }
        let t = self.device_time(now_us);
        if self.hello_pending {
            self.hello_pending = false;
            let hello = self.hello_message();
            self.emit(&hello, &mut out)?;
            self.stats.hellos += 1;
        }
        loop {
            let ts = self.sample_time(self.next_k);
            let sample_due = self.streaming && ts <= t;
            let status_due = self.next_status_us <= t;
            if !sample_due && !status_due {
                break;
            }
            if status_due && (!sample_due || self.next_status_us < ts) {
                let mut st = self.model.status(self.next_status_us);
                st.timestamp_us = self.next_status_us;
                st.dropped_samples = st
                    .dropped_samples
                    .saturating_add(u32::try_from(self.stats.skipped_samples).unwrap_or(u32::MAX));
                self.emit(&Message::Status(st), &mut out)?;
                self.stats.statuses += 1;
                self.next_status_us += 1_000_000;
                continue;
            }
            // More than a second behind (the caller stalled): skip, as firmware with a full FIFO would.
            if t - ts > 1_000_000 {
                let behind = (t - 1_000_000 - self.epoch_us) * self.rate_hz as u64 / 1_000_000;
                if behind > self.next_k {
                    self.stats.skipped_samples += behind - self.next_k;
                    self.next_k = behind;
                    continue;
                }
            }
            let mut s = self.model.sample(ts);
            s.timestamp_us = ts;
            self.emit(&Message::Sample(s), &mut out)?;
            self.stats.samples += 1;
            self.next_k += 1;
        }
        Ok(())
    }

    /// Handles bytes from the host (the back channel) at host time `now_us`: commands are decoded
    /// with the wire crate's stream decoder and answered through `out`. Device → host message types
    /// and undecodable bytes are ignored (a pty may echo our own output back).
    pub fn receive(
        &mut self,
        bytes: &[u8],
        now_us: u64,
        mut out: impl FnMut(&[u8]),
    ) -> Result<(), Error> {
        let mut commands: Vec<(u16, Message)> = Vec::new();
        self.decoder.push(bytes, |ev| {
            if let Event::Frame { seq, message, .. } = ev {
                if message.msg_type() >= 0x80 {
                    commands.push((seq, *message));
                }
            }
        });
        for (seq, cmd) in commands {
            self.stats.commands += 1;
            self.command(seq, &cmd, now_us, &mut out)?;
        }
        Ok(())
    }

    fn ack(
        &mut self,
        cmd: &Message,
        cmd_seq: u16,
        result: AckResult,
        out: &mut dyn FnMut(&[u8]),
    ) -> Result<(), Error> {
        let ack = Message::Ack(AckRepr {
            cmd_type: cmd.msg_type(),
            cmd_seq,
            result,
        });
        self.emit(&ack, out)
    }

    fn command(
        &mut self,
        seq: u16,
        cmd: &Message,
        now_us: u64,
        out: &mut dyn FnMut(&[u8]),
    ) -> Result<(), Error> {
        if self.power_on_us.is_none() {
            self.power_on(now_us);
        }
        let t = self.device_time(now_us);
        match *cmd {
            Message::Ping { host_time_us } => self.emit(
                &Message::Pong(PongRepr {
                    host_time_us,
                    device_time_us: t,
                }),
                out,
            ),
            Message::GetInfo => {
                let hello = self.hello_message();
                self.stats.hellos += 1;
                self.emit(&hello, out)
            }
            Message::Start => {
                if !self.streaming {
                    self.streaming = true;
                    self.restart_samples_at(t);
                }
                self.ack(cmd, seq, AckResult::Ok, out)
            }
            Message::Stop => {
                self.streaming = false;
                self.ack(cmd, seq, AckResult::Ok, out)
            }
            Message::SetRate { rate_hz } => {
                if rate_hz == 0 || rate_hz > MAX_SIM_RATE_HZ {
                    return self.ack(cmd, seq, AckResult::InvalidArgument, out);
                }
                self.rate_hz = rate_hz;
                self.restart_samples_at(t);
                self.ack(cmd, seq, AckResult::Ok, out)
            }
            // The demo device has no heading to reset and does not claim the capability.
            _ => self.ack(cmd, seq, AckResult::Unsupported, out),
        }
    }

    /// The next sample is at device time `t` (or later), then every period.
    fn restart_samples_at(&mut self, t: u64) {
        let last = if self.next_k > 0 {
            Some(self.sample_time(self.next_k - 1))
        } else {
            None
        };
        // Keep timestamps strictly increasing.
        self.epoch_us = match last {
            Some(l) if l >= t => l + 1,
            _ => t,
        };
        self.next_k = 0;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod tests {
    use super::*;
    use simucap_wire::{SeqOrder, StreamDecoder};

    fn collect<M: SensorModel>(dev: &mut SimDevice<M>, until_us: u64, step_us: u64) -> Vec<u8> {
        let mut bytes = Vec::new();
        let mut t = 0;
        while t <= until_us {
            dev.poll(t, |f| bytes.extend_from_slice(f)).unwrap();
            t += step_us;
        }
        bytes
    }

    fn decode(bytes: &[u8]) -> (Vec<Message>, simucap_wire::StreamStats) {
        let mut d = StreamDecoder::new();
        let mut msgs = Vec::new();
        d.push(bytes, |ev| {
            if let Event::Frame { message, order, .. } = ev {
                assert!(matches!(order, SeqOrder::First | SeqOrder::InOrder));
                msgs.push(*message);
            }
        });
        (msgs, *d.stats())
    }

    #[test]
    fn hello_first_then_samples_at_rate_and_status_each_second() {
        let mut dev = SimDevice::new(DemoModel::default(), 100).unwrap();
        dev.power_on(0);
        // 2.5 s of device time, polled irregularly.
        let bytes = collect(&mut dev, 2_500_000, 3_333);
        let (msgs, stats) = decode(&bytes);
        assert_eq!(stats.errors(), 0);
        assert!(
            matches!(msgs[0], Message::Hello(h) if h.sample_rate_hz == 100 && h.sensor_count == 6)
        );
        let samples: Vec<&SampleRepr> = msgs
            .iter()
            .filter_map(|m| {
                if let Message::Sample(s) = m {
                    Some(s)
                } else {
                    None
                }
            })
            .collect();
        // t = 0, 10 ms, ..., 2.49 s (2.5 s is not reached by the last poll at 2.4975 s).
        assert_eq!(samples.len(), 250);
        for (k, s) in samples.iter().enumerate() {
            assert_eq!(s.timestamp_us, k as u64 * 10_000);
        }
        let statuses = msgs
            .iter()
            .filter(|m| matches!(m, Message::Status(_)))
            .count();
        assert_eq!(statuses, 3); // t = 0, 1 s, 2 s
        assert_eq!(dev.stats().frames, msgs.len() as u64);
    }

    #[test]
    fn demo_values_are_consistent_and_survive_quantisation() {
        let mut m = DemoModel::default();
        let s = m.sample(1_234_567);
        for sensor in s.sensors() {
            let q = Quat::from_xyzw(
                sensor.orientation[1],
                sensor.orientation[2],
                sensor.orientation[3],
                sensor.orientation[0],
            );
            assert!((q.length() - 1.0).abs() < 1e-5);
            // |raw acc| = |free acc + g| (a rotation keeps length).
            let raw = Vec3::from_array(sensor.raw_acc);
            let free = Vec3::from_array(sensor.free_acc) + Vec3::new(0.0, GRAVITY, 0.0);
            assert!((raw.length() - free.length()).abs() < 1e-4);
            assert!((Vec3::from_array(sensor.mag).length() - WORLD_MAG.length()).abs() < 1e-3);
        }
        // Through the wire and back: within one LSB.
        let mut dev = SimDevice::new(DemoModel::default(), 60).unwrap();
        dev.power_on(0);
        let bytes = collect(&mut dev, 100_000, 1000);
        let (msgs, _) = decode(&bytes);
        let Some(Message::Sample(got)) = msgs.iter().find(|m| matches!(m, Message::Sample(_)))
        else {
            panic!("no sample")
        };
        let want = DemoModel::default().sample(got.timestamp_us);
        for (g, w) in got.sensors().iter().zip(want.sensors()) {
            for (a, b) in g.orientation.iter().zip(&w.orientation) {
                assert!((a - b).abs() <= 1.0 / 16384.0, "{a} {b}");
            }
            for (a, b) in g.gyro.iter().zip(&w.gyro) {
                assert!((a - b).abs() <= 1.0 / 1024.0);
            }
        }
    }

    fn command(seq: u16, msg: Message) -> Vec<u8> {
        let mut buf = [0u8; MAX_ENCODED_LEN];
        let n = encode_frame(seq, &msg, &mut buf).unwrap();
        buf[..n].to_vec()
    }

    #[test]
    fn answers_commands() {
        let mut dev = SimDevice::new(DemoModel::default(), 50).unwrap();
        dev.power_on(1_000);
        let mut out = Vec::new();
        dev.poll(1_000, |f| out.extend_from_slice(f)).unwrap();
        out.clear();
        let mut cmds = command(7, Message::Ping { host_time_us: 42 });
        cmds.extend(command(8, Message::SetRate { rate_hz: 200 }));
        cmds.extend(command(9, Message::SetRate { rate_hz: 5000 }));
        cmds.extend(command(10, Message::GetInfo));
        cmds.extend(command(11, Message::Stop));
        cmds.extend(command(
            12,
            Message::HeadingReset {
                sensor_mask: 0xFFFF,
            },
        ));
        // Split the command bytes awkwardly: the device uses the stream decoder.
        let (a, b) = cmds.split_at(5);
        dev.receive(a, 501_000, |f| out.extend_from_slice(f))
            .unwrap();
        dev.receive(b, 501_000, |f| out.extend_from_slice(f))
            .unwrap();
        let (msgs, _) = decode(&out);
        assert_eq!(msgs.len(), 6);
        assert_eq!(
            msgs[0],
            Message::Pong(PongRepr {
                host_time_us: 42,
                device_time_us: 500_000
            })
        );
        assert!(matches!(msgs[1], Message::Ack(a) if a.cmd_seq == 8 && a.result == AckResult::Ok));
        assert!(
            matches!(msgs[2], Message::Ack(a) if a.cmd_seq == 9 && a.result == AckResult::InvalidArgument)
        );
        assert!(matches!(msgs[3], Message::Hello(h) if h.sample_rate_hz == 200));
        assert!(matches!(msgs[4], Message::Ack(a) if a.cmd_type == 0x81));
        assert!(matches!(msgs[5], Message::Ack(a) if a.result == AckResult::Unsupported));
        assert!(!dev.is_streaming());
        // Stopped: only Status frames come out.
        out.clear();
        dev.poll(3_001_000, |f| out.extend_from_slice(f)).unwrap();
        let (msgs, _) = decode(&out);
        assert!(!msgs.is_empty() && msgs.iter().all(|m| matches!(m, Message::Status(_))));
        // Start again at 200 Hz.
        dev.receive(&command(13, Message::Start), 3_001_000, |_| {})
            .unwrap();
        out.clear();
        dev.poll(3_101_000, |f| out.extend_from_slice(f)).unwrap();
        let (msgs, _) = decode(&out);
        let n = msgs
            .iter()
            .filter(|m| matches!(m, Message::Sample(_)))
            .count();
        assert_eq!(n, 21); // 0, 5, ..., 100 ms
    }

    #[test]
    fn own_output_echoed_back_is_ignored() {
        let mut dev = SimDevice::new(DemoModel::default(), 100).unwrap();
        dev.power_on(0);
        let bytes = collect(&mut dev, 50_000, 1000);
        let before = dev.stats().frames;
        dev.receive(&bytes, 60_000, |_| panic!("answered its own frames"))
            .unwrap();
        assert_eq!(dev.stats().frames, before);
        assert_eq!(dev.stats().commands, 0);
    }

    #[test]
    fn falls_behind_skips_and_reports() {
        let mut dev = SimDevice::new(DemoModel::default(), 100).unwrap();
        dev.power_on(0);
        let mut n = 0;
        dev.poll(5_000_000, |_| n += 1).unwrap();
        let s = *dev.stats();
        assert!(
            s.skipped_samples >= 390 && s.skipped_samples <= 410,
            "{s:?}"
        );
        assert!(s.samples <= 110);
        assert!(SimDevice::new(DemoModel::default(), 0).is_err());
    }
}
