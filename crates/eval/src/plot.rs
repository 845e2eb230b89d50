//! PNG plots of a report (plotters, bitmap backend; text in the embedded Hack typeface so the plots
//! look the same on every machine, no system fonts needed).
use crate::runner::ConfigResult;
use crate::EvalError;
use plotters::prelude::*;
use plotters::style::FontStyle;
use simucap_body::{JOINT_NAMES, NUM_JOINTS};
use std::path::Path;
use std::sync::OnceLock;

const FONT: &str = "sans-serif";
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn register_font() -> Result<(), EvalError> {
    static OK: OnceLock<bool> = OnceLock::new();
    let ok = *OK.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::HACK_REGULAR)
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(EvalError::Plot(
            "the embedded font could not be loaded".into(),
        ))
    }
}

fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> EvalError + '_ {
    move |e| EvalError::Plot(format!("{}: {e}", path.display()))
}

/// Which per-joint error to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PerJoint {
    /// Global position error, mm.
    GlobalPosition,
    /// Root-aligned position error, cm.
    RootAligned,
    /// Angular error, degrees.
    Angular,
}

impl PerJoint {
    fn values(self, c: &ConfigResult) -> [f64; NUM_JOINTS] {
        let m = match self {
            PerJoint::GlobalPosition => &c.scores.per_joint_position_mm,
            PerJoint::RootAligned => &c.scores.per_joint_root_aligned_cm,
            PerJoint::Angular => &c.scores.per_joint_angular_deg,
        };
        std::array::from_fn(|j| m[j].value().unwrap_or(0.0))
    }

    fn title(self) -> &'static str {
        match self {
            PerJoint::GlobalPosition => "Per-joint global position error (mm)",
            PerJoint::RootAligned => "Per-joint root-aligned position error (cm)",
            PerJoint::Angular => {
                "Per-joint angular error (deg; root-relative, ignored joints masked)"
            }
        }
    }
}

/// A joint name short enough for a bar group: side letter + 3 letters (`L_shoulder` -> `Lsho`),
/// `spine1` -> `sp1`, else the first 4 letters.
pub fn short_name(j: usize) -> String {
    let name = JOINT_NAMES.get(j).copied().unwrap_or("?");
    if let Some(rest) = name.strip_prefix("L_").or_else(|| name.strip_prefix("R_")) {
        format!("{}{}", &name[..1], rest.chars().take(3).collect::<String>())
    } else if name.ends_with(|c: char| c.is_ascii_digit()) {
        format!("{}{}", &name[..2], &name[name.len() - 1..])
    } else {
        name.chars().take(4).collect()
    }
}

/// Grouped bars: one group per joint, one bar per configuration.
pub fn per_joint_bars(
    path: &Path,
    configs: &[ConfigResult],
    which: PerJoint,
) -> Result<(), EvalError> {
    register_font()?;
    let e = plot_err(path);
    let values: Vec<[f64; NUM_JOINTS]> = configs.iter().map(|c| which.values(c)).collect();
    let ymax = values
        .iter()
        .flat_map(|v| v.iter().copied())
        .fold(0.0f64, f64::max)
        .max(1e-6)
        * 1.1;
    let root = BitMapBackend::new(path, (1400, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(which.title(), (FONT, 22))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5f64..(NUM_JOINTS as f64 - 0.5), 0f64..ymax)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(NUM_JOINTS)
        .x_label_formatter(&|x| {
            let j = x.round();
            if (x - j).abs() < 1e-6 && j >= 0.0 && (j as usize) < NUM_JOINTS {
                short_name(j as usize)
            } else {
                String::new()
            }
        })
        .x_label_style((FONT, 13))
        .x_desc("joint (L/R = left/right; sp = spine)")
        .y_label_style((FONT, 14))
        .draw()
        .map_err(&e)?;
    let n = configs.len().max(1);
    let w = 0.8 / n as f64;
    for (c, (cfg, vals)) in configs.iter().zip(&values).enumerate() {
        let col = color(c);
        chart
            .draw_series(vals.iter().enumerate().map(|(j, v)| {
                let x0 = j as f64 - 0.4 + c as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w * 0.92, *v)], col.filled())
            }))
            .map_err(&e)?
            .label(cfg.config.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], col.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 15))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// Mean over sequences of a per-frame series at each frame since the reset, while at least
/// `min_alive` sequences are that long; binned to at most `max_points` points. `(time s, value)`.
pub fn mean_over_time(
    series: &[&[f32]],
    fps: f64,
    min_alive: usize,
    max_points: usize,
) -> Vec<(f64, f64)> {
    let longest = series.iter().map(|s| s.len()).max().unwrap_or(0);
    let mut means = Vec::new();
    for k in 0..longest {
        let alive: Vec<f64> = series
            .iter()
            .filter_map(|s| s.get(k).map(|v| f64::from(*v)))
            .collect();
        if alive.len() < min_alive.max(1) {
            break;
        }
        means.push(alive.iter().sum::<f64>() / alive.len() as f64);
    }
    let bin = means.len().div_ceil(max_points.max(1)).max(1);
    means
        .chunks(bin)
        .enumerate()
        .map(|(i, c)| {
            let t = (i * bin) as f64 + (c.len() as f64 - 1.0) / 2.0;
            (t / fps, c.iter().sum::<f64>() / c.len() as f64)
        })
        .collect()
}

/// A named line: (label, points, number of sequences).
type Line = (String, Vec<(f64, f64)>, usize);

/// Error over time since the reset: global MPJPE (top) and root-aligned error (bottom), mean over
/// the sequences still running, one line per configuration.
pub fn error_over_time(path: &Path, configs: &[ConfigResult], fps: f64) -> Result<(), EvalError> {
    register_font()?;
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (1400, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let panels = root.split_evenly((2, 1));
    type Getter = fn(&crate::runner::SequenceResult) -> &[f32];
    let specs: [(&str, Getter); 2] = [
        (
            "Global MPJPE (mm) vs time since reset, mean over sequences",
            |s| &s.mpjpe_over_time_mm,
        ),
        (
            "Root-aligned joint position error (cm) vs time since reset",
            |s| &s.root_aligned_over_time_cm,
        ),
    ];
    for (panel, (title, get)) in panels.iter().zip(specs) {
        let lines: Vec<Line> = configs
            .iter()
            .map(|c| {
                let ok: Vec<&[f32]> = c
                    .sequences
                    .iter()
                    .filter(|s| s.error.is_none())
                    .map(get)
                    .collect();
                let min_alive = if ok.len() >= 3 { 3 } else { 1 };
                (
                    c.config.clone(),
                    mean_over_time(&ok, fps, min_alive, 1500),
                    ok.len(),
                )
            })
            .collect();
        let tmax = lines
            .iter()
            .flat_map(|l| l.1.iter().map(|p| p.0))
            .fold(0.0f64, f64::max)
            .max(1.0 / fps);
        let ymax = lines
            .iter()
            .flat_map(|l| l.1.iter().map(|p| p.1))
            .fold(0.0f64, f64::max)
            .max(1e-6)
            * 1.1;
        let mut chart = ChartBuilder::on(panel)
            .caption(title, (FONT, 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..tmax, 0f64..ymax)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("time since reset (s)")
            .label_style((FONT, 14))
            .draw()
            .map_err(&e)?;
        for (i, (name, pts, n)) in lines.into_iter().enumerate() {
            let col = color(i);
            chart
                .draw_series(LineSeries::new(pts, col.stroke_width(2)))
                .map_err(&e)?
                .label(format!("{name} ({n} sequences)"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 15))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(&e)?;
    }
    root.present().map_err(&e)?;
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    #[test]
    fn short_joint_names_are_unique() {
        let names: Vec<String> = (0..NUM_JOINTS).map(short_name).collect();
        assert_eq!(names[16], "Lsho");
        assert_eq!(names[3], "sp1");
        assert_eq!(names[0], "pelv");
        let mut u = names.clone();
        u.sort();
        u.dedup();
        assert_eq!(u.len(), NUM_JOINTS, "{names:?}");
        assert!(names.iter().all(|n| n.chars().count() <= 4));
    }

    #[test]
    fn mean_over_time_averages_live_sequences_and_bins() {
        let a = [1.0f32, 1.0, 1.0, 1.0];
        let b = [3.0f32, 3.0];
        let pts = mean_over_time(&[&a, &b], 2.0, 1, 100);
        assert_eq!(pts, vec![(0.0, 2.0), (0.5, 2.0), (1.0, 1.0), (1.5, 1.0)]);
        // Stops once fewer than two sequences remain.
        assert_eq!(mean_over_time(&[&a, &b], 2.0, 2, 100).len(), 2);
        // Bins of two frames (frames 0-1 and 2-3): centre times 0.25 and 1.25 s.
        let pts = mean_over_time(&[&a], 2.0, 1, 2);
        assert_eq!(pts, vec![(0.25, 1.0), (1.25, 1.0)]);
    }
}
