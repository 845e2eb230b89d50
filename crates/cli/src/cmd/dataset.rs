//! `simucap dataset build|stats|physics`: the training dataset export (format:
//! `crates/dataset/FORMAT.md`); `physics` (module [`physics`]) runs the physics optimiser over a
//! built dataset.
//!
//! `build` walks the shared motion data with `simucap_motion::catalog`, imports and retargets each
//! clip onto a body of the clip's estimated subject height at 60 Hz, and hands it to
//! `simucap_dataset::build` (rayon over clips; an indicatif bar counts them). Clips that fail are
//! listed at the end, not fatal. `stats` reads `index.json` and prints minutes and frames per
//! split, source, licence and activity.
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use simucap_body::{Body, Pose};
use simucap_dataset::{ClipEntry, ClipSource, Index, LicenceFilter, PerformerSource, Stats, FPS};
use std::path::{Path, PathBuf};

pub mod physics;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub command: Sub,
}

#[derive(clap::Subcommand, Debug)]
pub enum Sub {
    /// Convert the shared motion data into training sequences.
    Build(BuildArgs),
    /// Print minutes and frames per split, source, licence and activity.
    Stats(StatsArgs),
    /// Run the physics optimiser over every sequence, driven by perturbed ground truth, and write
    /// its root trajectories to DATA/physics (TSN training targets; FORMAT.md §7).
    Physics(physics::PhysicsArgs),
}

#[derive(clap::Args, Debug)]
pub struct BuildArgs {
    /// The shared data folder (holds `motion/`). Default: $SIMUCAP_DATA, else ../shared/data.
    #[arg(long, value_name = "DIR")]
    pub data: Option<PathBuf>,
    /// Output folder (created; existing sequence files are overwritten).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// `any` keeps every clip (non-commercial ones stay marked in index.json); `permissive` leaves
    /// out data whose licence forbids commercial use (Bandai Namco, CC BY-NC).
    #[arg(long, value_name = "any|permissive", default_value = "any")]
    pub licence: String,
    /// Base seed of the simulated sensor noise.
    #[arg(long, value_name = "SEED", default_value_t = 0)]
    pub noise: u64,
    /// Also add this many minutes of built-in performer motion (source `performer`, split by the
    /// usual hash rule), e.g. when the shared data is absent.
    #[arg(long, value_name = "MIN", default_value_t = 0.0)]
    pub performer_minutes: f32,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

#[derive(clap::Args, Debug)]
pub struct StatsArgs {
    /// A dataset folder written by `simucap dataset build`.
    pub dir: PathBuf,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<()> {
    match args.command {
        Sub::Build(a) => build(a),
        Sub::Stats(a) => stats(a),
        Sub::Physics(a) => physics::run(a),
    }
}

/// The shared motion data through `simucap-motion`, plus optional performer clips.
struct MotionSource {
    data: PathBuf,
    entries: Vec<(ClipEntry, Option<PathBuf>)>,
    performer: PerformerSource,
}

impl MotionSource {
    fn new(data: &Path, performer_minutes: f32) -> MotionSource {
        let mut entries: Vec<(ClipEntry, Option<PathBuf>)> =
            simucap_dataset::shared_data_clips(data)
                .into_iter()
                .map(|(entry, path)| (entry, Some(path)))
                .collect();
        // Performer clips of 60 s each, seeds 1000.., heights spread over 1.55–1.95 m.
        let n = (performer_minutes.max(0.0)).ceil() as u64;
        let clips = (0..n)
            .map(|i| (1000 + i, 60.0, 1.55 + 0.4 * ((i * 7 % 11) as f32 / 10.0)))
            .collect();
        let performer = PerformerSource { clips };
        for e in performer.entries() {
            entries.push((e, None));
        }
        MotionSource {
            data: data.to_path_buf(),
            entries,
            performer,
        }
    }
}

impl ClipSource for MotionSource {
    fn entries(&self) -> Vec<ClipEntry> {
        self.entries.iter().map(|(e, _)| e.clone()).collect()
    }

    fn load(&self, entry: &ClipEntry) -> std::result::Result<(Body, Vec<Pose>), String> {
        let Some((_, path)) = self.entries.iter().find(|(e, _)| e.origin == entry.origin) else {
            return Err(format!("unknown clip {}", entry.origin));
        };
        let Some(path) = path else {
            return self.performer.load(entry);
        };
        let _ = &self.data;
        simucap_dataset::import_retargeted(path, Some(entry.subject_height))
    }
}

fn build(a: BuildArgs) -> Result<()> {
    let licence = match a.licence.as_str() {
        "any" => LicenceFilter::Any,
        "permissive" => LicenceFilter::Permissive,
        other => bail!("--licence must be `any` or `permissive`, not `{other}`"),
    };
    let data = a
        .data
        .clone()
        .unwrap_or_else(simucap_motion::default_data_dir);
    if !data.is_dir() && a.performer_minutes <= 0.0 {
        bail!("data folder {} not found (pass --data DIR or set SIMUCAP_DATA; or use --performer-minutes)", data.display());
    }
    let source = MotionSource::new(&data, a.performer_minutes);
    let n = source.entries.len();
    if n == 0 {
        bail!("no motion clips found under {}", data.display());
    }
    if let Some(t) = a.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t.max(1))
            .build_global()
            .context("setting up worker threads")?;
    }
    let bar = ProgressBar::new(n as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} clips {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let opts = simucap_dataset::BuildOptions {
        licence,
        noise_seed: a.noise,
        ..Default::default()
    };
    let report = simucap_dataset::build(&source, &a.out, &opts, &|e| {
        bar.set_message(e.source.clone());
        bar.inc(1);
    })
    .with_context(|| format!("building the dataset into {}", a.out.display()))?;
    bar.finish_and_clear();
    let stats = Stats::from_index(&report.index);
    println!(
        "wrote {} sequences ({:.1} min at {} Hz) to {} in {:.1} s; {} clips excluded by --licence {}, {} failed",
        report.index.sequences.len(),
        stats.total.minutes,
        FPS,
        a.out.display(),
        report.seconds,
        report.excluded_by_licence,
        a.licence,
        report.failures.len()
    );
    for f in &report.failures {
        println!("  failed: {}: {}", f.origin, f.error);
    }
    Ok(())
}

fn stats(a: StatsArgs) -> Result<()> {
    let index = Index::read(&a.dir)?;
    let s = Stats::from_index(&index);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        print!("{}", s.to_text());
    }
    Ok(())
}
