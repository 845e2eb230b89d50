//! `simucap sniff`: decode a live stream (or a recording) and print statistics.
use std::path::PathBuf;

use anyhow::Result;

use crate::util::{self, MonitorOpts, SourceArgs, SystemClock};

/// Decode a device's stream and print frames, rates, CRC errors, gaps and device info once a second
/// and at the end.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  simucap sniff --serial /dev/ttyACM0 --baud 921600
  simucap sniff --udp 0.0.0.0:9000 --json
  simucap sniff --serial /dev/pts/5 --frames 600 --json
  simucap sniff --replay session.simucap

With --json every line is one JSON object: progress once a second, then a final object with
\"type\":\"summary\" and frames, crc_errors, gaps, rate_hz, duplicates, reordered, device, end.")]
pub struct Args {
    #[command(flatten)]
    pub source: SniffSource,
    /// Baud rate for --serial (ignored by USB CDC devices and ptys).
    #[arg(long, value_name = "B", default_value_t = 115_200)]
    pub baud: u32,
    /// Stop after N Sample frames (Hello, Status and other frames are not counted).
    #[arg(long, value_name = "N")]
    pub frames: Option<u64>,
    /// Stop after S seconds.
    #[arg(long, value_name = "S", value_parser = util::positive)]
    pub seconds: Option<f64>,
    /// One JSON object per line (progress, then a final summary).
    #[arg(long)]
    pub json: bool,
}

/// Where sniff reads from.
#[derive(clap::Args, Debug, Clone)]
#[group(required = true, multiple = false)]
pub struct SniffSource {
    /// Serial port or pty path (e.g. /dev/ttyACM0).
    #[arg(long, value_name = "PATH")]
    pub serial: Option<PathBuf>,
    /// UDP address to listen on (e.g. 0.0.0.0:9000).
    #[arg(long, value_name = "ADDR")]
    pub udp: Option<String>,
    /// USB HID device, vendor:product in hex (e.g. 1209:0001).
    #[arg(long, value_name = "VID:PID", value_parser = util::vid_pid)]
    pub hid: Option<(u16, u16)>,
    /// A recording (read as fast as possible; see `simucap replay` for real-time pacing).
    #[arg(long, value_name = "FILE")]
    pub replay: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let clock = SystemClock::new();
    let opts = MonitorOpts {
        frames: args.frames,
        seconds: args.seconds,
        json: args.json,
        speed: None,
    };
    if let Some(file) = &args.source.replay {
        let mut src = simucap_transport::ReplaySource::open(file)?;
        let (monitor, end, result) = util::run_monitor(&mut src, &clock, opts, |_| Ok(()));
        util::print_summary(
            &monitor.summary(),
            end,
            args.json,
            &util::torn_extra(src.torn_tail()),
        );
        return result;
    }
    let s = &args.source;
    let sa = SourceArgs {
        serial: s.serial.clone(),
        udp: s.udp.clone(),
        hid: s.hid,
    };
    let (mut src, info) = util::open_source(&sa, args.baud)?;
    // Tell a waiting script that the source is open (stderr, so stdout stays JSON).
    eprintln!("sniff: reading {}", info.replace('\n', " "));
    let (monitor, end, result) = util::run_monitor(&mut *src, &clock, opts, |_| Ok(()));
    util::print_summary(&monitor.summary(), end, args.json, &[]);
    result
}
