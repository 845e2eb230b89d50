//! The replayed-clip stages of `simucap bench`: `decode`, `nets`, `physics`, `tsn`, `all`.
//!
//! Per frame, on one thread (the pipeline's ONNX Runtime sessions use one intra-op thread):
//!
//! ```text
//! wire bytes of one Sample ─ StreamDecoder::push ─ Calibration::apply ─ Pipeline::step
//!        └──────── decode ────────┘└─ calibrate_apply ─┘└ normalise, nets, physics, tsn ┘
//!        └──────────────────────────────── end_to_end ──────────────────────────────────┘
//! ```
//!
//! `decode`, `calibrate_apply` and `end_to_end` are timed here with `Instant`; the pipeline's own
//! stages come from `PoseFrame::timings` (measured inside `Pipeline::step`), `pipeline_step` is its
//! `total_ns`. The clip is replayed in a loop as one continuous take (timestamps keep increasing;
//! the pose jumps once per pass, which the pipeline has to absorb like any glitch — its health
//! counters are printed). The first `--warmup` frames are run but not counted. `nets`, `physics` and
//! `tsn` run the same loop and print only their rows; `decode` runs the decoder alone.
//!
//! Percentiles come from a constant-memory histogram ([`Hist`], 1 % buckets: within 0.5 %), so a
//! long soak (`--frames 1000000 --rss-every N`, `scripts/soak.sh`) measures the pipeline's memory,
//! not the bench's. Frames per second per row = 1 s / mean time of that row (what the stage alone would sustain);
//! for `end_to_end` it is frames / wall time of the timed loop. Peak RSS is the process's high-water
//! mark (`VmHWM` in `/proc/self/status`, Linux; not reported elsewhere), which includes the loaded
//! models, the ONNX Runtime library and the replayed recording.
use super::replay::{self, ReplayClip};
use super::{Args, Stage};
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use simucap_body::{Body, Pose};
use simucap_physics::PhysicsConfig;
use simucap_pipeline::{Config, InputFrame, Pipeline, PipelineOptions, PoseFrame};
use simucap_wire::{StreamDecoder, MAX_ENCODED_LEN};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Default number of timed frames for the replayed stages.
pub const DEFAULT_FRAMES: usize = 3000;

/// Latency statistics of one row, nanoseconds.
#[derive(Clone, Debug)]
pub struct Row {
    pub name: &'static str,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub mean: f64,
    pub max: f64,
    pub fps: f64,
    pub n: usize,
}

/// Latency histogram in constant memory (so that a 10^6-frame soak measures the pipeline's memory,
/// not the bench's): logarithmic buckets 1 % wide from 1 ns to about 100 s; mean, min and max
/// exact. A percentile is its nearest-rank bucket's geometric centre (within 0.5 % of the true
/// value), clamped to [min, max].
#[derive(Clone, Debug)]
pub struct Hist {
    counts: Vec<u64>,
    n: u64,
    sum: f64,
    min: f64,
    max: f64,
}

const HIST_GROWTH: f64 = 1.01;
const HIST_BUCKETS: usize = 2600; // 1.01^2600 ns ≈ 1.7e11 ns

impl Default for Hist {
    fn default() -> Self {
        Hist {
            counts: vec![0; HIST_BUCKETS],
            n: 0,
            sum: 0.0,
            min: f64::INFINITY,
            max: 0.0,
        }
    }
}

impl Hist {
    /// Adds one sample, nanoseconds (no allocation).
    pub fn record(&mut self, ns: f64) {
        let ns = if ns.is_finite() { ns.max(0.0) } else { 0.0 };
        let i = if ns <= 1.0 {
            0
        } else {
            ((ns.ln() / HIST_GROWTH.ln()) as usize).min(HIST_BUCKETS - 1)
        };
        self.counts[i] += 1;
        self.n += 1;
        self.sum += ns;
        self.min = self.min.min(ns);
        self.max = self.max.max(ns);
    }

    /// Nearest-rank percentile, `p` in (0, 1]; NaN when empty.
    pub fn percentile(&self, p: f64) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let rank = ((p * self.n as f64).ceil() as u64).clamp(1, self.n);
        let mut seen = 0;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                let centre = HIST_GROWTH.powf(i as f64 + 0.5);
                return centre.clamp(self.min, self.max);
            }
        }
        self.max
    }
}

/// One row from a histogram.
pub fn row(name: &'static str, h: &Hist) -> Row {
    let mean = if h.n == 0 {
        f64::NAN
    } else {
        h.sum / h.n as f64
    };
    Row {
        name,
        p50: h.percentile(0.5),
        p90: h.percentile(0.9),
        p99: h.percentile(0.99),
        mean,
        max: if h.n == 0 { f64::NAN } else { h.max },
        fps: 1e9 / mean,
        n: h.n as usize,
    }
}

/// Resident set size now and its high-water mark, MB (from `/proc/self/status`; `None` where
/// that file does not exist).
pub fn rss_mb() -> Option<(f64, f64)> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |key: &str| -> Option<f64> {
        let line = s.lines().find(|l| l.starts_with(key))?;
        let kb: f64 = line[key.len()..]
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .ok()?;
        Some(kb / 1024.0)
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// CPU time this thread has run, ns (`/proc/thread-self/schedstat`, Linux; `None` elsewhere). The
/// kernel updates it at scheduler ticks, so it is only good for totals over many frames: the bench
/// reports the mean CPU time per frame over the timed loop, which (unlike wall-clock percentiles)
/// does not grow when other processes compete for the cores.
pub fn thread_cpu_ns() -> Option<u64> {
    use std::io::Read;
    let mut f = std::fs::File::open("/proc/thread-self/schedstat").ok()?;
    let mut buf = [0u8; 128];
    let n = f.read(&mut buf).ok()?;
    std::str::from_utf8(&buf[..n])
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Per-frame timings of the timed frames, ns.
#[derive(Default)]
struct Samples {
    decode: Hist,
    calib: Hist,
    normalise: Hist,
    nets: Hist,
    physics: Hist,
    tsn: Hist,
    step: Hist,
    e2e: Hist,
}

/// Where the models come from.
fn models_dir(args: &Args) -> PathBuf {
    args.models
        .clone()
        .unwrap_or_else(simucap_pipeline::default_models_dir)
}

/// Decoded, calibrated inputs of one pass over the clip, in order (for the export).
type Inputs = Vec<InputFrame>;

pub fn run(args: &Args) -> Result<()> {
    let body = Body::default();
    let frames = args.frames.unwrap_or(DEFAULT_FRAMES).max(1);
    let clip = replay::build(args.clip.as_deref(), &body, frames.min(3600))?;
    if args.stage == Stage::Decode {
        return decode_only(args, &clip, frames);
    }
    let config: Config = args
        .config
        .parse()
        .with_context(|| format!("--config {}", args.config))?;
    if args.stage == Stage::Tsn && !config.has_tsn() {
        bail!("--stage tsn needs a configuration with a TSN (full or old_tsn), not {config}");
    }
    if args.stage == Stage::Physics && !config.has_physics() {
        bail!(
            "--stage physics needs a configuration with physics (old, old_tsn, full), not {config}"
        );
    }
    let dir = models_dir(args);
    let opts = PipelineOptions {
        models_dir: dir.clone(),
        config,
        ort_library: args.ort_library.clone(),
        threads: 1,
    };
    let rss_before = rss_mb();
    let t_load = Instant::now();
    let mut pipe = Pipeline::new(&opts, &body)
        .with_context(|| format!("loading the {config} models from {}", dir.display()))?;
    let load_s = t_load.elapsed().as_secs_f64();
    let t_reset = Instant::now();
    pipe.reset(&clip.poses[0]);
    let reset_us = t_reset.elapsed().as_secs_f64() * 1e6;

    let mut dec = StreamDecoder::new();
    dec.push(&clip.hello, |_| {});
    for b in &clip.still {
        dec.push(b, |_| {});
    }
    let len = clip.len();
    let total = args.warmup + frames;
    let mut buf = [0u8; MAX_ENCODED_LEN];
    let mut s = Samples::default();
    let mut inputs: Inputs = Vec::with_capacity(if args.export.is_some() { len } else { 0 });
    let mut outputs: Vec<PoseFrame> =
        Vec::with_capacity(if args.export.is_some() { len } else { 0 });
    let mut rss_samples: Vec<(usize, f64)> = Vec::new();
    let mut rss_after_warmup = None;
    let mut last: Option<PoseFrame> = None;
    let mut t_loop = Instant::now();
    let mut cpu_start = None;
    for k in 0..total {
        if k == args.warmup {
            rss_after_warmup = rss_mb().map(|r| r.0);
            cpu_start = thread_cpu_ns();
            t_loop = Instant::now();
        }
        let nb = clip.encode(k, &mut buf)?;
        let t0 = Instant::now();
        let mut got = None;
        dec.push(black_box(&buf[..nb]), |e| {
            if let Some(x) = replay::sample_of(&e) {
                got = Some(x);
            }
        });
        let t1 = Instant::now();
        let Some((ts, raw, present)) = got else {
            bail!(
                "frame {k} of the replay did not decode (decoder stats {:?})",
                dec.stats()
            );
        };
        let frame = clip.calibration.apply(black_box(&raw));
        let t2 = Instant::now();
        let input = InputFrame {
            time_us: ts,
            frame,
            present,
        };
        let out = pipe
            .step(&input)
            .with_context(|| format!("pipeline step at frame {k}"))?;
        let t3 = Instant::now();
        if k >= args.warmup {
            let ns = |a: Instant, b: Instant| (b - a).as_nanos() as f64;
            s.decode.record(ns(t0, t1));
            s.calib.record(ns(t1, t2));
            s.e2e.record(ns(t0, t3));
            let t = &out.timings;
            s.normalise.record(t.normalise_ns as f64);
            s.nets.record(t.nets_ns as f64);
            s.physics.record(t.physics_ns as f64);
            s.tsn.record(t.tsn_ns as f64);
            s.step.record(t.total_ns as f64);
            if args.rss_every > 0 && (k + 1 - args.warmup).is_multiple_of(args.rss_every) {
                if let Some((rss, _)) = rss_mb() {
                    let done = k + 1 - args.warmup;
                    rss_samples.push((done, rss));
                    if !args.json {
                        println!("rss after {done} frames: {rss:.1} MB");
                    }
                }
            }
        }
        if args.export.is_some() && k < len {
            inputs.push(input);
            outputs.push(out.clone());
        }
        if k + 1 == total {
            last = Some(out.clone());
        }
    }
    let wall = t_loop.elapsed().as_secs_f64();
    let cpu_us_per_frame = match (cpu_start, thread_cpu_ns()) {
        (Some(a), Some(b)) if b >= a => Some((b - a) as f64 / 1e3 / frames as f64),
        _ => None,
    };
    let rss_end = rss_mb();
    let health = last.map(|p| p.health).unwrap_or_default();

    let mut rows = Vec::new();
    let want = |st: Stage| args.stage == Stage::All || args.stage == st;
    if want(Stage::All) {
        rows.push(row("decode", &s.decode));
        rows.push(row("calibrate_apply", &s.calib));
        rows.push(row("normalise", &s.normalise));
    }
    if want(Stage::Nets) {
        rows.push(row("nets", &s.nets));
    }
    if want(Stage::Physics) && config.has_physics() {
        rows.push(row("physics", &s.physics));
    }
    if want(Stage::Tsn) && config.has_tsn() {
        rows.push(row("tsn", &s.tsn));
    }
    rows.push(row("pipeline_step", &s.step));
    let mut e2e = row("end_to_end", &s.e2e);
    e2e.fps = frames as f64 / wall;
    rows.push(e2e);

    let stage_name = format!("{:?}", args.stage).to_lowercase();
    let report = json!({
        "stage": stage_name,
        "source": clip.source,
        "clip_frames": len,
        "config": config.name(),
        "models": dir.display().to_string(),
        "manifest_version": pipe.manifest_version(),
        "frames": frames,
        "warmup": args.warmup,
        "threads": 1,
        "load_s": load_s,
        "reset_us": reset_us,
        "wall_s": wall,
        "cpu_us_per_frame": cpu_us_per_frame,
        "load_average": std::fs::read_to_string("/proc/loadavg").ok().map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" ")),
        "rows": rows.iter().map(row_json).collect::<Vec<_>>(),
        "rss_before_load_mb": rss_before.map(|r| r.0),
        "rss_after_warmup_mb": rss_after_warmup,
        "rss_end_mb": rss_end.map(|r| r.0),
        "peak_rss_mb": rss_end.map(|r| r.1),
        "rss_samples": rss_samples.iter().map(|(k, m)| json!([k, m])).collect::<Vec<_>>(),
        "health": {
            "frames": health.frames,
            "held_sensor_samples": health.held_sensor_samples,
            "sensors_missing_now": health.sensors_missing_now,
            "time_gaps": health.time_gaps,
            "physics_fallbacks": health.physics_fallbacks,
            "non_finite_guards": health.non_finite_guards,
        },
    });
    if let Some(dir) = &args.export {
        export(
            dir,
            &body,
            &clip,
            config,
            &opts.models_dir,
            &inputs,
            &outputs,
            &report,
        )?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "stage {stage_name}: {frames} frames (+{} warm-up) of {} ({len}-frame clip, looped), config {config}, models {}, 1 thread",
            args.warmup,
            clip.source,
            dir.display()
        );
        print_rows(&rows);
        if let Some(c) = cpu_us_per_frame {
            println!(
                "CPU time of the bench thread per frame (mean over the timed loop): {c:.1} us = {:.0} frames/s of CPU (wall-clock rows above grow with the machine's load; load average {})",
                1e6 / c,
                report["load_average"].as_str().unwrap_or("n/a")
            );
        }
        print_memory(&report);
        println!(
            "models loaded in {load_s:.2} s, reset {reset_us:.0} us; health: {} frames, {} physics fallbacks, {} non-finite guards, {} time gaps, {} held samples",
            health.frames,
            health.physics_fallbacks,
            health.non_finite_guards,
            health.time_gaps,
            health.held_sensor_samples
        );
    }
    Ok(())
}

/// `--stage decode`: the decoder alone (and the wire → `SensorFrame` conversion).
fn decode_only(args: &Args, clip: &ReplayClip, frames: usize) -> Result<()> {
    let mut dec = StreamDecoder::new();
    dec.push(&clip.hello, |_| {});
    let len = clip.len();
    let total = args.warmup + frames;
    let mut ns = Hist::default();
    let mut buf = [0u8; MAX_ENCODED_LEN];
    let mut bytes = 0usize;
    let mut decoded = 0usize;
    let mut t_loop = Instant::now();
    for k in 0..total {
        if k == args.warmup {
            t_loop = Instant::now();
        }
        let nb = clip.encode(k, &mut buf)?;
        let t0 = Instant::now();
        let mut got = None;
        dec.push(black_box(&buf[..nb]), |e| {
            if let Some(x) = replay::sample_of(&e) {
                got = Some(x);
            }
        });
        black_box(&got);
        if k >= args.warmup {
            bytes += nb;
            ns.record((t0.elapsed()).as_nanos() as f64);
            decoded += usize::from(got.is_some());
        }
    }
    let wall = t_loop.elapsed().as_secs_f64();
    if decoded != frames {
        bail!(
            "decoded {decoded} of {frames} frames (decoder stats {:?})",
            dec.stats()
        );
    }
    let mut r = row("decode", &ns);
    let mut e2e = r.clone();
    e2e.name = "end_to_end";
    e2e.fps = frames as f64 / wall;
    r.fps = 1e9 / r.mean;
    let rows = vec![r, e2e];
    let rss = rss_mb();
    let report = json!({
        "stage": "decode",
        "source": clip.source,
        "clip_frames": len,
        "bytes_per_frame": bytes as f64 / frames as f64,
        "frames": frames,
        "warmup": args.warmup,
        "threads": 1,
        "wall_s": wall,
        "rows": rows.iter().map(row_json).collect::<Vec<_>>(),
        "rss_end_mb": rss.map(|r| r.0),
        "peak_rss_mb": rss.map(|r| r.1),
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "stage decode: {frames} frames (+{} warm-up) of {} ({:.1} B/frame, 6 sensors, orientation + free acceleration), one frame per push, 1 thread",
            args.warmup,
            clip.source,
            bytes as f64 / frames as f64
        );
        print_rows(&rows);
        print_memory(&report);
    }
    Ok(())
}

fn row_json(r: &Row) -> Value {
    json!({
        "name": r.name,
        "p50_us": r.p50 / 1e3,
        "p90_us": r.p90 / 1e3,
        "p99_us": r.p99 / 1e3,
        "mean_us": r.mean / 1e3,
        "max_us": r.max / 1e3,
        "fps": r.fps,
        "n": r.n,
    })
}

fn print_rows(rows: &[Row]) {
    println!(
        "{:<18}{:>11}{:>11}{:>11}{:>11}{:>11}{:>12}",
        "stage", "p50 us", "p90 us", "p99 us", "mean us", "max us", "frames/s"
    );
    for r in rows {
        println!(
            "{:<18}{:>11.2}{:>11.2}{:>11.2}{:>11.2}{:>11.1}{:>12.0}",
            r.name,
            r.p50 / 1e3,
            r.p90 / 1e3,
            r.p99 / 1e3,
            r.mean / 1e3,
            r.max / 1e3,
            r.fps
        );
    }
}

fn print_memory(report: &Value) {
    let mb = |k: &str| {
        report[k]
            .as_f64()
            .map_or("n/a".to_string(), |v| format!("{v:.1} MB"))
    };
    println!(
        "memory: peak RSS {}, RSS at end {}{}",
        mb("peak_rss_mb"),
        mb("rss_end_mb"),
        report["rss_after_warmup_mb"]
            .as_f64()
            .map_or(String::new(), |v| format!(", after warm-up {v:.1} MB"))
    );
}

/// The physics parameters the pipeline uses (`PhysicsConfig::default()` at the manifest's 60 Hz).
fn physics_json() -> Value {
    let c = PhysicsConfig {
        dt: 1.0 / f64::from(replay::FPS),
        ..PhysicsConfig::default()
    };
    let (g, w) = (c.gains, c.weights);
    json!({
        "dt": c.dt,
        "floor_height": c.floor_height,
        "gains": {"kp_angular": g.kp_angular, "kd_angular": g.kd_angular, "kp_positional": g.kp_positional, "kd_positional": g.kd_positional},
        "weights": {"angular": w.angular, "positional": w.positional, "torque": w.torque, "force": w.force, "force_height": w.force_height, "root_residual": w.root_residual},
        "mu": c.mu,
        "contact_threshold": c.contact_threshold,
        "max_contact_height": c.max_contact_height,
        "touch_height": c.touch_height,
        "contact_point_tolerance": c.contact_point_tolerance,
        "pull_speed": c.pull_speed,
        "sliding_scale": c.sliding_scale,
        "min_sliding_bound": c.min_sliding_bound,
        "max_reference_speed": c.max_reference_speed,
        "max_acceleration": c.max_acceleration,
        "qp_max_iter": c.qp_max_iter,
        "qp_tolerance": c.qp_tolerance,
    })
}

fn quat_xyzw(q: glam::Quat) -> [f32; 4] {
    [q.x, q.y, q.z, q.w]
}

/// Writes what the Python reference (`benches/reference/pipeline.py`) needs to redo the same
/// per-frame work on the same inputs: `inputs.json` (the decoded, calibrated frames of one pass,
/// xyzw quaternions, the initial pose, the floor), `model.json` (the dynamics model, for
/// Pinocchio), `rust.json` (this run's report) and `rust_outputs.json` (this run's outputs of the
/// first pass, for a parity check).
#[allow(clippy::too_many_arguments)]
fn export(
    dir: &Path,
    body: &Body,
    clip: &ReplayClip,
    config: Config,
    models_dir: &Path,
    inputs: &[InputFrame],
    outputs: &[PoseFrame],
    report: &Value,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let pose_json = |p: &Pose| json!({"local": p.local.iter().map(|q| quat_xyzw(*q)).collect::<Vec<_>>(), "root": p.root.to_array()});
    let frames: Vec<Value> = inputs
        .iter()
        .map(|f| {
            json!({
                "time_us": f.time_us,
                "bone": f.frame.bone.iter().map(|q| quat_xyzw(*q)).collect::<Vec<_>>(),
                "acc": f.frame.acceleration.iter().map(|a| a.to_array()).collect::<Vec<_>>(),
                "present": f.present,
            })
        })
        .collect();
    let inputs_json = json!({
        "format": "simucap-bench-inputs",
        "version": 1,
        "quaternion_order": "xyzw",
        "fps": replay::FPS,
        "source": clip.source,
        "config": config.name(),
        "model_dir": models_dir.join(config.name()).display().to_string(),
        "floor": clip.floor,
        "initial_pose": pose_json(&clip.poses[0]),
        "physics": if config.has_physics() { physics_json() } else { Value::Null },
        "ankle_joints": [simucap_body::Joint::LAnkle.index(), simucap_body::Joint::RAnkle.index()],
        "contact_points": simucap_physics::contact_points(body, PhysicsConfig::default().foot_half_width)
            .iter()
            .map(|c| json!({"foot": c.foot as usize, "offset": c.offset.to_array(), "name": c.name}))
            .collect::<Vec<_>>(),
        "frames": frames,
        "total_frames": report["frames"].clone(),
        "warmup": report["warmup"].clone(),
    });
    let outs: Vec<Value> = outputs
        .iter()
        .map(|p| {
            json!({
                "root": p.root.to_array(),
                "kinematic_local": p.kinematic_local.iter().map(|q| quat_xyzw(*q)).collect::<Vec<_>>(),
                "local": p.local.iter().map(|q| quat_xyzw(*q)).collect::<Vec<_>>(),
                "contact": p.contact,
            })
        })
        .collect();
    let write = |name: &str, text: String| -> Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
    };
    write("inputs.json", serde_json::to_string(&inputs_json)?)?;
    write(
        "model.json",
        simucap_dynamics::Model::from_body(body).description_json(),
    )?;
    write("rust.json", serde_json::to_string_pretty(report)?)?;
    write("rust_outputs.json", serde_json::to_string(&outs)?)?;
    if config.has_physics() {
        write("physics_reference.json", physics_reference(body, clip)?)?;
    }
    Ok(())
}

/// The physics optimiser alone on the clip's own poses (rotations, FK joint velocities, contact
/// labels from foot height and speed: `simucap_physics::reference`), first 200 steps: inputs and
/// outputs, so the Python reference can check its physics step against this one on identical
/// inputs (the pipeline run itself feeds each side its own network outputs, which differ in the
/// last float32 bits).
fn physics_reference(body: &Body, clip: &ReplayClip) -> Result<String> {
    use simucap_physics::reference::{frames_from_poses, ContactLabels};
    let kin = frames_from_poses(
        body,
        &clip.poses,
        replay::FPS,
        0.0,
        ContactLabels::default(),
    );
    let cfg = PhysicsConfig {
        dt: 1.0 / f64::from(replay::FPS),
        ..PhysicsConfig::default()
    };
    let mut opt = simucap_physics::PhysicsOptimiser::new(body, cfg)
        .context("building the physics optimiser")?;
    let v0 = kin.get(1).map_or(glam::Vec3::ZERO, |f| f.joint_velocity[0]);
    opt.reset(&clip.poses[0], v0);
    let steps: Vec<Value> = kin
        .iter()
        .skip(1)
        .take(200)
        .map(|f| {
            let o = opt.step(f);
            json!({
                "ref_local": f.local.iter().map(|q| quat_xyzw(*q)).collect::<Vec<_>>(),
                "ref_vel": f.joint_velocity.iter().map(|v| v.to_array()).collect::<Vec<_>>(),
                "contact": f.contact,
                "root": o.pose.root.to_array(),
                "local": o.pose.local.iter().map(|q| quat_xyzw(*q)).collect::<Vec<_>>(),
                "status": format!("{:?}", o.status),
            })
        })
        .collect();
    Ok(serde_json::to_string(&json!({
        "init": {"pose": {"local": clip.poses[0].local.iter().map(|q| quat_xyzw(*q)).collect::<Vec<_>>(), "root": clip.poses[0].root.to_array()}, "root_velocity": v0.to_array()},
        "steps": steps,
        "health": format!("{:?}", opt.health()),
    }))?)
}
