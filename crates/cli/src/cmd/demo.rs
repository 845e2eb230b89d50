//! `simucap demo`: the built-in performer over the real wire protocol → automatic calibration →
//! the pipeline → the viewer (or, headless, rate and latency once a second) → a .glb take.
use std::path::PathBuf;

use anyhow::{bail, Result};

use super::capture::{self, PipelineArgs};
use super::live::{run_session, JsonOut, SessionOpts, SourceSpec};
use crate::util;

/// The demo: a simulated six-sensor device streams the built-in performer (real protocol frames,
/// in process), the first second of its T-pose calibrates, the pipeline runs live and the viewer
/// shows it; at the end the take is written as .glb (or .bvh).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  simucap demo                                   # the viewer; the take is written when it closes
  simucap demo --headless                        # until Ctrl-C, then writes take.glb
  simucap demo --headless --seconds 10 --out walk.glb

Without a display (no DISPLAY or WAYLAND_DISPLAY) the demo runs headless.")]
pub struct Args {
    /// No viewer: print the live rate and latency once a second.
    #[arg(long)]
    pub headless: bool,
    /// Stop after S seconds (default: until Ctrl-C or the viewer closes).
    #[arg(long, value_name = "S", value_parser = util::positive)]
    pub seconds: Option<f64>,
    /// The take to write at the end (.glb or .bvh).
    #[arg(long, value_name = "FILE", default_value = "take.glb")]
    pub out: PathBuf,
    /// Script seed of the built-in performer.
    #[arg(long, value_name = "SEED", default_value_t = 1)]
    pub performer_seed: u64,
    /// Samples per second of the simulated device.
    #[arg(long, value_name = "HZ", default_value_t = 60, value_parser = clap::value_parser!(u16).range(1..=2000))]
    pub rate: u16,
    #[command(flatten)]
    pub pipeline: PipelineArgs,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    if simucap_export::Format::from_path(&args.out).is_none() {
        bail!(
            "{}: the file name must end in .glb or .bvh",
            args.out.display()
        );
    }
    let view = if args.headless {
        false
    } else if let Err(why) = super::view::check_display() {
        eprintln!("demo: running headless ({why:#})");
        false
    } else {
        true
    };
    let opts = SessionOpts {
        label: "demo",
        source: SourceSpec::Sim {
            seed: args.performer_seed,
            rate_hz: args.rate,
        },
        pipeline: args.pipeline,
        seconds: args.seconds,
        record: None,
        json: JsonOut::None,
        collect_take: true,
        view,
    };
    let end = run_session(opts)?;
    let Some(take) = end.take else {
        bail!(
            "no poses to write: the demo stopped before calibration finished (it needs about {} s)",
            capture::AUTO_CALIBRATION_SECONDS + 0.5
        );
    };
    let bytes = capture::write_take(&take, &args.out)?;
    println!(
        "demo: wrote {} ({} frames, {:.2} s at {} Hz, {bytes} bytes); {:.1} poses/s, latency p50 {:.3} ms, p99 {:.3} ms",
        args.out.display(),
        take.poses.len(),
        take.duration(),
        take.fps,
        end.rate_hz,
        end.latency_us.0 as f64 / 1000.0,
        end.latency_us.1 as f64 / 1000.0
    );
    Ok(())
}
