//! `simucap replay`: play a recording back through the decoder and print a summary like sniff.
use std::path::PathBuf;

use anyhow::Result;

use crate::util::{self, MonitorOpts, SystemClock};

/// Replay a recording (in real time, faster, or as fast as possible) and print statistics like sniff.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  simucap replay session.simucap
  simucap replay session.simucap --speed 4
  simucap replay session.simucap --speed 0 --json      # as fast as possible
  simucap replay session.simucap --view                # poses in the viewer, with a timeline

Rates are computed from the recorded host timestamps, so they are those of the original session
whatever the speed. A torn last record (the recorder was killed) is ignored and reported.")]
pub struct Args {
    /// The recording (written by `simucap record`).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Playback speed: 1 = real time, 2 = twice as fast, 0 = as fast as possible.
    #[arg(long, value_name = "X", default_value_t = 1.0, value_parser = util::non_negative)]
    pub speed: f64,
    /// Stop after N Sample frames.
    #[arg(long, value_name = "N")]
    pub frames: Option<u64>,
    /// One JSON object per line (progress, then a final summary).
    #[arg(long)]
    pub json: bool,
    /// Run the recording through calibration and the pipeline and show the take in the viewer,
    /// with a timeline (needs a display).
    #[arg(long)]
    pub view: bool,
    #[command(flatten)]
    pub pipeline: super::capture::PipelineArgs,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    if args.view {
        return super::view::replay(&args.file, &args.pipeline);
    }
    let clock = SystemClock::new();
    let mut src = simucap_transport::ReplaySource::open(&args.file)?;
    let header = src.header().clone();
    if !args.json {
        eprintln!(
            "replay: {} (format {}, protocol {}, recorded at unix {} us){}",
            args.file.display(),
            header.format_version,
            header.protocol_version,
            header.host_start_unix_us,
            if header.device_info.is_empty() {
                String::new()
            } else {
                format!(", {}", header.device_info.replace('\n', " "))
            }
        );
    }
    let opts = MonitorOpts {
        frames: args.frames,
        seconds: None,
        json: args.json,
        speed: Some(args.speed),
    };
    let (monitor, end, result) = util::run_monitor(&mut src, &clock, opts, |_| Ok(()));
    let mut extra = util::torn_extra(src.torn_tail());
    extra.push(("records", serde_json::json!(src.records())));
    extra.push(("recording_info", serde_json::json!(header.device_info)));
    extra.push((
        "recorded_unix_us",
        serde_json::json!(header.host_start_unix_us),
    ));
    util::print_summary(&monitor.summary(), end, args.json, &extra);
    result
}
