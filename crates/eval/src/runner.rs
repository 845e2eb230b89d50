//! The runner: the real per-frame pipeline (`simucap_pipeline::Pipeline`) over a list of
//! sequences, per sequence and pooled, in parallel.
//!
//! Each worker thread owns its own `Pipeline` (ONNX sessions single-threaded, so two workers use
//! two cores); a worker rebuilds it only when the next sequence's body differs from the last one's
//! (the pipeline is built for one body). Sequences are handed out longest first, so the workers
//! finish together.
//!
//! Per sequence: `pipeline.reset_with(first ground-truth pose, its velocity sites)` — the
//! networks' learned initial state is trained from the window's first true pose and first true
//! velocity-site vector (`models/training/simucap_train/data.py`: "init-net inputs are the targets
//! at the window's first frame"), PIP and TransPose evaluate from the first true pose too, and
//! most clips start neither in a T-pose nor standing still, so a T-pose / zero-velocity reset would
//! give the recurrent state a start it was never trained on. The velocity sites are those the
//! manifest names (`layout.velocity_sites.joints`), from the one-sided difference of the true joint
//! positions at frame 0 (the dataset's `joint_vel` rule), `R_rootᵀ v_0` for the root and
//! `R_rootᵀ (v_j − v_0)` for the others; a manifest without them gets `reset` (zero velocity). The
//! reset pose includes the true root position, so the global metrics measure how far the
//! prediction drifts from the true start. Then one `step` per frame with the synthesised, already
//! calibrated sensor frame (see `sequence`), and [`score`](crate::score::score) on the whole
//! output.
use crate::score::Metrics;
use crate::score::{score, Prediction, Scores};
use crate::sequence::{global_rotations, EvalSequence};
use crate::EvalError;
use glam::Vec3;
use serde::Serialize;
use simucap_body::{Body, NUM_JOINTS, NUM_SENSORS};
use simucap_pipeline::{CalibratedFrame, Config, InputFrame, Pipeline, PipelineOptions, VEL_DIM};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// How to run one configuration.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Folder holding `<config>/manifest.json`.
    pub models_dir: PathBuf,
    pub config: Config,
    /// Explicit ONNX Runtime library (else the nets crate's search order).
    pub ort_library: Option<PathBuf>,
    /// Worker threads (0 = all cores); each owns a pipeline with single-threaded sessions.
    pub workers: usize,
}

/// Health counters of the pipeline, summed over the sequence's frames' final report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct HealthSummary {
    pub held_sensor_samples: u64,
    pub time_gaps: u64,
    pub physics_fallbacks: u64,
    pub non_finite_guards: u64,
    pub net_resets: u64,
}

impl HealthSummary {
    fn merge(&mut self, o: &HealthSummary) {
        self.held_sensor_samples += o.held_sensor_samples;
        self.time_gaps += o.time_gaps;
        self.physics_fallbacks += o.physics_fallbacks;
        self.non_finite_guards += o.non_finite_guards;
        self.net_resets += o.net_resets;
    }
}

/// One sequence's result.
#[derive(Clone, Debug, Serialize)]
pub struct SequenceResult {
    pub name: String,
    pub source: String,
    pub activity: String,
    pub licence_class: String,
    pub frames: usize,
    pub metrics: Metrics,
    /// The pipeline's health counters at the sequence's last frame.
    pub health: HealthSummary,
    /// Time spent in `Pipeline::step`, summed over the frames, ns.
    pub step_ns: u64,
    /// Set when the pipeline failed on this sequence (it is then left out of the pooled scores).
    pub error: Option<String>,
    #[serde(skip)]
    pub scores: Scores,
    /// Per frame: global MPJPE, mm (for the error-over-time plot).
    #[serde(skip)]
    pub mpjpe_over_time_mm: Vec<f32>,
    /// Per frame: root-aligned joint position error, cm.
    #[serde(skip)]
    pub root_aligned_over_time_cm: Vec<f32>,
    /// Per frame: the root before the TSN (`PoseFrame::physics_root`), world, m.
    #[serde(skip)]
    pub physics_root: Vec<Vec3>,
}

/// One configuration's results.
#[derive(Clone, Debug, Serialize)]
pub struct ConfigResult {
    pub config: String,
    pub models_version: String,
    pub workers: usize,
    /// Frames evaluated (successful sequences).
    pub frames: u64,
    /// Wall-clock seconds of the whole run (pipeline construction included).
    pub wall_s: f64,
    /// `frames / wall_s`.
    pub frames_per_s: f64,
    /// Mean time of one `Pipeline::step`, µs (single thread).
    pub mean_step_us: f64,
    /// Pooled over the successful sequences.
    pub overall: Metrics,
    pub health: HealthSummary,
    pub failed_sequences: usize,
    pub sequences: Vec<SequenceResult>,
    #[serde(skip)]
    pub scores: Scores,
}

fn pipeline_for(opts: &RunOptions, body: &Body) -> Result<Pipeline, EvalError> {
    let p = PipelineOptions {
        models_dir: opts.models_dir.clone(),
        config: opts.config,
        ort_library: opts.ort_library.clone(),
        threads: 1,
    };
    Pipeline::new(&p, body).map_err(|e| EvalError::Pipeline {
        config: opts.config.name().to_string(),
        message: e.to_string(),
    })
}

/// The velocity-site joints the models' init nets take (`layout.velocity_sites.joints` of
/// `<models_dir>/<config>/manifest.json`), `None` when the manifest does not name six.
pub fn velocity_sites(opts: &RunOptions) -> Option<[usize; NUM_SENSORS]> {
    let path = opts
        .models_dir
        .join(opts.config.name())
        .join("manifest.json");
    let text = std::fs::read_to_string(path).ok()?;
    let m: serde_json::Value = serde_json::from_str(&text).ok()?;
    let joints: Vec<usize> = m["layout"]["velocity_sites"]["joints"]
        .as_array()?
        .iter()
        .map(|v| v.as_u64().map(|j| j as usize).filter(|&j| j < NUM_JOINTS))
        .collect::<Option<_>>()?;
    joints.try_into().ok()
}

/// The init nets' velocity-site vector at frame 0 of `seq` (module docs).
pub fn initial_velocity(seq: &EvalSequence, sites: &[usize; NUM_SENSORS]) -> [f32; VEL_DIM] {
    let mut out = [0.0f32; VEL_DIM];
    if seq.joints.len() < 2 {
        return out;
    }
    let fps = seq.fps;
    let v: [Vec3; NUM_JOINTS] =
        std::array::from_fn(|j| (seq.joints[1][j] - seq.joints[0][j]) * fps);
    let rt = seq.rotations[0][0].inverse();
    for (k, &j) in sites.iter().enumerate() {
        let w = if k == 0 {
            rt * v[0]
        } else {
            rt * (v[j] - v[0])
        };
        out[3 * k..3 * k + 3].copy_from_slice(&w.to_array());
    }
    out
}

/// Run one sequence through `pipe`; `sites` are the models' velocity sites ([`velocity_sites`]).
pub fn run_sequence(
    pipe: &mut Pipeline,
    seq: &EvalSequence,
    sites: Option<&[usize; NUM_SENSORS]>,
) -> SequenceResult {
    let n = seq.frames();
    let mut pred = Prediction {
        joints: Vec::with_capacity(n),
        rotations: Vec::with_capacity(n),
        root: Vec::with_capacity(n),
        contact: Vec::with_capacity(n),
    };
    let mut health = HealthSummary::default();
    let mut physics_root = Vec::with_capacity(n);
    let mut step_ns = 0u64;
    let mut error = None;
    if let Some(first) = seq.poses.first() {
        match sites {
            // An init-graph failure is counted in the health's `net_resets` (reported).
            Some(sites) => {
                let _ = pipe.reset_with(first, &initial_velocity(seq, sites));
            }
            None => pipe.reset(first),
        }
    }
    for (k, s) in seq.sensors.iter().enumerate() {
        let input = InputFrame {
            time_us: seq.time_us(k),
            frame: CalibratedFrame {
                bone: s.bone,
                acceleration: s.acceleration,
            },
            present: s.present,
        };
        let t0 = Instant::now();
        let out = pipe.step(&input);
        step_ns += t0.elapsed().as_nanos() as u64;
        match out {
            Ok(f) => {
                pred.joints.push(f.joints);
                pred.rotations.push(global_rotations(&f.local));
                pred.root.push(f.root);
                physics_root.push(f.physics_root);
                pred.contact.push(f.contact);
                health = HealthSummary {
                    held_sensor_samples: f.health.held_sensor_samples,
                    time_gaps: f.health.time_gaps,
                    physics_fallbacks: f.health.physics_fallbacks,
                    non_finite_guards: f.health.non_finite_guards,
                    net_resets: f.health.net_resets,
                };
            }
            Err(e) => {
                error = Some(format!("frame {k}: {e}"));
                break;
            }
        }
    }
    let scores = score(seq, &pred);
    let series = |f: &dyn Fn(usize) -> f32| (0..pred.joints.len()).map(f).collect::<Vec<f32>>();
    let mpjpe_over_time_mm = series(&|k| {
        crate::metrics::mpjpe_mm(&pred.joints[k..=k], &seq.joints[k..=k])
            .value()
            .unwrap_or(0.0) as f32
    });
    let root_aligned_over_time_cm = series(&|k| {
        crate::metrics::root_aligned_error_cm(
            &pred.rotations[k..=k],
            &seq.rotations[k..=k],
            &seq.body.offsets,
        )
        .value()
        .unwrap_or(0.0) as f32
    });
    SequenceResult {
        name: seq.name.clone(),
        source: seq.source.clone(),
        activity: seq.activity.clone(),
        licence_class: seq.licence_class.clone(),
        frames: n,
        metrics: scores.metrics(),
        health,
        step_ns,
        error,
        scores,
        mpjpe_over_time_mm,
        root_aligned_over_time_cm,
        physics_root,
    }
}

/// Evaluate one configuration over `seqs`. `progress(frames)` is called from the workers with the
/// number of frames just finished. Fails only when the pipeline cannot be built (models missing or
/// mismatched); a sequence on which the pipeline fails is reported in its result.
pub fn evaluate(
    opts: &RunOptions,
    seqs: &[EvalSequence],
    progress: &(dyn Fn(u64) + Sync),
) -> Result<ConfigResult, EvalError> {
    let start = Instant::now();
    let Some(first) = seqs.first() else {
        return Err(EvalError::Data("no sequences to evaluate".into()));
    };
    // Built here first so that missing models are one clear error, not one per worker.
    let probe = pipeline_for(opts, &first.body)?;
    let models_version = probe.manifest_version().to_string();
    let sites = velocity_sites(opts);
    let workers = crate::source::worker_count(opts.workers).min(seqs.len());
    let mut order: Vec<usize> = (0..seqs.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(seqs[i].frames()));
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<SequenceResult>>> =
        Mutex::new((0..seqs.len()).map(|_| None).collect());
    let build_error: Mutex<Option<EvalError>> = Mutex::new(None);
    let probe = Mutex::new(Some(probe));
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                let mut cached: Option<(Body, Pipeline)> =
                    probe.lock().ok().and_then(|mut p| p.take()).map(|p| (first.body.clone(), p));
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&idx) = order.get(i) else { break };
                    let seq = &seqs[idx];
                    let reuse = matches!(&cached, Some((b, _)) if b.offsets == seq.body.offsets && b.mass == seq.body.mass);
                    if !reuse {
                        match pipeline_for(opts, &seq.body) {
                            Ok(p) => cached = Some((seq.body.clone(), p)),
                            Err(e) => {
                                if let Ok(mut slot) = build_error.lock() {
                                    slot.get_or_insert(e);
                                }
                                break;
                            }
                        }
                    }
                    let Some((_, pipe)) = cached.as_mut() else { break };
                    let r = run_sequence(pipe, seq, sites.as_ref());
                    progress(r.frames as u64);
                    if let Ok(mut out) = results.lock() {
                        out[idx] = Some(r);
                    }
                }
            });
        }
    });
    if let Some(e) = build_error.into_inner().ok().flatten() {
        return Err(e);
    }
    let sequences: Vec<SequenceResult> = results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect();
    let wall_s = start.elapsed().as_secs_f64();
    let mut pooled = Scores::default();
    let mut health = HealthSummary::default();
    let (mut frames, mut step_ns, mut failed) = (0u64, 0u64, 0usize);
    for r in &sequences {
        if r.error.is_some() {
            failed += 1;
            continue;
        }
        pooled.merge(&r.scores);
        health.merge(&r.health);
        frames += r.frames as u64;
        step_ns += r.step_ns;
    }
    Ok(ConfigResult {
        config: opts.config.name().to_string(),
        models_version,
        workers,
        frames,
        wall_s,
        frames_per_s: if wall_s > 0.0 {
            frames as f64 / wall_s
        } else {
            0.0
        },
        mean_step_us: if frames > 0 {
            step_ns as f64 / frames as f64 / 1000.0
        } else {
            0.0
        },
        overall: pooled.metrics(),
        health,
        failed_sequences: failed,
        sequences,
        scores: pooled,
    })
}
