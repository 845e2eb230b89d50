//! The `simucap` command line. Each subcommand lives in its own module under `cmd/`; this file only
//! parses arguments and dispatches. Errors are printed as one line (no backtraces) with a non-zero exit.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod cmd;
pub mod sim_performer;
pub mod util;

#[derive(Parser, Debug)]
#[command(
    name = "simucap",
    version,
    about = "Full-body motion capture from six wearable IMUs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List serial ports and HID devices.
    Devices(cmd::devices::Args),
    /// Stream a simulated device to a serial port, a new pty, or UDP.
    Simulate(cmd::simulate::Args),
    /// Decode a live stream (or a recording) and print statistics.
    Sniff(cmd::sniff::Args),
    /// Record a device's stream to a file.
    Record(cmd::record::Args),
    /// Replay a recording and print statistics.
    Replay(cmd::replay::Args),
    /// Build or inspect the training dataset (`dataset build`, `dataset stats`).
    Dataset(cmd::dataset::Args),
    /// Record a T-pose / N-pose calibration (a few seconds of standing still) to a JSON file.
    Calibrate(cmd::calibrate::Args),
    /// Per-stage and end-to-end latency on a replayed real clip (`bench --stage all`): p50/p90/p99, frames/s, peak RSS.
    Bench(cmd::bench::Args),
    /// Evaluate the pipeline on the test split (or motion files): the ablation table and a report.
    Eval(cmd::eval::Args),
    /// Live capture through the pipeline: poses as JSON lines (or the viewer with --view).
    Live(cmd::live::Args),
    /// Replay a recording through the pipeline and write a .glb or .bvh take.
    Export(cmd::export::Args),
    /// The demo: the built-in simulated performer, calibrated, through the pipeline, in the viewer.
    Demo(cmd::demo::Args),
}

/// Entry point used by the `simucap` binary.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return clap_error(e),
    };
    let result: anyhow::Result<()> = match cli.command {
        Command::Devices(a) => cmd::devices::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Sniff(a) => cmd::sniff::run(a),
        Command::Record(a) => cmd::record::run(a),
        Command::Replay(a) => cmd::replay::run(a),
        Command::Dataset(a) => cmd::dataset::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Calibrate(a) => cmd::calibrate::run(a),
        Command::Live(a) => cmd::live::run(a),
        Command::Export(a) => cmd::export::run(a),
        Command::Demo(a) => cmd::demo::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, skipping a cause whose text the message already contains
/// (library errors often print their source themselves).
fn one_line(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg.replace('\n', " ")
}

/// Help and version go to stdout with success; a usage error is one line on stderr (clap's first
/// line, which names the flag and the problem) and exit code 2.
fn clap_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            }
        }
        _ => {
            let text = e.render().to_string();
            let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
            let mut first = lines.next().unwrap_or("error: bad arguments").to_string();
            // "the following required arguments were not provided:" continues on the next line.
            if first.ends_with(':') {
                if let Some(next) = lines.next() {
                    first = format!("{first} {next}");
                }
            }
            eprintln!("{first} (see --help)");
            ExitCode::from(2)
        }
    }
}
