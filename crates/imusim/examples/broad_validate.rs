//! BROAD validation: synthesise gyro and accelerometer from the optical track with this crate's
//! synthesis and compare them with the real IMU (see `simucap_imusim::validate`).
//!
//! ```sh
//! cargo run -p simucap-imusim --release --example broad_validate -- ../shared/data/real_imu/broad_optical_gt [--out table.md] [--lever-arm] [--no-subsample-lag]
//! ```
//! Without an argument it looks in `$SIMUCAP_DATA/real_imu/broad_optical_gt` or
//! `../shared/data/real_imu/broad_optical_gt` relative to the workspace root; it skips (exit 0)
//! with a message when the data is absent. The HDF5 files are dumped by
//! `scripts/broad_dump.py` (numpy + h5py) into a temporary folder that is removed afterwards.
use simucap_imusim::validate::{self, ValidateConfig};
use std::path::PathBuf;

fn main() {
    if let Err(e) = run() {
        eprintln!("broad_validate: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut data: Option<PathBuf> = None;
    let mut out: Option<PathBuf> = None;
    let mut cfg = ValidateConfig::default();
    while let Some(a) = args.next() {
        if a == "--lever-arm" {
            cfg.fit_lever_arm = true;
        } else if a == "--no-subsample-lag" {
            cfg.subsample_lag = false;
        } else if a == "--out" {
            out = args.next().map(PathBuf::from);
        } else {
            data = Some(PathBuf::from(a));
        }
    }
    let data = data.unwrap_or_else(validate::default_broad_dir);
    if !data.is_dir() {
        println!(
            "SKIP: BROAD data not found at {} (pass the folder as the first argument)",
            data.display()
        );
        return Ok(());
    }
    let tmp = std::env::temp_dir().join(format!("simucap-broad-{}", std::process::id()));
    let res = validate::run_broad(&data, &tmp, &cfg);
    let _ = std::fs::remove_dir_all(&tmp);
    let report = res?;
    let md = validate::markdown(&report);
    print!("{md}");
    if let Some(o) = out {
        std::fs::write(&o, &md)?;
        eprintln!("wrote {}", o.display());
    }
    Ok(())
}
