//! `simucap calibrate`: a few seconds of standing still in a T-pose or N-pose from a device (or the
//! in-process simulated device), through `simucap_calibration::calibrate`, written as the JSON
//! calibration file that `live` and `replay` read.
//!
//! ```text
//! source bytes → wire::StreamDecoder → Hello (sites, world frame) + Samples
//!   → capture::SensorMap (device slots → simucap_body::Sensor order, device world → y-up)
//!   → frames with all six sensors present, until `--seconds` of device time
//!   → calibrate(frames, pose) → calibration JSON + per-sensor stillness
//! ```
//!
//! `--sim` runs a simulated device in-process ([`StillModel`]: a subject standing still in the
//! chosen pose, with known mounting rotations, a device heading, a small sway and sensor noise) on
//! a virtual clock, so it takes no wall time; its bytes go through the same decoder and mapping.
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use glam::{Quat, Vec3};
use serde_json::json;
use simucap_body::{Body, Sensor, NUM_SENSORS};
use simucap_calibration::{
    assess_stillness, calibrate, Calibration, CalibrationOptions, CalibrationPose, Quality,
    SensorFrame,
};
use simucap_transport::sim::SimDevice;
use simucap_transport::{Clock, Poll, SensorModel};
use simucap_wire::{
    capability, fields, BodySite, Event, HelloRepr, Message, SampleRepr, SensorSample,
    StreamDecoder, WorldFrame,
};

use super::capture::SensorMap;
use crate::util::{self, SourceArgs, SystemClock};

/// Record a calibration: stand still in the pose for a few seconds.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  simucap calibrate --serial /dev/ttyACM0 --pose t --out calib.json
  simucap calibrate --udp 0.0.0.0:9000 --pose n --seconds 5 --out calib.json
  simucap calibrate --sim --out calib.json          # the in-process simulated device
  simucap live --serial /dev/ttyACM0 --calibration calib.json

Stand still in the pose (T: arms straight out to the sides; N: arms down, palms in), facing
forward, for the whole recording. Prints each sensor's stillness (angular spread, acceleration
std) and fails, naming the sensor, when one moved.")]
pub struct Args {
    #[command(flatten)]
    pub source: CalibrateSource,
    /// Baud rate for --serial (ignored by USB CDC devices and ptys).
    #[arg(long, value_name = "B", default_value_t = 115_200)]
    pub baud: u32,
    /// The pose held: t (T-pose) or n (N-pose).
    #[arg(long, value_enum, default_value_t = PoseArg::T)]
    pub pose: PoseArg,
    /// Seconds of standing still to record (device time).
    #[arg(long, value_name = "S", default_value_t = 3.0, value_parser = util::positive)]
    pub seconds: f64,
    /// The calibration file to write (JSON, format `simucap-calibration`).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Print the result as one JSON line on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Where calibrate reads from.
#[derive(clap::Args, Debug, Clone)]
#[group(required = true, multiple = false)]
pub struct CalibrateSource {
    /// Serial port or pty path (e.g. /dev/ttyACM0).
    #[arg(long, value_name = "PATH")]
    pub serial: Option<PathBuf>,
    /// UDP address to listen on (e.g. 0.0.0.0:9000).
    #[arg(long, value_name = "ADDR")]
    pub udp: Option<String>,
    /// USB HID device, vendor:product in hex (e.g. 1209:0001).
    #[arg(long, value_name = "VID:PID", value_parser = util::vid_pid)]
    pub hid: Option<(u16, u16)>,
    /// The built-in simulated device, standing still in the pose (in-process, virtual clock).
    #[arg(long)]
    pub sim: bool,
}

/// The calibration pose on the command line.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseArg {
    /// T-pose: arms straight out to the sides.
    T,
    /// N-pose: arms hanging down at the sides.
    N,
}

impl PoseArg {
    pub fn pose(self) -> CalibrationPose {
        match self {
            PoseArg::T => CalibrationPose::TPose,
            PoseArg::N => CalibrationPose::NPose,
        }
    }
}

/// Frames of standing still collected from a stream.
#[derive(Debug, Default)]
struct Collector {
    decoder: StreamDecoder,
    map: Option<SensorMap>,
    frame: Option<SensorFrame>,
    frames: Vec<SensorFrame>,
    first_us: Option<u64>,
    last_us: u64,
    samples: u64,
    incomplete: u64,
    seen: [bool; NUM_SENSORS],
}

impl Collector {
    fn new() -> Collector {
        Collector {
            decoder: StreamDecoder::new(),
            ..Collector::default()
        }
    }

    /// Device seconds covered by the complete frames so far.
    fn seconds(&self) -> f64 {
        self.first_us
            .map_or(0.0, |f| self.last_us.saturating_sub(f) as f64 * 1e-6)
    }

    fn push(&mut self, bytes: &[u8]) {
        let mut decoded: Vec<Message> = Vec::new();
        self.decoder.push(bytes, |ev| {
            if let Event::Frame { message, .. } = ev {
                if matches!(message, Message::Hello(_) | Message::Sample(_)) {
                    decoded.push(*message);
                }
            }
        });
        for m in decoded {
            match m {
                Message::Hello(h) => {
                    self.map = Some(SensorMap::from_hello(&h));
                    // A (re)started device: its clock starts again.
                    self.first_us = None;
                    self.frames.clear();
                }
                Message::Sample(s) => self.sample(&s),
                _ => {}
            }
        }
    }

    fn sample(&mut self, s: &SampleRepr) {
        let map = match self.map {
            Some(m) => m,
            None if s.sensor_count as usize >= NUM_SENSORS => SensorMap::assumed(),
            None => return,
        };
        self.samples += 1;
        let frame = self.frame.get_or_insert(SensorFrame {
            orientation: [Quat::IDENTITY; NUM_SENSORS],
            acceleration: [Vec3::ZERO; NUM_SENSORS],
        });
        let present = map.read(s, frame);
        for (seen, p) in self.seen.iter_mut().zip(present) {
            *seen |= p;
        }
        if present.iter().all(|&p| p) {
            let t = s.timestamp_us;
            if self.first_us.is_none() {
                self.first_us = Some(t);
            }
            self.last_us = t.max(self.last_us);
            self.frames.push(*frame);
        } else {
            self.incomplete += 1;
        }
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let body = Body::default();
    let pose = args.pose.pose();
    let collector = if args.source.sim {
        collect_sim(pose, &body, args.seconds)?
    } else {
        collect_device(&args)?
    };
    let frames = &collector.frames;
    let missing: Vec<&str> = Sensor::ALL
        .iter()
        .filter(|s| !collector.seen[s.index()])
        .map(|s| s.name())
        .collect();
    if !missing.is_empty() {
        bail!(
            "no valid samples from sensor(s) {} in {} samples; check the device's body sites and that every sensor is on",
            missing.join(", "),
            collector.samples
        );
    }
    let options = CalibrationOptions::default();
    let result = calibrate(frames, pose, &body, &options);
    let cal = match result {
        Ok(c) => c,
        Err(e) => {
            if let Ok(q) = assess_stillness(frames, &options.stillness) {
                print_quality(&q, &options);
            }
            return Err(anyhow::Error::from(e).context(format!(
                "calibration from {} frames ({:.2} s) failed",
                frames.len(),
                collector.seconds()
            )));
        }
    };
    util::ensure_parent(&args.out)?;
    std::fs::write(&args.out, cal.to_json())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    if args.json {
        println!("{}", result_json(&cal, &args, &collector));
    } else {
        println!(
            "calibrated ({}) from {} frames ({:.2} s of device time, {} incomplete samples skipped); heading {:.1}°",
            pose.name(),
            frames.len(),
            collector.seconds(),
            collector.incomplete,
            cal.heading_yaw.to_degrees()
        );
        print_quality(&cal.quality, &options);
        println!("wrote {}", args.out.display());
    }
    Ok(())
}

fn print_quality(q: &Quality, options: &CalibrationOptions) {
    let t = &options.stillness;
    println!(
        "{:<16} {:>12} {:>14}  (limits {}°, {} m/s²)",
        "sensor", "spread (°)", "acc std (m/s²)", t.max_angular_spread_deg, t.max_acc_std
    );
    for s in Sensor::ALL {
        let x = &q.sensors[s.index()];
        let ok = x.angular_spread_deg <= t.max_angular_spread_deg && x.acc_std <= t.max_acc_std;
        println!(
            "{:<16} {:>12.3} {:>14.4}  {}",
            s.name(),
            x.angular_spread_deg,
            x.acc_std,
            if ok { "still" } else { "MOVING" }
        );
    }
}

fn result_json(cal: &Calibration, args: &Args, c: &Collector) -> serde_json::Value {
    let sensors: Vec<_> = Sensor::ALL
        .iter()
        .map(|s| {
            let q = &cal.quality.sensors[s.index()];
            json!({"sensor": s.name(), "angular_spread_deg": q.angular_spread_deg, "acc_std": q.acc_std})
        })
        .collect();
    json!({
        "type": "calibration",
        "pose": cal.pose.name(),
        "out": args.out.display().to_string(),
        "frames": c.frames.len(),
        "seconds": c.seconds(),
        "incomplete_samples": c.incomplete,
        "heading_yaw_deg": cal.heading_yaw.to_degrees(),
        "still": cal.quality.still,
        "sensors": sensors,
    })
}

/// Reads a real source until `--seconds` of complete frames (device time), with a wall-clock
/// limit of `seconds + 10 s`.
fn collect_device(args: &Args) -> Result<Collector> {
    let s = &args.source;
    let sa = SourceArgs {
        serial: s.serial.clone(),
        udp: s.udp.clone(),
        hid: s.hid,
    };
    let (mut src, info) = util::open_source(&sa, args.baud)?;
    eprintln!(
        "calibrate: reading {}; stand still in the {} for {} s",
        info.replace('\n', " "),
        args.pose.pose().name(),
        args.seconds
    );
    let clock = SystemClock::new();
    let stop = util::stop_flag();
    let limit_us = util::seconds_to_us(args.seconds + 10.0)?;
    let mut c = Collector::new();
    while c.seconds() < args.seconds {
        if stop.load(std::sync::atomic::Ordering::SeqCst) {
            bail!("interrupted after {} frames", c.frames.len());
        }
        if clock.now_us() > limit_us {
            bail!(
                "only {:.2} s of complete frames ({} samples, {} without all six sensors) in {:.0} s; is the device streaming?",
                c.seconds(),
                c.samples,
                c.incomplete,
                args.seconds + 10.0
            );
        }
        match src.poll(&clock, Duration::from_millis(100))? {
            Poll::Data(chunk) => c.push(&chunk.bytes),
            Poll::Idle => {}
            Poll::End => bail!(
                "the source ended after {:.2} s of complete frames",
                c.seconds()
            ),
        }
    }
    Ok(c)
}

/// Rate of the simulated device, Hz.
pub const SIM_RATE_HZ: u16 = 100;

/// Runs [`StillModel`] through a [`SimDevice`] on a virtual clock for `seconds`.
fn collect_sim(pose: CalibrationPose, body: &Body, seconds: f64) -> Result<Collector> {
    let mut dev = SimDevice::new(StillModel::new(pose, body), SIM_RATE_HZ)?;
    dev.power_on(0);
    let mut c = Collector::new();
    let mut bytes = Vec::new();
    let end_us = util::seconds_to_us(seconds + 1.0)?;
    // Virtual time: jump from one due sample to the next.
    let mut now = 0u64;
    while c.seconds() < seconds {
        now = dev.next_due_us().max(now);
        if now > end_us {
            bail!(
                "the simulated device produced only {:.2} s of frames",
                c.seconds()
            );
        }
        bytes.clear();
        dev.poll(now, |f| bytes.extend_from_slice(f))?;
        c.push(&bytes);
        now += 1;
    }
    Ok(c)
}

/// A simulated subject standing still in a calibration pose: sensor orientations
/// `R_y(−yaw) · R_bone · sway · mount` and free accelerations `R_y(−yaw) · noise`, with the device's
/// heading `yaw`, a fixed mounting per sensor (the pelvis one keeps its +z forward, as the default
/// heading source assumes), a slow sway of about 0.2° and 0.02 m/s² of deterministic noise.
#[derive(Debug, Clone)]
pub struct StillModel {
    bones: [Quat; NUM_SENSORS],
    /// Mounting of each sensor on its segment: `R_sensor = R_bone · mount` (before the heading).
    pub mounts: [Quat; NUM_SENSORS],
    /// Heading of the device's world frame relative to the body's, radians.
    pub yaw: f32,
    rng: u64,
}

impl StillModel {
    pub fn new(pose: CalibrationPose, body: &Body) -> StillModel {
        StillModel {
            bones: pose.bone_orientations(body),
            mounts: [
                Quat::from_rotation_z(0.15),
                Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.2, 0.5),
                Quat::from_euler(glam::EulerRot::XYZ, -0.4, 0.1, 1.2),
                Quat::from_rotation_z(2.0),
                Quat::from_euler(glam::EulerRot::YXZ, 1.0, 0.2, -0.3),
                Quat::from_euler(glam::EulerRot::YXZ, -1.5, -0.2, 0.3),
            ],
            yaw: 0.6,
            rng: 0x9E37_79B9_7F4A_7C15,
        }
    }

    /// Uniform in [−1, 1) (xorshift64*; deterministic).
    fn noise(&mut self) -> f32 {
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        let x = self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40;
        (x as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
}

const SITES: [BodySite; NUM_SENSORS] = [
    BodySite::Pelvis,
    BodySite::LeftLowerLeg,
    BodySite::RightLowerLeg,
    BodySite::Head,
    BodySite::LeftForearm,
    BodySite::RightForearm,
];

impl SensorModel for StillModel {
    fn hello(&self) -> HelloRepr {
        let mut h = HelloRepr {
            fw_major: 0,
            fw_minor: 1,
            fw_patch: 0,
            device_id: 0x5354_494c_4c00_0001,
            sample_rate_hz: 0,
            capabilities: capability::ORIENTATION | capability::FREE_ACC | capability::STATUS,
            world_frame: WorldFrame::Simucap,
            sensor_count: NUM_SENSORS as u8,
            ..HelloRepr::default()
        };
        h.sites[..NUM_SENSORS].copy_from_slice(&SITES);
        h.set_name(b"simucap still subject");
        h
    }

    fn sample(&mut self, t_us: u64) -> SampleRepr {
        let f = fields::ORIENTATION | fields::FREE_ACC;
        let mut s = SampleRepr::new(t_us, NUM_SENSORS as u8, f);
        let t = t_us as f32 * 1e-6;
        let dev = Quat::from_rotation_y(-self.yaw);
        for i in 0..NUM_SENSORS {
            let phase = i as f32 * 1.3;
            let sway = Quat::from_euler(
                glam::EulerRot::XYZ,
                0.2f32.to_radians() * (0.7 * t + phase).sin(),
                0.1f32.to_radians() * self.noise(),
                0.2f32.to_radians() * (0.5 * t + 2.0 * phase).cos(),
            );
            let q = (dev * self.bones[i] * sway * self.mounts[i]).normalize();
            let a = dev * Vec3::new(self.noise(), self.noise(), self.noise()) * 0.02;
            if let Some(x) = s.sensors.get_mut(i) {
                *x = SensorSample {
                    valid: f,
                    error: false,
                    orientation: [q.w, q.x, q.y, q.z],
                    free_acc: a.to_array(),
                    raw_acc: [0.0; 3],
                    gyro: [0.0; 3],
                    mag: [0.0; 3],
                };
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
    use super::*;
    use clap::Parser;

    #[derive(Parser, Debug)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn parse(argv: &[&str]) -> Result<Args, clap::Error> {
        Cli::try_parse_from(std::iter::once("calibrate").chain(argv.iter().copied()))
            .map(|c| c.args)
    }

    #[test]
    fn flags() {
        let a = parse(&["--sim", "--out", "c.json"]).unwrap();
        assert!(a.source.sim);
        assert_eq!(a.pose, PoseArg::T);
        assert_eq!(a.seconds, 3.0);
        let a = parse(&[
            "--udp",
            "0.0.0.0:9000",
            "--pose",
            "n",
            "--seconds",
            "5",
            "--out",
            "c.json",
        ])
        .unwrap();
        assert_eq!(a.source.udp.as_deref(), Some("0.0.0.0:9000"));
        assert_eq!(a.pose.pose(), CalibrationPose::NPose);
        assert!(parse(&["--out", "c.json"]).is_err(), "a source is required");
        assert!(
            parse(&["--sim", "--udp", "x:1", "--out", "c.json"]).is_err(),
            "one source"
        );
        assert!(parse(&["--sim"]).is_err(), "--out is required");
        assert!(parse(&["--sim", "--seconds", "0", "--out", "c.json"]).is_err());
    }

    /// `--sim` end to end: the written file recovers the simulated device's heading and every
    /// sensor's mounting within 0.5°, and the calibrated frames give the pose's bones.
    #[test]
    fn sim_calibration_recovers_the_mounting_and_heading() {
        let dir = std::env::temp_dir().join(format!("simucap-calibrate-{}", std::process::id()));
        for (arg, pose) in [("t", CalibrationPose::TPose), ("n", CalibrationPose::NPose)] {
            let out = dir.join(format!("calib_{arg}.json"));
            let a = parse(&["--sim", "--pose", arg, "--out", out.to_str().unwrap()]).unwrap();
            run(a).unwrap();
            let cal = Calibration::from_json(&std::fs::read_to_string(&out).unwrap()).unwrap();
            assert_eq!(cal.pose, pose);
            let body = Body::default();
            let model = StillModel::new(pose, &body);
            // Heading: the device world is R_y(-yaw) from the body's, so w2b = R_y(yaw).
            let dyaw = (cal.heading_yaw - model.yaw).abs().to_degrees();
            assert!(dyaw < 0.5, "{arg}: heading off by {dyaw}°");
            let bones = pose.bone_orientations(&body);
            for s in Sensor::ALL {
                let i = s.index();
                let err = simucap_calibration::rotation_angle(
                    cal.sensor_to_bone[i],
                    model.mounts[i].inverse(),
                )
                .to_degrees();
                assert!(
                    err < 0.5,
                    "{arg} {}: sensor-to-bone off by {err}°",
                    s.name()
                );
                // One still sample through the calibration gives the bone.
                let q = Quat::from_rotation_y(-model.yaw) * bones[i] * model.mounts[i];
                let f = SensorFrame {
                    orientation: [q; NUM_SENSORS],
                    acceleration: [Vec3::ZERO; NUM_SENSORS],
                };
                let b = cal.apply(&f).bone[i];
                let e = simucap_calibration::rotation_angle(b, bones[i]).to_degrees();
                assert!(e < 0.5, "{arg} {}: bone off by {e}°", s.name());
                assert!(cal.quality.sensors[i].angular_spread_deg > 0.0);
            }
            assert!(cal.quality.still);
            assert!(cal.quality.frames >= 3 * SIM_RATE_HZ as usize);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_moving_subject_is_refused_naming_the_sensor() {
        let body = Body::default();
        let mut c = Collector::new();
        let mut model = StillModel::new(CalibrationPose::TPose, &body);
        let mut dev = SimDevice::new(model.clone(), SIM_RATE_HZ).unwrap();
        dev.power_on(0);
        let mut bytes = Vec::new();
        dev.poll(0, |f| bytes.extend_from_slice(f)).unwrap();
        c.push(&bytes);
        // Feed samples with the left forearm swinging 20° back and forth.
        for k in 0..300u64 {
            let t = k * 10_000;
            let mut s = model.sample(t);
            let swing = Quat::from_rotation_x(0.35 * (k as f32 * 0.1).sin());
            let o = s.sensors[4].orientation;
            let q = swing * Quat::from_xyzw(o[1], o[2], o[3], o[0]);
            s.sensors[4].orientation = [q.w, q.x, q.y, q.z];
            c.sample(&s);
        }
        let e = calibrate(
            &c.frames,
            CalibrationPose::TPose,
            &body,
            &CalibrationOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("left_forearm"), "{e}");
    }
}
