//! `simucap export`: a recording through the pipeline to a glTF 2.0 binary or BVH take.
use std::path::PathBuf;

use anyhow::{bail, Context, Result};

use super::capture::{self, PipelineArgs, TakeCollector};

/// Replay a recording through calibration and the pipeline (as fast as possible) and write the
/// take as .glb (skinned, animated glTF 2.0) or .bvh.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  simucap export session.simucap --out take.glb
  simucap export session.simucap --out take.bvh --config kinematic --calibration me.json

The take has one frame per pipeline frame (60 Hz) from calibration to the end of the recording;
frames lost on the link repeat the previous pose so the timing stays true. Without --calibration
the recording must start with a second of standing still in --calibration-pose (as `simucap live
--record` of the built-in performer does).")]
pub struct Args {
    /// The recording (written by `simucap record` or `simucap live --record`).
    #[arg(value_name = "RECORDING")]
    pub recording: PathBuf,
    /// The take to write: FILE.glb or FILE.bvh.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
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
    let mut engine = args.pipeline.engine()?;
    let mut src = simucap_transport::ReplaySource::open(&args.recording)?;
    let mut take = TakeCollector::new(engine.fps());
    let mut first_us = None;
    while let Some(chunk) = src
        .next_chunk()
        .with_context(|| format!("cannot read {}", args.recording.display()))?
    {
        first_us.get_or_insert(chunk.t_us);
        engine
            .push_chunk(&chunk, |f| {
                take.push(f.pose.time_us, capture::body_pose(&f.pose))
            })
            .context("the pipeline failed")?;
    }
    if let Some(t) = src.torn_tail() {
        eprintln!(
            "note: the recording ends with a torn record ({} bytes at offset {}), ignored",
            t.len, t.offset
        );
    }
    let c = engine.counters();
    let w = *engine.wire_stats();
    if take.is_empty() {
        if c.samples == 0 {
            bail!(
                "{} holds no Sample frames ({} bytes, {} CRC errors)",
                args.recording.display(),
                w.bytes,
                w.crc_errors
            );
        }
        bail!(
            "no poses: {} samples but no calibration ({}); pass --calibration FILE or record a second \
             of standing still in the calibration pose at the start",
            c.samples,
            match engine.calibration_progress() {
                Some((_, need, Some((s, r)))) => format!(
                    "never {need} still frames in a row; {} moved most, {r:.1}x the limit",
                    s.name()
                ),
                Some((n, need, None)) => format!("{n} of {need} still frames with all six sensors"),
                None => "none in use".into(),
            }
        );
    }
    let held = take.held;
    let frames = take.len();
    let t = take.into_take(engine.body().clone());
    let bytes = capture::write_take(&t, &args.out)?;
    let cal_s = match (c.calibrated_at_us, first_us) {
        (Some(a), Some(f)) => a.saturating_sub(f) as f64 * 1e-6,
        _ => 0.0,
    };
    eprintln!(
        "export: {} frames ({:.2} s at {} Hz, {} held over gaps) from {} samples, calibrated {:.2} s into the recording; wire {} crc, {} lost",
        frames,
        t.duration(),
        engine.fps(),
        held,
        c.samples,
        cal_s,
        w.crc_errors,
        w.lost
    );
    println!("wrote {} ({bytes} bytes)", args.out.display());
    Ok(())
}
