//! `simucap bench [--stage decode|nets|dynamics|physics|tsn|all] [--frames N] [--json]
//! [--config full] [--models DIR]`: per-stage and end-to-end latency, single thread.
//!
//! - `decode`, `nets`, `physics`, `tsn`, `all` ([`stages`]) replay a real clip through the product's
//!   own code, frame by frame: a recording made by synthesising the six IMUs of CMU 131_01 walking
//!   (else the built-in performer) and encoding them to wire bytes ([`replay`]), decoded by
//!   `simucap_wire::StreamDecoder`, calibrated by `simucap_calibration`, run through
//!   `simucap_pipeline::Pipeline` (normalisation, networks, physics optimiser, TSN). Per stage and
//!   end to end: p50, p90, p99, mean, max, frames/s, and the process's peak RSS.
//! - `dynamics` (this file): per-call latency of the dynamics algorithms and one physics step on
//!   poses from a moving clip, median and p99:
//!
//! (clip → poses → q, v, a by finite differences on the manifold) => timings of RNEA, CRBA, ABA
//! (and the bias forces, Jacobians) per call.
//!
//! The clip is a real one when the shared data is there (CMU subject 131 walking, retargeted onto
//! the default body at 60 Hz), else the rest pose plus a smooth procedural motion (a walking-like
//! swing of hips, knees, shoulders and elbows, a bobbing, turning root). Each call is timed on its
//! own with `Instant` (its fixed overhead, measured and printed, is included in the numbers); all
//! frames are run `--passes` times. Micro-benchmarks with criterion live in
//! `crates/dynamics/benches/` and the root package's `benches/`, the comparison with Pinocchio in
//! `benches/dynamics_vs_pinocchio.sh`, the Python reference pipeline in `benches/reference/run.sh`.
use anyhow::{Context, Result};
use clap::ValueEnum;
use glam::{Quat, Vec3};
use serde_json::json;
use simucap_body::{Body, Joint, Pose};
use simucap_dynamics as dynamics;
use simucap_dynamics::{Data, Model, NQ, NV};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

pub mod replay;
pub mod stages;

/// Stages that can be benchmarked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Stage {
    /// Wire decoding of the replayed stream (`StreamDecoder`, one frame per push).
    Decode,
    /// The networks of the pipeline (from its per-stage timings).
    Nets,
    /// Rigid-body dynamics: RNEA, bias forces, CRBA, ABA, contact Jacobians, physics step.
    Dynamics,
    /// The physics optimiser inside the pipeline (from its per-stage timings).
    Physics,
    /// The TSN's one-frame step (key/value cache) inside the pipeline (from its per-stage timings).
    Tsn,
    /// decode -> calibrate-apply -> pipeline (nets, physics, TSN), end to end and per stage.
    All,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Which stage to time.
    #[arg(long, value_enum, default_value_t = Stage::All)]
    pub stage: Stage,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Motion clip (BVH, CMU-Li CSV, DeepMimic JSON) to take poses from; default: CMU 131_01 from
    /// the shared data if present, else a procedural motion.
    #[arg(long)]
    pub clip: Option<PathBuf>,
    /// Times every frame is run per algorithm.
    #[arg(long, default_value_t = 20)]
    pub passes: usize,
    /// Frames to time (60 Hz). `dynamics`: at most this many frames of the clip (default 600);
    /// the other stages replay the clip, looping it, for this many frames (default 3000).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Model configuration (kinematic, old, old_tsn, full) for nets / physics / tsn / all.
    #[arg(long, default_value = "full")]
    pub config: String,
    /// Models folder holding `<config>/manifest.json` (default: `simucap_pipeline::default_models_dir()`:
    /// `$SIMUCAP_MODELS`, else the repository's `models/`).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// ONNX Runtime library to load (default: the nets crate's search order).
    #[arg(long)]
    pub ort_library: Option<PathBuf>,
    /// Frames run before timing starts (ONNX Runtime's first runs are slow); not in the statistics.
    #[arg(long, default_value_t = 60)]
    pub warmup: usize,
    /// Print the resident set size every this many frames (memory soak; 0 = never).
    #[arg(long, default_value_t = 0)]
    pub rss_every: usize,
    /// Also write the replayed inputs and this run's results into DIR for the Python reference
    /// (`benches/reference/run.sh`).
    #[arg(long, value_name = "DIR")]
    pub export: Option<PathBuf>,
}

const FPS: f32 = 60.0;

pub fn run(args: Args) -> Result<()> {
    match args.stage {
        Stage::Dynamics => dynamics_stage(&args),
        _ => stages::run(&args),
    }
}

/// Latency statistics of one timed call, nanoseconds.
struct Stats {
    name: &'static str,
    median: f64,
    p99: f64,
    mean: f64,
    calls: usize,
}

fn stats(name: &'static str, mut ns: Vec<f64>) -> Stats {
    ns.sort_by(f64::total_cmp);
    let n = ns.len().max(1);
    let pick = |p: f64| {
        ns.get(((n - 1) as f64 * p).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    let mean = ns.iter().sum::<f64>() / n as f64;
    Stats {
        name,
        median: pick(0.5),
        p99: pick(0.99),
        mean,
        calls: ns.len(),
    }
}

/// Time `f` on every frame, `passes` times.
fn time_each(passes: usize, frames: usize, mut f: impl FnMut(usize)) -> Vec<f64> {
    let mut out = Vec::with_capacity(passes * frames);
    // Warm-up pass (caches, branch predictors).
    for k in 0..frames {
        f(k);
    }
    for _ in 0..passes {
        for k in 0..frames {
            let t = Instant::now();
            f(k);
            out.push(t.elapsed().as_nanos() as f64);
        }
    }
    out
}

/// A clip's poses: the given file, else CMU 131_01 from the shared data, else procedural.
fn poses(args: &Args, body: &Body) -> Result<(Vec<Pose>, String)> {
    let path = match &args.clip {
        Some(p) => Some(p.clone()),
        None => {
            let p = simucap_motion::default_data_dir()
                .join("motion/cmu_subject131_bvh/scaled_131_01.bvh");
            p.exists().then_some(p)
        }
    };
    if let Some(path) = path {
        let src = simucap_motion::import(&path)
            .with_context(|| format!("importing {}", path.display()))?;
        let clip = simucap_motion::retarget(&src, body, FPS)
            .with_context(|| format!("retargeting {}", path.display()))?;
        let mut poses = clip.poses;
        poses.truncate(dynamics_frames(args).max(3));
        if poses.len() >= 3 {
            return Ok((poses, path.display().to_string()));
        }
    }
    Ok((
        procedural(dynamics_frames(args).max(3), body),
        "procedural (rest pose + smooth swing)".to_string(),
    ))
}

fn dynamics_frames(args: &Args) -> usize {
    args.frames.unwrap_or(600)
}

/// Rest pose plus a smooth walking-like motion: legs and arms swing in antiphase, knees and elbows
/// bend, the spine twists, the root bobs and turns slowly.
fn procedural(frames: usize, body: &Body) -> Vec<Pose> {
    let root0 = body.offsets[0];
    (0..frames)
        .map(|k| {
            let t = k as f32 / FPS;
            let ph = 2.0 * std::f32::consts::PI * 0.9 * t; // 0.9 Hz gait cycle
            let mut pose = Pose::rest(root0 + Vec3::new(0.0, 0.03 * (2.0 * ph).sin(), 1.2 * t));
            let mut set = |j: Joint, q: Quat| pose.local[j.index()] = q;
            set(
                Joint::Pelvis,
                Quat::from_rotation_y(0.2 * (0.3 * ph).sin())
                    * Quat::from_rotation_z(0.05 * ph.sin()),
            );
            set(Joint::LHip, Quat::from_rotation_x(0.45 * ph.sin()));
            set(Joint::RHip, Quat::from_rotation_x(-0.45 * ph.sin()));
            set(
                Joint::LKnee,
                Quat::from_rotation_x(0.6 * (1.0 - ph.cos()).max(0.0) * 0.5),
            );
            set(
                Joint::RKnee,
                Quat::from_rotation_x(0.6 * (1.0 + ph.cos()).max(0.0) * 0.5),
            );
            set(Joint::Spine2, Quat::from_rotation_y(0.1 * ph.sin()));
            set(
                Joint::LShoulder,
                Quat::from_rotation_z(-1.2) * Quat::from_rotation_x(-0.4 * ph.sin()),
            );
            set(
                Joint::RShoulder,
                Quat::from_rotation_z(1.2) * Quat::from_rotation_x(0.4 * ph.sin()),
            );
            set(Joint::LElbow, Quat::from_rotation_y(0.3 + 0.2 * ph.sin()));
            set(Joint::RElbow, Quat::from_rotation_y(-0.3 + 0.2 * ph.sin()));
            set(Joint::Head, Quat::from_rotation_x(0.05 * (2.0 * ph).sin()));
            pose
        })
        .collect()
}

/// Configurations of the poses, and velocities / accelerations by finite differences on the
/// manifold (`v_k = (q_{k+1} ⊖ q_k) / dt`, `a_k = (v_{k+1} − v_k) / dt`).
/// Per-frame configurations, velocities and accelerations.
type Trajectory = (Vec<[f64; NQ]>, Vec<[f64; NV]>, Vec<[f64; NV]>);

fn trajectory(model: &Model, poses: &[Pose]) -> Trajectory {
    let dt = 1.0 / f64::from(FPS);
    let q: Vec<[f64; NQ]> = poses.iter().map(|p| model.q_from_pose(p)).collect();
    let v: Vec<[f64; NV]> = q
        .windows(2)
        .map(|w| {
            let mut d = [0.0; NV];
            dynamics::difference(&w[0], &w[1], &mut d);
            d.map(|x| x / dt)
        })
        .collect();
    let a: Vec<[f64; NV]> = v
        .windows(2)
        .map(|w| {
            let mut d = [0.0; NV];
            for i in 0..NV {
                d[i] = (w[1][i] - w[0][i]) / dt;
            }
            d
        })
        .collect();
    let n = a.len();
    let q = q[..n].to_vec();
    let v = v[..n].to_vec();
    (q, v, a)
}

fn dynamics_stage(args: &Args) -> Result<()> {
    let body = Body::default();
    let model = Model::from_body(&body);
    let mut data = Data::new(&model);
    let (poses, source) = poses(args, &body)?;
    let (q, v, a) = trajectory(&model, &poses);
    let frames = q.len();
    // Torques that reproduce the clip's accelerations: ABA's input.
    let tau: Vec<[f64; NV]> = (0..frames)
        .map(|k| *dynamics::rnea(&model, &mut data, &q[k], &v[k], &a[k]))
        .collect();
    let passes = args.passes.max(1);
    let timer_overhead = stats("timer", time_each(passes, frames, |_| {})).median;

    let mut results = Vec::new();
    results.push(stats(
        "rnea",
        time_each(passes, frames, |k| {
            black_box(dynamics::rnea(
                &model,
                &mut data,
                black_box(&q[k]),
                &v[k],
                &a[k],
            ));
        }),
    ));
    results.push(stats(
        "nonlinear_effects",
        time_each(passes, frames, |k| {
            black_box(dynamics::nonlinear_effects(
                &model,
                &mut data,
                black_box(&q[k]),
                &v[k],
            ));
        }),
    ));
    results.push(stats(
        "crba",
        time_each(passes, frames, |k| {
            black_box(dynamics::crba(&model, &mut data, black_box(&q[k])));
        }),
    ));
    results.push(stats(
        "aba",
        time_each(passes, frames, |k| {
            black_box(dynamics::aba(
                &model,
                &mut data,
                black_box(&q[k]),
                &v[k],
                &tau[k],
            ));
        }),
    ));
    // The optimiser's per-frame kinematics: placements, velocities, 8 foot contact points'
    // Jacobians and J̇ v (PIP: 4 points per foot at the corners of a 0.2 m square).
    let mut jac = [[0.0; NV]; 3];
    results.push(stats(
        "contact_kinematics_8pts",
        time_each(passes, frames, |k| {
            dynamics::forward_kinematics_v(&model, &mut data, black_box(&q[k]), &v[k]);
            for foot in [Joint::LFoot, Joint::RFoot] {
                for (x, z) in [(-0.1, -0.1), (-0.1, 0.1), (0.1, -0.1), (0.1, 0.1)] {
                    let p = glam::DVec3::new(x, -0.05, z);
                    dynamics::point_jacobian(&model, &data, foot, p, &mut jac);
                    black_box(dynamics::frame_classical_acceleration(&data, foot, p));
                    black_box(&jac);
                }
            }
        }),
    ));
    // --- physics step (simucap-physics) ---------------------------------------------------
    // One full step of the physics optimiser (dynamics terms, dual PD, condensation, QP with the
    // default solver (the dense interior point; Clarabel as fallback),
    // semi-implicit Euler) tracking the clip: the clip's rotations and FK joint velocities as the
    // "network" outputs, contact labels from foot height and speed. Each pass restarts from the
    // clip's first pose (the reset is timed with frame 0; the median does not see it).
    {
        use simucap_physics::reference::{estimate_floor, frames_from_poses, ContactLabels};
        let n = poses.len().min(frames + 1);
        let floor = estimate_floor(&body, &poses[..n]);
        let kin = frames_from_poses(&body, &poses[..n], FPS, floor, ContactLabels::default());
        let cfg = simucap_physics::PhysicsConfig {
            floor_height: f64::from(floor),
            ..Default::default()
        };
        let mut opt = simucap_physics::PhysicsOptimiser::new(&body, cfg)
            .context("building the physics optimiser")?;
        let root_v = kin
            .get(1)
            .map(|f| f.joint_velocity[0])
            .unwrap_or(Vec3::ZERO);
        results.push(stats(
            "physics_step",
            time_each(passes, n - 1, |k| {
                if k == 0 {
                    opt.reset(&poses[0], root_v);
                }
                black_box(opt.step(black_box(&kin[k + 1])));
            }),
        ));
    }
    // --- end physics step -------------------------------------------------------------------

    if args.json {
        let rows: Vec<_> = results
            .iter()
            .map(|s| json!({"name": s.name, "median_us": s.median / 1e3, "p99_us": s.p99 / 1e3, "mean_us": s.mean / 1e3, "calls": s.calls}))
            .collect();
        let out = json!({
            "stage": "dynamics",
            "source": source,
            "frames": frames,
            "passes": passes,
            "timer_overhead_us": timer_overhead / 1e3,
            "results": rows,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("stage dynamics: {frames} frames from {source}, {passes} passes, per call (timer overhead {:.3} us included)", timer_overhead / 1e3);
        println!(
            "{:<26}{:>12}{:>12}{:>12}",
            "algorithm", "median us", "p99 us", "mean us"
        );
        for s in &results {
            println!(
                "{:<26}{:>12.3}{:>12.3}{:>12.3}",
                s.name,
                s.median / 1e3,
                s.p99 / 1e3,
                s.mean / 1e3
            );
        }
    }
    Ok(())
}
