//! `simucap eval`: the real per-frame pipeline over test sequences, scored with MPJPE, PA-MPJPE,
//! jitter, SIP, angular, root-aligned joint error, translation drift, foot skating and floor
//! penetration (definitions: `crates/eval`), per sequence and pooled; prints the ablation table
//! (rows configurations, columns metrics) and frames/s.
//!
//! ```text
//! simucap eval --data ../shared/data [--split test] [--config NAME|all] [--models DIR] [--json]
//!              [--report DIR] [--max-sequences N]
//! simucap eval --motion PATH... [--noise SEED]
//! ```
//!
//! `--data` takes the shared data folder (the split's clips are imported, retargeted and
//! synthesised in memory exactly as `simucap dataset build` does; nothing is written) or a dataset
//! folder built by `simucap dataset build`. `--motion` takes any motion files the importers read.
//! The sensors are synthesised already calibrated (noisy copy by default: the dataset's noise
//! model); each sequence starts from its first true pose. Loading and evaluation use all cores
//! (one pipeline per worker thread, single-threaded sessions).
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use simucap_dataset::Split;
use simucap_eval::{evaluate, EvalError, Imu, LoadOptions, Report, RunOptions, Skipped};
use simucap_pipeline::Config;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Examples:\n  simucap eval --data ../shared/data --config all --report eval-report\n  simucap eval --motion my_take.bvh --config full --noise 7"
)]
pub struct Args {
    /// The shared data folder (holds `motion/`) or a built dataset folder (holds `index.json`).
    /// Default: $SIMUCAP_DATA, else ../shared/data.
    #[arg(long, value_name = "DIR", conflicts_with = "motion")]
    pub data: Option<PathBuf>,
    /// Motion files to evaluate instead of a dataset split (BVH, CMU-Li CSV, DeepMimic JSON; gzip ok).
    #[arg(long, value_name = "PATH", num_args = 1..)]
    pub motion: Vec<PathBuf>,
    /// Which split of --data: train, validation or test.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Configuration: kinematic, old, old_tsn, full, or all (those whose models are missing are
    /// listed and skipped).
    #[arg(long, default_value = "all")]
    pub config: String,
    /// Models folder holding `<config>/manifest.json` (default: $SIMUCAP_MODELS, else the
    /// repository's `models/`).
    #[arg(long, value_name = "DIR")]
    pub models: Option<PathBuf>,
    /// ONNX Runtime library to load (default: the nets crate's search order).
    #[arg(long, value_name = "PATH")]
    pub ort_library: Option<PathBuf>,
    /// Base seed of the synthesised sensor noise (per clip: SEED ^ FNV-1a(origin), as
    /// `simucap dataset build --noise`). Ignored for a built dataset folder.
    #[arg(long, value_name = "SEED", default_value_t = 0)]
    pub noise: u64,
    /// Sensor readings the pipeline gets: `noisy` (as a real device reports them) or `clean`.
    #[arg(long, default_value = "noisy")]
    pub imu: String,
    /// Evaluate only the first N sequences (sorted by origin).
    #[arg(long, value_name = "N")]
    pub max_sequences: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub threads: usize,
    /// Print the whole report as JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write report.md, report.json and PNG plots into DIR.
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} {what} {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b
}

fn configs(arg: &str) -> Result<Vec<Config>> {
    if arg == "all" {
        return Ok(Config::ALL.to_vec());
    }
    arg.split(',')
        .map(|s| {
            s.trim()
                .parse::<Config>()
                .map_err(|e| anyhow::anyhow!("--config: {e}"))
        })
        .collect()
}

pub fn run(a: Args) -> Result<()> {
    let split = match a.split.as_str() {
        "train" => Split::Train,
        "validation" => Split::Validation,
        "test" => Split::Test,
        other => bail!("--split must be train, validation or test, not `{other}`"),
    };
    let imu: Imu = a.imu.parse().map_err(|e| anyhow::anyhow!("--imu: {e}"))?;
    let configs = configs(&a.config)?;
    let opts = LoadOptions {
        split,
        imu,
        noise_seed: a.noise,
        max_sequences: a.max_sequences,
        threads: a.threads,
    };
    let loading = bar(0, "sequences loaded");
    let progress = |done: usize, total: usize| {
        loading.set_length(total as u64);
        loading.set_position(done as u64);
    };
    let loaded = if a.motion.is_empty() {
        let data = a
            .data
            .clone()
            .unwrap_or_else(simucap_motion::default_data_dir);
        if !data.is_dir() {
            bail!(
                "data folder {} not found (pass --data DIR or set SIMUCAP_DATA, or evaluate files with --motion)",
                data.display()
            );
        }
        simucap_eval::load_data(&data, &opts, &progress)
            .with_context(|| format!("loading the {} split of {}", split.name(), data.display()))?
    } else {
        simucap_eval::load_motion_files(&a.motion, &opts, &progress)?
    };
    loading.finish_and_clear();
    for f in &loaded.description.failures {
        eprintln!("skipped {}: {}", f.name, f.error);
    }
    if loaded.sequences.is_empty() {
        bail!(
            "no sequence could be loaded ({} failed)",
            loaded.description.failures.len()
        );
    }
    let d = &loaded.description;
    eprintln!(
        "{} sequences, {} frames ({:.1} min), {} IMU, from {} {}",
        d.sequences, d.frames, d.minutes, d.imu, d.kind, d.path
    );

    let models = a
        .models
        .clone()
        .unwrap_or_else(simucap_pipeline::default_models_dir);
    let mut results = Vec::new();
    let mut skipped = Vec::new();
    for config in &configs {
        let run = RunOptions {
            models_dir: models.clone(),
            config: *config,
            ort_library: a.ort_library.clone(),
            workers: a.threads,
        };
        let b = bar(d.frames as u64, "frames");
        b.set_message(config.name().to_string());
        let r = evaluate(&run, &loaded.sequences, &|n| b.inc(n));
        b.finish_and_clear();
        match r {
            Ok(r) => {
                eprintln!(
                    "{}: {} frames in {:.2} s = {:.0} frames/s ({} workers; {:.1} µs per step){}",
                    r.config,
                    r.frames,
                    r.wall_s,
                    r.frames_per_s,
                    r.workers,
                    r.mean_step_us,
                    if r.failed_sequences > 0 {
                        format!("; {} sequences failed", r.failed_sequences)
                    } else {
                        String::new()
                    }
                );
                results.push(r);
            }
            Err(e @ EvalError::Pipeline { .. }) if configs.len() > 1 => {
                eprintln!("{e}: skipped");
                skipped.push(Skipped {
                    config: config.name().to_string(),
                    error: e.to_string(),
                });
            }
            Err(e) => return Err(e.into()),
        }
    }
    if results.is_empty() {
        let why: Vec<String> = skipped.iter().map(|s| s.error.clone()).collect();
        bail!("no configuration could be evaluated: {}", why.join("; "));
    }
    let report = Report::new(loaded.description, simucap_dataset::FPS, results, skipped);
    if a.json {
        println!("{}", report.json()?);
    } else {
        print!("{}", report.table_text());
    }
    if let Some(dir) = &a.report {
        let files = report
            .write(dir)
            .with_context(|| format!("writing the report into {}", dir.display()))?;
        eprintln!("wrote {} files to {}", files.len(), dir.display());
    }
    Ok(())
}
