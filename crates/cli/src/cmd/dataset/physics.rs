//! `simucap dataset physics`: run the physics optimiser over every dataset sequence, driven by
//! perturbed ground truth, and write the root trajectories it produces (`FORMAT.md` §7) — the
//! training target of the TSN (paper eqs. 16–17).
//!
//! Per sequence (one optimiser each, sequences in parallel on `--jobs` threads):
//! - body `Body::new(subject_height, 23 h²)` (the body `dataset build` retargeted onto); if the
//!   stored offsets differ from it, the stored offsets are used (counted in the summary);
//! - floor = 2nd percentile over frames of the lowest of the eight contact points of the
//!   ground-truth pose (the physics' own contact points; same rule as the contact labels' floor);
//! - the state is reset to the ground-truth frame 0 (pose, root velocity), then each frame is
//!   stepped causally with a [`KinematicFrame`] from the ground truth, perturbed
//!   ([`Perturbation`]): rotations × small random rotations, joint velocities × s + white noise,
//!   contact labels randomly flipped then smoothed;
//! - recorded: the output root position and root velocity after each step.
//!
//! Deterministic given `--seed` (per-sequence seed `seed ^ FNV-1a-64(origin)`, SplitMix64), and
//! independent of `--jobs`.
use anyhow::{bail, Context, Result};
use glam::{Quat, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use simucap_body::{forward_kinematics, Body, Pose, NUM_JOINTS};
use simucap_dataset::{
    fnv1a64, read_sequence, write_physics, Index, Perturbation, PhysicsEntry, PhysicsIndex,
    PhysicsTrajectory, SequenceMeta, PHYSICS_DIR, PHYSICS_FORMAT_NAME, PHYSICS_FORMAT_VERSION,
    PHYSICS_TENSORS,
};
use simucap_physics::{KinematicFrame, PhysicsConfig, PhysicsOptimiser};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// GT root speeds below this are left out of the speed ratio (the ratio is meaningless at rest), m/s.
pub const RATIO_MIN_SPEED: f32 = 0.1;

#[derive(clap::Args, Debug)]
pub struct PhysicsArgs {
    /// A dataset folder written by `simucap dataset build`.
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Output folder (default DATA/physics; created, existing files overwritten).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Seed of the perturbation.
    #[arg(long, value_name = "SEED", default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (one optimiser per sequence).
    #[arg(long, value_name = "N", default_value_t = 2)]
    pub jobs: usize,
    /// Process only the first N frames of each sequence.
    #[arg(long, value_name = "N")]
    pub max_frames: Option<usize>,
    /// Drive the physics by trained networks instead of perturbed ground truth: the real
    /// pipeline of `--config` (its nets, then the physics optimiser) on each sequence's noisy
    /// IMU copy, from the models in DIR/<config>; records the pre-TSN root. Default output
    /// DATA/physics-<config>.
    #[arg(long, value_name = "DIR", requires = "config")]
    pub models: Option<PathBuf>,
    /// The configuration whose networks drive the physics (with --models): old, old_tsn or full.
    #[arg(long, value_name = "NAME", requires = "models")]
    pub config: Option<String>,
}

/// What drives the physics.
#[derive(Clone, Debug)]
pub enum Driver {
    /// Perturbed ground truth (the default).
    Truth(Perturbation),
    /// The real pipeline of `config` with the models in `models` (module docs of `pipeline_sequence`).
    Pipeline {
        models: PathBuf,
        config: simucap_pipeline::Config,
    },
}

/// Options of a run (the CLI arguments, plus the perturbation for tests).
#[derive(Clone, Debug)]
pub struct Options {
    pub seed: u64,
    pub jobs: usize,
    pub max_frames: Option<usize>,
    pub driver: Driver,
}

/// Per-frame values a sequence contributes to the pooled summary.
#[derive(Default)]
struct Pool {
    frames: usize,
    vel_err_sq: f64,
    vel_err_target_sq: f64,
    pos_err_sq: f64,
    ratios: Vec<f32>,
    target_ratios: Vec<f32>,
    offsets_replaced: usize,
}

/// One sequence processed.
struct Done {
    entry: PhysicsEntry,
    pool: Pool,
}

/// SplitMix64 (Steele, Lea & Flood 2014): small, fast, deterministic on every platform.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    fn normal3(&mut self, sigma: f32) -> Vec3 {
        let s = f64::from(sigma);
        Vec3::new(
            (self.normal() * s) as f32,
            (self.normal() * s) as f32,
            (self.normal() * s) as f32,
        )
    }
}

pub fn run(a: PhysicsArgs) -> Result<()> {
    let driver = match (&a.models, &a.config) {
        (Some(models), Some(name)) => {
            let config: simucap_pipeline::Config = name.parse().map_err(anyhow::Error::msg)?;
            if !config.has_physics() {
                bail!(
                    "--config {name}: that configuration runs no physics; use old, old_tsn or full"
                );
            }
            Driver::Pipeline {
                models: models.clone(),
                config,
            }
        }
        _ => Driver::Truth(Perturbation::default()),
    };
    let out = a.out.clone().unwrap_or_else(|| match &driver {
        Driver::Truth(_) => a.data.join(PHYSICS_DIR),
        Driver::Pipeline { config, .. } => a.data.join(format!("{PHYSICS_DIR}-{}", config.name())),
    });
    let opts = Options {
        seed: a.seed,
        jobs: a.jobs,
        max_frames: a.max_frames,
        driver,
    };
    let index = physics(&a.data, &out, &opts, true)?;
    print_summary(&index, &out);
    Ok(())
}

fn print_summary(index: &PhysicsIndex, out: &Path) {
    let s = |k: &str| index.summary.get(k).copied().unwrap_or(f64::NAN);
    println!(
        "wrote {} physics trajectories ({} frames) to {} in {:.1} s; {} failed",
        index.sequences.len(),
        index.frames,
        out.display(),
        index.seconds,
        index.failures.len()
    );
    println!(
        "root velocity vs ground truth, all frames: RMS error {:.3} m/s; |v_phys|/|v_gt| mean {:.3}, median {:.3} (over {} frames with |v_gt| >= {RATIO_MIN_SPEED} m/s)",
        s("rms_vel_error"),
        s("mean_speed_ratio"),
        s("median_speed_ratio"),
        s("ratio_frames")
    );
    println!(
        "root velocity vs the perturbed target s·v_gt: RMS error {:.3} m/s; |v_phys|/(s|v_gt|) mean {:.3}, median {:.3}",
        s("rms_vel_error_vs_target"),
        s("mean_target_ratio"),
        s("median_target_ratio"),
    );
    println!(
        "root position vs ground truth: RMS error {:.3} m; physics health: {} kinematic fallbacks, {} state resets, {} relaxed solves, {} dense fallbacks; offsets replaced in {} sequences",
        s("rms_pos_error"),
        s("kinematic_fallbacks"),
        s("state_resets"),
        s("relaxed_solves"),
        s("dense_fallbacks"),
        s("offsets_replaced"),
    );
    for (f, e) in &index.failures {
        println!("  failed: {f}: {e}");
    }
}

/// Run the physics over every sequence of the dataset in `data`, writing into `out`.
pub fn physics(data: &Path, out: &Path, opts: &Options, progress: bool) -> Result<PhysicsIndex> {
    let perturbation = match &opts.driver {
        Driver::Truth(p) => *p,
        Driver::Pipeline { .. } => Perturbation::none(),
    };
    perturbation
        .validate()
        .map_err(anyhow::Error::msg)
        .context("invalid perturbation")?;
    if opts.max_frames == Some(0) {
        bail!("--max-frames must be at least 1");
    }
    let t0 = Instant::now();
    let index = Index::read(data)
        .with_context(|| format!("reading the dataset index in {}", data.display()))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let config = PhysicsConfig::default();
    // Fails early on a bad configuration rather than once per sequence.
    PhysicsOptimiser::new(&Body::new(1.75, 70.0), config).context("building the optimiser")?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .context("setting up worker threads")?;
    let bar = if progress {
        ProgressBar::new(index.sequences.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} sequences (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let results: Vec<std::result::Result<Done, (String, String)>> = pool.install(|| {
        index
            .sequences
            .par_iter()
            .map(|meta| {
                let r = match &opts.driver {
                    Driver::Truth(p) => sequence(data, out, meta, opts, p, &config),
                    Driver::Pipeline { models, config } => {
                        pipeline_sequence(data, out, meta, opts, models, *config, index.fps)
                    }
                }
                .map_err(|e| (meta.file.clone(), format!("{e:#}")));
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();

    let mut sequences = Vec::new();
    let mut failures = Vec::new();
    let mut total = Pool::default();
    let mut health: BTreeMap<String, f64> = BTreeMap::new();
    for r in results {
        match r {
            Ok(d) => {
                total.frames += d.pool.frames;
                total.vel_err_sq += d.pool.vel_err_sq;
                total.vel_err_target_sq += d.pool.vel_err_target_sq;
                total.pos_err_sq += d.pool.pos_err_sq;
                total.ratios.extend_from_slice(&d.pool.ratios);
                total.target_ratios.extend_from_slice(&d.pool.target_ratios);
                total.offsets_replaced += d.pool.offsets_replaced;
                for (k, v) in &d.entry.health {
                    *health.entry(k.clone()).or_default() += *v as f64;
                }
                sequences.push(d.entry);
            }
            Err(f) => failures.push(f),
        }
    }
    let n = total.frames.max(1) as f64;
    let mut summary = BTreeMap::new();
    summary.insert("frames".into(), total.frames as f64);
    summary.insert("rms_vel_error".into(), (total.vel_err_sq / n).sqrt());
    summary.insert(
        "rms_vel_error_vs_target".into(),
        (total.vel_err_target_sq / n).sqrt(),
    );
    summary.insert("rms_pos_error".into(), (total.pos_err_sq / n).sqrt());
    summary.insert("ratio_frames".into(), total.ratios.len() as f64);
    summary.insert("ratio_min_speed".into(), f64::from(RATIO_MIN_SPEED));
    summary.insert("mean_speed_ratio".into(), mean(&total.ratios));
    summary.insert("median_speed_ratio".into(), median(&mut total.ratios));
    summary.insert("mean_target_ratio".into(), mean(&total.target_ratios));
    summary.insert(
        "median_target_ratio".into(),
        median(&mut total.target_ratios),
    );
    summary.insert("offsets_replaced".into(), total.offsets_replaced as f64);
    for k in [
        "kinematic_fallbacks",
        "state_resets",
        "relaxed_solves",
        "dense_fallbacks",
        "qp_failures",
        "bad_inputs",
        "clamped_inputs",
    ] {
        summary.insert(k.into(), health.get(k).copied().unwrap_or(0.0));
    }
    summary.retain(|_, v: &mut f64| v.is_finite());
    let mut build = BTreeMap::new();
    build.insert("tool".into(), tool());
    build.insert("seed".into(), opts.seed.to_string());
    build.insert(
        "max_frames".into(),
        opts.max_frames.map_or("all".into(), |m| m.to_string()),
    );
    build.insert("jobs".into(), opts.jobs.max(1).to_string());
    let description = match &opts.driver {
        Driver::Truth(_) => "physics optimiser outputs (simucap_physics) driven causally by perturbed ground truth (rotations + noise, joint velocities x s + noise, flipped/smoothed contact labels); not measured data".to_string(),
        Driver::Pipeline { models, config } => {
            build.insert("driver".into(), format!("pipeline {} ({})", config.name(), models.display()));
            format!("the pre-TSN root of the real pipeline `{}` (its trained networks, then the physics optimiser; simucap_pipeline) on each sequence's noisy IMU copy, from the models in {}; not measured data", config.name(), models.display())
        }
    };
    let pidx = PhysicsIndex {
        format: PHYSICS_FORMAT_NAME.into(),
        version: PHYSICS_FORMAT_VERSION,
        dataset_format: index.format.clone(),
        dataset_version: index.version,
        description,
        fps: index.fps,
        tensors: PHYSICS_TENSORS
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect(),
        build,
        perturbation,
        physics_config: format!("{config:?}"),
        seconds: t0.elapsed().as_secs_f64(),
        frames: total.frames,
        sequences,
        failures,
        summary,
    };
    pidx.write(out)
        .with_context(|| format!("writing {}/index.json", out.display()))?;
    Ok(pidx)
}

fn tool() -> String {
    format!("simucap {} (dataset physics)", env!("CARGO_PKG_VERSION"))
}

fn mean(v: &[f32]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().map(|x| f64::from(*x)).sum::<f64>() / v.len() as f64
}

fn median(v: &mut [f32]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f32::total_cmp);
    let m = v.len() / 2;
    if v.len().is_multiple_of(2) {
        (f64::from(v[m - 1]) + f64::from(v[m])) / 2.0
    } else {
        f64::from(v[m])
    }
}

/// The sequence id: the dataset file's stem (`seq/<id>.safetensors` → `<id>`).
fn sequence_id(file: &str) -> Result<String> {
    let id = Path::new(file)
        .file_name()
        .and_then(|s| s.to_str())
        .and_then(|s| s.strip_suffix(".safetensors"))
        .unwrap_or("");
    if id.is_empty() || id.contains(['/', '\\']) || id.starts_with('.') {
        bail!("cannot derive a sequence id from file name `{file}`");
    }
    Ok(id.to_string())
}

/// Floor height seen by the physics: the 2nd percentile over frames of the lowest contact point.
fn floor_height(body: &Body, poses: &[Pose], half_width: f64) -> f32 {
    let points = simucap_physics::contact_points(body, half_width);
    let mut lows: Vec<f32> = poses
        .iter()
        .map(|p| {
            let g = forward_kinematics(body, p);
            points
                .iter()
                .map(|c| {
                    let j = c.foot.ankle().index();
                    (g.positions[j] + g.rotations[j] * c.offset.as_vec3()).y
                })
                .fold(f32::INFINITY, f32::min)
        })
        .filter(|h| h.is_finite())
        .collect();
    if lows.is_empty() {
        return 0.0;
    }
    lows.sort_by(f32::total_cmp);
    lows[(lows.len() - 1) * 2 / 100]
}

fn sequence(
    data: &Path,
    out: &Path,
    meta: &SequenceMeta,
    opts: &Options,
    p: &Perturbation,
    config: &PhysicsConfig,
) -> Result<Done> {
    let id = sequence_id(&meta.file)?;
    let seq = read_sequence(&data.join(&meta.file))?;
    let frames = opts.max_frames.map_or(seq.frames, |m| m.min(seq.frames));
    if frames == 0 {
        bail!("sequence has no frames");
    }
    let mut poses = seq.poses();
    poses.truncate(frames);
    // The body the sequence was retargeted onto (dataset build: Body::new(h, 23 h²)).
    let h = if meta.subject_height.is_finite() && meta.subject_height > 0.0 {
        meta.subject_height
    } else {
        1.75
    };
    let mut body = Body::new(h, 23.0 * h * h);
    let stored = seq.offsets();
    let offsets_replaced = body
        .offsets
        .iter()
        .zip(stored.iter())
        .any(|(a, b)| (*a - *b).length() > 1e-3);
    if offsets_replaced {
        body.offsets = stored;
    }
    let floor = floor_height(&body, &poses, config.foot_half_width);
    let cfg = PhysicsConfig {
        floor_height: f64::from(floor),
        ..*config
    };
    let mut opt = PhysicsOptimiser::new(&body, cfg).context("building the optimiser")?;

    let seed = opts.seed ^ fnv1a64(meta.origin.as_bytes());
    let mut rng = Rng(seed);
    let scale = if p.scale_max > p.scale_min {
        p.scale_min + (p.scale_max - p.scale_min) * rng.uniform() as f32
    } else {
        p.scale_min
    };
    let rot_sigma = p.rotation_noise_deg.to_radians() / 3f32.sqrt();
    let vel = |t: usize, j: usize| -> Vec3 {
        let b = (t * NUM_JOINTS + j) * 3;
        seq.joint_vel
            .get(b..b + 3)
            .map_or(Vec3::ZERO, Vec3::from_slice)
    };
    let label = |t: usize, k: usize| seq.contact.get(t * 2 + k).copied().unwrap_or(0.0);
    let mut contact = [label(0, 0), label(0, 1)];

    opt.reset(&poses[0], vel(0, 0));
    let mut traj = PhysicsTrajectory {
        frames,
        root_pos: Vec::with_capacity(frames * 3),
        root_vel: Vec::with_capacity(frames * 3),
        scale,
    };
    let mut pool = Pool {
        frames,
        offsets_replaced: usize::from(offsets_replaced),
        ..Pool::default()
    };
    for (t, pose) in poses.iter().enumerate() {
        let mut frame = KinematicFrame::still(pose);
        for j in 0..NUM_JOINTS {
            if rot_sigma > 0.0 {
                let w = rng.normal3(rot_sigma);
                frame.local[j] = (pose.local[j] * Quat::from_scaled_axis(w)).normalize();
            }
            let mut v = vel(t, j) * scale;
            if p.velocity_noise > 0.0 {
                v += rng.normal3(p.velocity_noise);
            }
            frame.joint_velocity[j] = v;
        }
        for (k, c) in contact.iter_mut().enumerate() {
            let mut l = if label(t, k) >= 0.5 { 1.0 } else { 0.0 };
            if p.contact_flip > 0.0 && rng.uniform() < f64::from(p.contact_flip) {
                l = 1.0 - l;
            }
            *c += p.contact_alpha * (l - *c);
            frame.contact[k] = *c;
        }
        let o = opt.step(&frame);
        let (rp, rv) = (o.pose.root, o.root_velocity);
        traj.root_pos.extend_from_slice(&rp.to_array());
        traj.root_vel.extend_from_slice(&rv.to_array());
        let gt_v = vel(t, 0);
        let target = gt_v * scale;
        pool.vel_err_sq += f64::from((rv - gt_v).length_squared());
        pool.vel_err_target_sq += f64::from((rv - target).length_squared());
        pool.pos_err_sq += f64::from((rp - pose.root).length_squared());
        let g = gt_v.length();
        if g >= RATIO_MIN_SPEED {
            pool.ratios.push(rv.length() / g);
            if scale > 0.0 {
                pool.target_ratios.push(rv.length() / (g * scale));
            }
        }
    }
    let hl = opt.health();
    let mut health = BTreeMap::new();
    for (k, v) in [
        ("frames", hl.frames),
        ("qp_failures", hl.qp_failures),
        ("relaxed_solves", hl.relaxed_solves),
        ("kinematic_fallbacks", hl.kinematic_fallbacks),
        ("state_resets", hl.state_resets),
        ("bad_inputs", hl.bad_inputs),
        ("clamped_inputs", hl.clamped_inputs),
        ("dense_fallbacks", hl.dense_fallbacks),
    ] {
        health.insert(k.to_string(), v);
    }
    let metrics = sequence_metrics(&pool, frames, true);
    let mut m = base_metadata(meta, frames);
    m.insert("seed".into(), opts.seed.into());
    m.insert("sequence_seed".into(), seed.into());
    m.insert("scale".into(), f64::from(scale).into());
    m.insert(
        "perturbation".into(),
        serde_json::to_value(p).context("perturbation to JSON")?,
    );
    m.insert("physics_config".into(), format!("{cfg:?}").into());
    m.insert("floor_height".into(), f64::from(floor).into());
    m.insert("body_height".into(), f64::from(body.height).into());
    m.insert("body_mass".into(), f64::from(body.mass).into());
    m.insert(
        "description".into(),
        "physics optimiser outputs driven by perturbed ground truth".into(),
    );
    finish(
        out,
        id,
        meta,
        &traj,
        &m,
        (health, metrics),
        pool,
        seed,
        floor,
    )
}

/// Per-sequence tracking metrics of `pool` (`rms_vel_error_vs_target` only when there is a
/// target other than the truth). Undefined values (a ratio with no moving frame) are left out:
/// JSON has no NaN.
fn sequence_metrics(pool: &Pool, frames: usize, with_target: bool) -> BTreeMap<String, f64> {
    let n = frames as f64;
    let mut metrics = BTreeMap::new();
    metrics.insert("rms_vel_error".into(), (pool.vel_err_sq / n).sqrt());
    if with_target {
        metrics.insert(
            "rms_vel_error_vs_target".into(),
            (pool.vel_err_target_sq / n).sqrt(),
        );
    }
    metrics.insert("rms_pos_error".into(), (pool.pos_err_sq / n).sqrt());
    metrics.insert("mean_speed_ratio".into(), mean(&pool.ratios));
    metrics.insert("ratio_frames".into(), pool.ratios.len() as f64);
    metrics.retain(|_, v: &mut f64| v.is_finite());
    metrics
}

/// The metadata keys every physics file has (FORMAT.md §7), whatever drove it.
fn base_metadata(meta: &SequenceMeta, frames: usize) -> serde_json::Map<String, serde_json::Value> {
    let mut m = serde_json::Map::new();
    m.insert("sequence".into(), meta.file.clone().into());
    m.insert("origin".into(), meta.origin.clone().into());
    m.insert("split".into(), meta.split.name().into());
    m.insert("licence_class".into(), meta.licence_class.clone().into());
    m.insert("frames".into(), frames.into());
    m.insert("tool".into(), tool().into());
    m
}

/// Writes a sequence's physics file and builds its index entry.
#[allow(clippy::too_many_arguments)] // one call per driver; a struct would only rename them
fn finish(
    out: &Path,
    id: String,
    meta: &SequenceMeta,
    traj: &PhysicsTrajectory,
    m: &serde_json::Map<String, serde_json::Value>,
    (health, metrics): (BTreeMap<String, u64>, BTreeMap<String, f64>),
    pool: Pool,
    seed: u64,
    floor_height: f32,
) -> Result<Done> {
    let file = format!("{id}.safetensors");
    write_physics(&out.join(&file), traj, m)?;
    Ok(Done {
        entry: PhysicsEntry {
            id,
            file,
            sequence: meta.file.clone(),
            split: meta.split,
            frames: traj.frames,
            scale: traj.scale,
            seed,
            floor_height,
            health,
            metrics,
        },
        pool,
    })
}

thread_local! {
    /// Each worker's pipeline, rebuilt only when a sequence's body differs from the last one's.
    static PIPELINE: std::cell::RefCell<Option<(Body, simucap_pipeline::Pipeline)>> =
        const { std::cell::RefCell::new(None) };
}

/// One sequence through the real pipeline of `config` (the `--models` driver): the dataset's noisy
/// IMU copy, already calibrated (`simucap_eval::EvalSequence::from_dataset`), stepped causally
/// from the first true pose and velocity sites exactly as `simucap eval` does
/// (`simucap_eval::run_sequence`); recorded per frame: the root before the TSN
/// (`PoseFrame::physics_root`) and its velocity `(p(t) − p(t−1)) · fps` (the TSN's input; frame 0:
/// the first true root velocity). The files and index entries are those of the truth driver, with
/// scale 1 and no perturbation; the health keys are the pipeline's (`physics_fallbacks`,
/// `non_finite_guards`, `net_resets`, and `state_resets` = net resets, which the TSN's training
/// reads to leave out diverged runs).
fn pipeline_sequence(
    data: &Path,
    out: &Path,
    meta: &SequenceMeta,
    opts: &Options,
    models: &Path,
    config: simucap_pipeline::Config,
    fps: f32,
) -> Result<Done> {
    use simucap_eval::runner::{run_sequence, velocity_sites, RunOptions};
    let id = sequence_id(&meta.file)?;
    let seq = read_sequence(&data.join(&meta.file))?;
    let mut eseq = simucap_eval::EvalSequence::from_dataset(
        &meta.origin,
        &meta.source,
        &meta.activity,
        &meta.licence_class,
        meta.subject_height,
        &seq,
        simucap_eval::Imu::Noisy,
        fps,
    )?;
    if let Some(m) = opts.max_frames {
        eseq.truncate(m.max(4));
    }
    let frames = eseq.frames();
    let run = RunOptions {
        models_dir: models.to_path_buf(),
        config,
        ort_library: None,
        workers: 1,
    };
    let sites = velocity_sites(&run);
    let result = PIPELINE.with(|cell| -> Result<simucap_eval::SequenceResult> {
        let mut slot = cell.borrow_mut();
        let reuse = matches!(&*slot, Some((b, _)) if b.offsets == eseq.body.offsets && b.mass == eseq.body.mass);
        if !reuse {
            let p = simucap_pipeline::Pipeline::new(
                &simucap_pipeline::PipelineOptions {
                    models_dir: models.to_path_buf(),
                    config,
                    ort_library: None,
                    threads: 1,
                },
                &eseq.body,
            )?;
            *slot = Some((eseq.body.clone(), p));
        }
        let Some((_, pipe)) = slot.as_mut() else {
            bail!("no pipeline");
        };
        Ok(run_sequence(pipe, &eseq, sites.as_ref()))
    })?;
    if let Some(e) = &result.error {
        bail!("pipeline: {e}");
    }
    if result.physics_root.len() != frames {
        bail!(
            "pipeline gave {} frames of {frames}",
            result.physics_root.len()
        );
    }
    let vel = |t: usize| -> Vec3 {
        let b = t * NUM_JOINTS * 3;
        seq.joint_vel
            .get(b..b + 3)
            .map_or(Vec3::ZERO, Vec3::from_slice)
    };
    let mut traj = PhysicsTrajectory {
        frames,
        root_pos: Vec::with_capacity(frames * 3),
        root_vel: Vec::with_capacity(frames * 3),
        scale: 1.0,
    };
    let mut pool = Pool {
        frames,
        ..Pool::default()
    };
    for (t, &rp) in result.physics_root.iter().enumerate() {
        let rv = if t == 0 {
            vel(0)
        } else {
            (rp - result.physics_root[t - 1]) * fps
        };
        traj.root_pos.extend_from_slice(&rp.to_array());
        traj.root_vel.extend_from_slice(&rv.to_array());
        let gt_v = vel(t);
        let e = f64::from((rv - gt_v).length_squared());
        pool.vel_err_sq += e;
        pool.vel_err_target_sq += e;
        pool.pos_err_sq += f64::from((rp - eseq.poses[t].root).length_squared());
        let g = gt_v.length();
        if g >= RATIO_MIN_SPEED {
            pool.ratios.push(rv.length() / g);
            pool.target_ratios.push(rv.length() / g);
        }
    }
    let h = result.health;
    let mut health = BTreeMap::new();
    for (k, v) in [
        ("frames", frames as u64),
        ("physics_fallbacks", h.physics_fallbacks),
        ("non_finite_guards", h.non_finite_guards),
        ("net_resets", h.net_resets),
        ("state_resets", h.net_resets),
        ("held_sensor_samples", h.held_sensor_samples),
    ] {
        health.insert(k.to_string(), v);
    }
    let metrics = sequence_metrics(&pool, frames, false);
    let mut m = base_metadata(meta, frames);
    m.insert(
        "driver".into(),
        format!("pipeline {}", config.name()).into(),
    );
    m.insert("models".into(), models.display().to_string().into());
    m.insert(
        "description".into(),
        "the pre-TSN root of the real pipeline on the noisy IMU copy".into(),
    );
    finish(out, id, meta, &traj, &m, (health, metrics), pool, 0, 0.0)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use simucap_dataset::{build, read_physics, BuildOptions, PerformerSource};

    fn tiny(dir: &Path) {
        let source = PerformerSource {
            clips: vec![(1, 6.0, 1.75), (2, 4.0, 1.62)],
        };
        let report = build(&source, dir, &BuildOptions::default(), &|_| {}).unwrap();
        assert!(report.failures.is_empty(), "{:?}", report.failures);
    }

    fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "safetensors"))
            .map(|p| {
                (
                    p.file_name().unwrap().to_string_lossy().to_string(),
                    std::fs::read(&p).unwrap(),
                )
            })
            .collect();
        v.sort();
        v
    }

    #[test]
    fn physics_on_the_tiny_performer_dataset() {
        let root = std::env::temp_dir().join(format!("simucap_dsphys_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let ds = root.join("ds");
        tiny(&ds);
        let index = Index::read(&ds).unwrap();

        // Default perturbation, twice (1 and 2 jobs): identical bytes.
        let opts = Options {
            seed: 3,
            jobs: 1,
            max_frames: None,
            driver: Driver::Truth(Perturbation::default()),
        };
        let a = physics(&ds, &root.join("a"), &opts, false).unwrap();
        let b = physics(
            &ds,
            &root.join("b"),
            &Options {
                jobs: 2,
                ..opts.clone()
            },
            false,
        )
        .unwrap();
        assert!(a.failures.is_empty(), "{:?}", a.failures);
        assert_eq!(a.frames, b.frames);
        assert_eq!(a.summary, b.summary);
        assert_eq!(a.sequences.len(), index.sequences.len());
        let (fa, fb) = (files(&root.join("a")), files(&root.join("b")));
        assert_eq!(fa.len(), index.sequences.len());
        assert_eq!(fa, fb, "not deterministic");
        // Another seed gives other files.
        let c = physics(
            &ds,
            &root.join("c"),
            &Options {
                seed: 4,
                ..opts.clone()
            },
            false,
        )
        .unwrap();
        assert_ne!(files(&root.join("c")), fa);
        assert_ne!(c.sequences[0].scale, a.sequences[0].scale);

        let back = PhysicsIndex::read(&root.join("a")).unwrap();
        assert_eq!(back.frames, a.frames);
        for (e, meta) in a.sequences.iter().zip(&index.sequences) {
            let (traj, m) = read_physics(&root.join("a").join(&e.file)).unwrap();
            assert_eq!(traj.frames, meta.frames);
            assert_eq!(traj.root_pos.len(), meta.frames * 3);
            assert!(traj.root_vel.iter().all(|v| v.is_finite()));
            assert!((0.7..=1.3).contains(&traj.scale), "{}", traj.scale);
            assert_eq!(m.get("seed").and_then(|v| v.as_u64()), Some(3));
            assert_eq!(e.health["kinematic_fallbacks"], 0, "{e:?}");
        }

        // No perturbation: the physics root velocity tracks the ground truth.
        let none = physics(
            &ds,
            &root.join("n"),
            &Options {
                driver: Driver::Truth(Perturbation::none()),
                ..opts.clone()
            },
            false,
        )
        .unwrap();
        let s = &none.summary;
        eprintln!("unperturbed summary: {s:?}");
        eprintln!("perturbed summary: {:?}", a.summary);
        for e in &none.sequences {
            assert_eq!(e.scale, 1.0);
        }
        // The ground-truth root speed over the same frames: the error must be well below "predict
        // zero".
        let mut gt_sq = 0.0f64;
        let mut n = 0usize;
        for meta in &index.sequences {
            let seq = read_sequence(&ds.join(&meta.file)).unwrap();
            for t in 0..seq.frames {
                let b = t * NUM_JOINTS * 3;
                gt_sq += f64::from(Vec3::from_slice(&seq.joint_vel[b..b + 3]).length_squared());
                n += 1;
            }
        }
        let gt_rms = (gt_sq / n as f64).sqrt();
        eprintln!("ground-truth RMS root speed {gt_rms:.3} m/s");
        // Measured on these two clips (2026-12-17, default PhysicsConfig): RMS error 0.401 m/s
        // (GT RMS root speed 0.957 m/s), median |v_phys|/|v_gt| 0.81, mean 0.83 (the optimiser
        // lags and under-shoots the reference speed); the bounds leave a margin.
        assert!(s["rms_vel_error"] < 0.5, "{s:?}");
        assert!(s["rms_vel_error"] < 0.75 * gt_rms, "{s:?} vs {gt_rms}");
        assert!((0.7..1.15).contains(&s["median_speed_ratio"]), "{s:?}");
        assert_eq!(s["kinematic_fallbacks"], 0.0, "{s:?}");

        // --max-frames truncates; a broken sequence file is a listed failure, not a panic.
        let f = &index.sequences[0].file;
        std::fs::write(ds.join(f), b"not a safetensors file").unwrap();
        let t = physics(
            &ds,
            &root.join("t"),
            &Options {
                max_frames: Some(30),
                ..opts
            },
            false,
        )
        .unwrap();
        assert_eq!(t.failures.len(), 1);
        assert!(t.failures[0].0 == *f);
        assert!(t.sequences.iter().all(|e| e.frames == 30));
        assert!(physics(
            &root.join("missing"),
            &root.join("m"),
            &Options {
                seed: 0,
                jobs: 1,
                max_frames: None,
                driver: Driver::Truth(Perturbation::default())
            },
            false
        )
        .is_err());
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// The `--models` driver: the real pipeline (the pipeline crate's tiny fixture models of
    /// `old`) on the tiny performer dataset. Deterministic across job counts; the stored root is
    /// the pipeline's pre-TSN root, which `simucap eval`'s runner reproduces; `kinematic` (no
    /// physics) is refused by the CLI.
    #[test]
    fn pipeline_driver_records_the_pipelines_pre_tsn_root() {
        match simucap_nets::runtime(None) {
            Ok(_) => {}
            Err(e) if std::env::var_os("CI").is_some() => {
                panic!("CI is set but ONNX Runtime is not available: {e}")
            }
            Err(e) => {
                eprintln!("SKIPPED pipeline_driver_records_the_pipelines_pre_tsn_root: {e}");
                return;
            }
        }
        let models =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../pipeline/tests/fixtures/models");
        let root = std::env::temp_dir().join(format!("simucap_dsphys_pipe_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let ds = root.join("ds");
        tiny(&ds);
        let index = Index::read(&ds).unwrap();
        let opts = Options {
            seed: 0,
            jobs: 1,
            max_frames: Some(90),
            driver: Driver::Pipeline {
                models: models.clone(),
                config: simucap_pipeline::Config::Old,
            },
        };
        let a = physics(&ds, &root.join("a"), &opts, false).unwrap();
        let b = physics(
            &ds,
            &root.join("b"),
            &Options {
                jobs: 2,
                ..opts.clone()
            },
            false,
        )
        .unwrap();
        assert!(a.failures.is_empty(), "{:?}", a.failures);
        assert_eq!(a.sequences.len(), index.sequences.len());
        assert!(
            a.description.contains("pipeline `old`"),
            "{}",
            a.description
        );
        assert_eq!(
            files(&root.join("a")),
            files(&root.join("b")),
            "not deterministic"
        );
        assert_eq!(a.summary, b.summary);
        // The first sequence again, through the evaluation runner directly.
        let meta = &index.sequences[0];
        let seq = read_sequence(&ds.join(&meta.file)).unwrap();
        let mut eseq = simucap_eval::EvalSequence::from_dataset(
            &meta.origin,
            &meta.source,
            &meta.activity,
            &meta.licence_class,
            meta.subject_height,
            &seq,
            simucap_eval::Imu::Noisy,
            index.fps,
        )
        .unwrap();
        eseq.truncate(90);
        let run = simucap_eval::RunOptions {
            models_dir: models.clone(),
            config: simucap_pipeline::Config::Old,
            ort_library: None,
            workers: 1,
        };
        let mut pipe = simucap_pipeline::Pipeline::new(
            &simucap_pipeline::PipelineOptions {
                models_dir: models,
                config: simucap_pipeline::Config::Old,
                ort_library: None,
                threads: 1,
            },
            &eseq.body,
        )
        .unwrap();
        let r = simucap_eval::run_sequence(
            &mut pipe,
            &eseq,
            simucap_eval::runner::velocity_sites(&run).as_ref(),
        );
        let (traj, _) = read_physics(&root.join("a").join(&a.sequences[0].file)).unwrap();
        assert_eq!(traj.frames, 90);
        for (t, p) in r.physics_root.iter().enumerate() {
            assert_eq!(&traj.root_pos[3 * t..3 * t + 3], &p.to_array(), "frame {t}");
        }
        // Without a TSN the pre-TSN root is the output root.
        assert!(r.physics_root.iter().all(|p| p.is_finite()));
        std::fs::remove_dir_all(&root).unwrap();
    }
}
