//! `simucap record`: write every frame received, with host timestamps, to a recording
//! (format: firmware-protocol/RECORDING.md).
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::{Context, Result};
use simucap_transport::recording::{RecordingHeader, RecordingWriter};

use crate::util::{self, MonitorOpts, SourceArgs, SystemClock};

/// Record a device's stream to a file (every frame as received, CRC errors included).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  simucap record --serial /dev/ttyACM0 --out session.simucap --seconds 60
  simucap record --udp 0.0.0.0:9000 --out session.simucap      # until Ctrl-C
  simucap replay session.simucap

The file is append-only and stays readable if the recorder is killed (a torn last record is
ignored by the reader). Format: firmware-protocol/RECORDING.md.")]
pub struct Args {
    #[command(flatten)]
    pub source: SourceArgs,
    /// Baud rate for --serial (ignored by USB CDC devices and ptys).
    #[arg(long, value_name = "B", default_value_t = 115_200)]
    pub baud: u32,
    /// The recording to write (overwritten if it exists).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Stop after S seconds (default: until Ctrl-C or the device hangs up).
    #[arg(long, value_name = "S", value_parser = util::positive)]
    pub seconds: Option<f64>,
    /// Stop after N Sample frames.
    #[arg(long, value_name = "N")]
    pub frames: Option<u64>,
    /// Print progress and the summary as JSON lines.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let (mut src, info) = util::open_source(&args.source, args.baud)?;
    util::ensure_parent(&args.out)?;
    let file =
        File::create(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let clock = SystemClock::new();
    let header = RecordingHeader::new(util::unix_now_us(), info);
    // BufWriter with a flush per chunk: one write(2) per received chunk keeps a killed recorder's file
    // readable (at most the last record torn).
    let mut writer = RecordingWriter::new(BufWriter::new(file), &header)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    eprintln!("record: writing {}", args.out.display());
    let opts = MonitorOpts {
        frames: args.frames,
        seconds: args.seconds,
        json: args.json,
        speed: None,
    };
    let out = args.out.clone();
    let (monitor, end, result) = util::run_monitor(&mut *src, &clock, opts, |chunk| {
        writer
            .push_chunk(chunk, 0)
            .with_context(|| format!("cannot write {}", out.display()))?;
        writer
            .flush()
            .with_context(|| format!("cannot write {}", out.display()))
    });
    let records = writer.records();
    let bytes = writer.bytes_written();
    writer
        .finish()
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let extra = vec![
        ("out", serde_json::json!(args.out.display().to_string())),
        ("records", serde_json::json!(records)),
        ("file_bytes", serde_json::json!(bytes)),
    ];
    util::print_summary(&monitor.summary(), end, args.json, &extra);
    result
}
