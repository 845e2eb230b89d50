//! The `simucap` command line. Each subcommand lives in its own module under `cmd/`; this file only
//! parses arguments and dispatches. Errors are printed as one line (no backtraces) with a non-zero exit.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(name = "simucap", version, about = "Full-body motion capture from six wearable IMUs")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {}

/// Entry point used by the `simucap` binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {};
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
