//! One module per subcommand. Each exposes `Args` (clap) and `run(Args) -> anyhow::Result<()>`;
//! adding a command is one file here, one `pub mod` line and one variant + dispatch line in `lib.rs`.
pub mod bench;
pub mod calibrate;
pub mod capture;
pub mod dataset;
pub mod demo;
pub mod devices;
pub mod eval;
pub mod export;
pub mod live;
pub mod record;
pub mod replay;
pub mod simulate;
pub mod sniff;
pub mod view;
