//! Import every clip of the shared data, retarget it to a 1.75 m body at 60 Hz, and print a
//! summary: clips, minutes and failures per source, bone-direction errors, and the time taken.
//!
//! `cargo run --release -p simucap-motion --example import_all [DATA_DIR]`
use simucap_body::Body;
use simucap_motion::{catalog, default_data_dir, direction_errors, import, retarget, Source};
use std::collections::BTreeMap;
use std::time::Instant;

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(Into::into)
        .unwrap_or_else(default_data_dir);
    let entries = catalog(&dir);
    if entries.is_empty() {
        eprintln!("no motion data under {} (set SIMUCAP_DATA)", dir.display());
        std::process::exit(1);
    }
    let body = Body::new(1.75, 70.0);
    #[derive(Default)]
    struct S {
        clips: usize,
        failed: Vec<String>,
        minutes: f64,
        import_s: f64,
        retarget_s: f64,
        err_mean: f64,
        err_max: f32,
        br_mean: f64,
        heights: Vec<f32>,
        knee_axis: (f64, usize),
        trimmed: usize,
        skipped: usize,
        glitches: Vec<String>,
    }
    let mut per: BTreeMap<Source, S> = BTreeMap::new();
    let t0 = Instant::now();
    for e in &entries {
        let s = per.entry(e.source).or_default();
        let t = Instant::now();
        let src = match import(&e.path) {
            Ok(c) => c,
            Err(err) => {
                s.failed.push(err.to_string());
                continue;
            }
        };
        s.import_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let clip = match retarget(&src, &body, 60.0) {
            Ok(c) => c,
            Err(err) => {
                s.failed.push(err.to_string());
                continue;
            }
        };
        s.retarget_s += t.elapsed().as_secs_f64();
        s.clips += 1;
        s.trimmed += usize::from(clip.meta.trimmed_frames > 0);
        s.skipped += usize::from(src.skipped_frames > 0);
        if clip.meta.max_joint_speed > 30.0 {
            s.glitches.push(format!(
                "{} ({:.0} m/s)",
                e.path
                    .file_name()
                    .map(|f| f.to_string_lossy().to_string())
                    .unwrap_or_default(),
                clip.meta.max_joint_speed
            ));
        }
        s.minutes += src.duration() as f64 / 60.0;
        if let Some(h) = src.subject_height() {
            s.heights.push(h);
        }
        // Twist sanity check: a knee bends about its medio-lateral (x) axis; the angle between the
        // knees' local rotation axis and ±x (frames bent more than 20°) shows twist mismatches.
        for p in &clip.poses {
            for k in [4usize, 5] {
                let (axis, angle) = p.local[k].to_axis_angle();
                if angle.to_degrees() > 20.0 && angle.to_degrees() < 340.0 {
                    s.knee_axis.0 += axis.x.abs().clamp(0.0, 1.0).acos().to_degrees() as f64;
                    s.knee_axis.1 += 1;
                }
            }
        }
        if let Ok(d) = direction_errors(&src, &body, &clip) {
            s.err_mean += d.mean_deg as f64;
            s.err_max = s.err_max.max(d.max_deg);
            s.br_mean += d.branch_mean_deg as f64;
        }
    }
    let total = t0.elapsed().as_secs_f64();
    println!(
        "{:<10} {:>6} {:>7} {:>9} {:>10} {:>9} {:>9} {:>10} {:>8}",
        "source",
        "clips",
        "failed",
        "minutes",
        "import s",
        "retgt s",
        "dir mean",
        "dir max",
        "branch"
    );
    for (src, s) in &per {
        let n = s.clips.max(1) as f64;
        let h = if s.heights.is_empty() {
            0.0
        } else {
            s.heights.iter().sum::<f32>() / s.heights.len() as f32
        };
        println!(
            "{:<10} {:>6} {:>7} {:>9.2} {:>10.2} {:>9.2} {:>8.3}° {:>9.3}° {:>7.2}°  est. height {:.2} m  knee axis off x {:.1}°",
            format!("{src:?}"), s.clips, s.failed.len(), s.minutes, s.import_s, s.retarget_s, s.err_mean / n, s.err_max, s.br_mean / n, h,
            s.knee_axis.0 / s.knee_axis.1.max(1) as f64
        );
        println!(
            "    leading frame dropped at import: {} clips; run-in trimmed at retarget: {} clips",
            s.skipped, s.trimmed
        );
        if !s.glitches.is_empty() {
            println!("    joint-speed spikes > 30 m/s: {}", s.glitches.join(", "));
        }
        for f in &s.failed {
            println!("    FAILED: {f}");
        }
    }
    println!(
        "{} clips in {:.1} s (import + retarget to 60 Hz + checks)",
        entries.len(),
        total
    );
}
