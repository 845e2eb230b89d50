//! The report: the ablation table (rows configurations, columns metrics), JSON, and a folder with
//! `report.md`, `report.json` and PNG plots.
use crate::plot::{self, PerJoint};
use crate::runner::ConfigResult;
use crate::score::Metrics;
use crate::source::DataDescription;
use crate::EvalError;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A metric's name, unit and definition (also written into the report).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Definition {
    pub key: &'static str,
    pub column: &'static str,
    pub unit: &'static str,
    pub definition: &'static str,
}

/// The metrics, in table order, with the definitions the `metrics` module implements.
pub const DEFINITIONS: [Definition; 10] = [
    Definition {
        key: "mpjpe_mm",
        column: "MPJPE",
        unit: "mm",
        definition: "mean over frames and all 24 joints of the distance between predicted and true global joint positions, no alignment",
    },
    Definition {
        key: "pa_mpjpe_mm",
        column: "PA-MPJPE",
        unit: "mm",
        definition: "as MPJPE after aligning each predicted frame to the truth by the best similarity transform (rotation, translation, uniform scale; no reflection)",
    },
    Definition {
        key: "jitter",
        column: "jitter",
        unit: "10^2 m/s^3",
        definition: "mean over joints and frames of the norm of the jerk of the predicted global joint positions, third forward difference times fps^3, divided by 100 (jitter_truth: the same on the truth)",
    },
    Definition {
        key: "sip_deg",
        column: "SIP",
        unit: "deg",
        definition: "mean angle between predicted and true global rotations of the upper legs and upper arms (joints 1, 2, 16, 17), both relative to the root",
    },
    Definition {
        key: "angular_deg",
        column: "angular",
        unit: "deg",
        definition: "as SIP over all 24 joints; root, ankles, feet, wrists and hands take their nearest scored ancestor's rotation (set equal, as TransPose), the root contributes 0",
    },
    Definition {
        key: "root_aligned_cm",
        column: "root-al.",
        unit: "cm",
        definition: "mean over frames and 24 joints of the joint position error with root position and rotation aligned: both poses' root-relative rotations (ignored joints masked) through forward kinematics on the subject's skeleton",
    },
    Definition {
        key: "drift_percent",
        column: "drift",
        unit: "%",
        definition: "error of the root's displacement over the sequence, |(r^_T - r^_0) - (r_T - r_0)|, per metre of the true root's path length, in %; sequences travelling under 1 m are not scored; pooled as sum of errors / sum of distances",
    },
    Definition {
        key: "skating_cm",
        column: "skating",
        unit: "cm/frame",
        definition: "mean horizontal displacement of the predicted foot joint between consecutive frames while the truth has that foot in contact on both",
    },
    Definition {
        key: "penetration_fraction",
        column: "penetr.",
        unit: "%",
        definition: "share of (foot, frame) samples whose predicted foot joint is below the floor (2nd percentile of the true lower foot height)",
    },
    Definition {
        key: "penetration_depth_cm",
        column: "depth",
        unit: "cm",
        definition: "mean depth below the floor of those samples",
    },
];

fn value(m: &Metrics, key: &str) -> Option<f64> {
    match key {
        "mpjpe_mm" => m.mpjpe_mm,
        "pa_mpjpe_mm" => m.pa_mpjpe_mm,
        "jitter" => m.jitter,
        "sip_deg" => m.sip_deg,
        "angular_deg" => m.angular_deg,
        "root_aligned_cm" => m.root_aligned_cm,
        "drift_percent" => m.drift_percent,
        "skating_cm" => m.skating_cm,
        "penetration_fraction" => m.penetration_fraction.map(|f| 100.0 * f),
        "penetration_depth_cm" => m.penetration_depth_cm,
        _ => None,
    }
}

fn fmt(v: Option<f64>, key: &str) -> String {
    match v {
        None => "-".into(),
        Some(v) if key == "jitter" || key == "skating_cm" || key == "penetration_depth_cm" => {
            format!("{v:.3}")
        }
        Some(v) if v.abs() >= 100.0 => format!("{v:.1}"),
        Some(v) => format!("{v:.2}"),
    }
}

/// A configuration that could not be evaluated.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Skipped {
    pub config: String,
    pub error: String,
}

/// Everything an evaluation produced.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub tool: String,
    pub data: DataDescription,
    pub fps: f32,
    pub configs: Vec<ConfigResult>,
    pub skipped: Vec<Skipped>,
    pub definitions: Vec<Definition>,
}

impl Report {
    pub fn new(
        data: DataDescription,
        fps: f32,
        configs: Vec<ConfigResult>,
        skipped: Vec<Skipped>,
    ) -> Report {
        Report {
            tool: format!("simucap-eval {}", env!("CARGO_PKG_VERSION")),
            data,
            fps,
            configs,
            skipped,
            definitions: DEFINITIONS.to_vec(),
        }
    }

    /// The ablation table as aligned text: one row per configuration, one column per metric,
    /// then frames/s (all workers) and the mean single-thread step time.
    pub fn table_text(&self) -> String {
        let mut head: Vec<String> = vec!["config".into()];
        for d in &DEFINITIONS {
            head.push(format!("{} {}", d.column, d.unit));
        }
        head.push("frames/s".into());
        head.push("step µs".into());
        let mut rows = vec![head];
        for c in &self.configs {
            let mut r = vec![c.config.clone()];
            for d in &DEFINITIONS {
                r.push(fmt(value(&c.overall, d.key), d.key));
            }
            r.push(format!("{:.0}", c.frames_per_s));
            r.push(format!("{:.1}", c.mean_step_us));
            rows.push(r);
        }
        let cols = rows[0].len();
        let width: Vec<usize> = (0..cols)
            .map(|i| rows.iter().map(|r| r[i].chars().count()).max().unwrap_or(0))
            .collect();
        let mut out = String::new();
        for (k, r) in rows.iter().enumerate() {
            let cells: Vec<String> = r
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let pad = width[i] - c.chars().count();
                    if i == 0 {
                        format!("{c}{}", " ".repeat(pad))
                    } else {
                        format!("{}{c}", " ".repeat(pad))
                    }
                })
                .collect();
            out.push_str(cells.join("  ").trim_end());
            out.push('\n');
            if k == 0 {
                let total: usize = width.iter().sum::<usize>() + 2 * (cols - 1);
                out.push_str(&"-".repeat(total));
                out.push('\n');
            }
        }
        for s in &self.skipped {
            let _ = writeln!(out, "{}: not evaluated: {}", s.config, s.error);
        }
        out
    }

    fn markdown_table(&self) -> String {
        let mut out = String::from("| config |");
        for d in &DEFINITIONS {
            let _ = write!(out, " {} ({}) |", d.column, d.unit);
        }
        out.push_str(" frames/s | step µs |\n|---|");
        for _ in 0..DEFINITIONS.len() + 2 {
            out.push_str("---:|");
        }
        out.push('\n');
        for c in &self.configs {
            let _ = write!(out, "| {} |", c.config);
            for d in &DEFINITIONS {
                let _ = write!(out, " {} |", fmt(value(&c.overall, d.key), d.key));
            }
            let _ = writeln!(out, " {:.0} | {:.1} |", c.frames_per_s, c.mean_step_us);
        }
        out
    }

    /// The report as Markdown (plots referenced by file name, as `write` names them).
    pub fn markdown(&self, plots: &[(String, String)]) -> String {
        let d = &self.data;
        let mut out = String::new();
        let _ = writeln!(out, "# simucap evaluation\n");
        let _ = writeln!(
            out,
            "Data: {} `{}`, split `{}`, IMU `{}`, noise seed {}: {} sequences, {} frames ({:.1} min at {} Hz); {} failed to load. Tool: {}.\n",
            d.kind,
            d.path,
            d.split,
            d.imu,
            d.noise_seed.map_or("-".into(), |s| s.to_string()),
            d.sequences,
            d.frames,
            d.minutes,
            self.fps,
            d.failures.len(),
            self.tool
        );
        let _ = writeln!(
            out,
            "Sensors are synthesised already calibrated (segment orientation and world-frame free acceleration; the noisy copy adds mounting, calibration and drift errors). Each sequence starts with `reset` from its first ground-truth pose and velocity sites (as the init nets were trained), then runs causally frame by frame.\n"
        );
        let _ = writeln!(out, "## Overall (pooled over sequences)\n");
        out.push_str(&self.markdown_table());
        for s in &self.skipped {
            let _ = writeln!(out, "\n`{}` was not evaluated: {}", s.config, s.error);
        }
        let _ = writeln!(out, "\n## Definitions\n");
        for d in &DEFINITIONS {
            let _ = writeln!(out, "- **{}** ({}): {}.", d.column, d.unit, d.definition);
        }
        if !plots.is_empty() {
            let _ = writeln!(out, "\n## Plots\n");
            for (file, title) in plots {
                let _ = writeln!(out, "![{title}]({file})\n");
            }
        }
        for c in &self.configs {
            let _ = writeln!(
                out,
                "\n## `{}` (models {}): {} frames, {:.2} s, {:.0} frames/s with {} workers, {} failed sequences\n",
                c.config, c.models_version, c.frames, c.wall_s, c.frames_per_s, c.workers, c.failed_sequences
            );
            let _ = writeln!(
                out,
                "Pipeline health (summed): held sensor samples {}, time gaps {}, physics fallbacks {}, non-finite guards {}.\n",
                c.health.held_sensor_samples, c.health.time_gaps, c.health.physics_fallbacks, c.health.non_finite_guards
            );
            out.push_str("| sequence | source | frames |");
            for d in &DEFINITIONS {
                let _ = write!(out, " {} |", d.column);
            }
            out.push_str("\n|---|---|---:|");
            for _ in 0..DEFINITIONS.len() {
                out.push_str("---:|");
            }
            out.push('\n');
            for s in &c.sequences {
                let _ = write!(out, "| `{}` | {} | {} |", s.name, s.source, s.frames);
                if let Some(e) = &s.error {
                    let _ = writeln!(out, " failed: {} |", e.replace('|', "/"));
                    continue;
                }
                for d in &DEFINITIONS {
                    let _ = write!(out, " {} |", fmt(value(&s.metrics, d.key), d.key));
                }
                out.push('\n');
            }
        }
        if !d.failures.is_empty() {
            let _ = writeln!(out, "\n## Sequences that failed to load\n");
            for f in &d.failures {
                let _ = writeln!(out, "- `{}`: {}", f.name, f.error);
            }
        }
        out
    }

    /// The report as pretty JSON.
    pub fn json(&self) -> Result<String, EvalError> {
        serde_json::to_string_pretty(self).map_err(|e| EvalError::Data(e.to_string()))
    }

    /// Write `report.md`, `report.json` and the plots into `dir` (created). Returns the files.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
        let io = |p: &Path, e: std::io::Error| EvalError::Io {
            path: p.display().to_string(),
            source: e,
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let mut files = Vec::new();
        let mut plots = Vec::new();
        if !self.configs.is_empty() {
            for (file, which, title) in [
                (
                    "per_joint_root_aligned.png",
                    PerJoint::RootAligned,
                    "per-joint root-aligned error",
                ),
                (
                    "per_joint_angular.png",
                    PerJoint::Angular,
                    "per-joint angular error",
                ),
                (
                    "per_joint_global.png",
                    PerJoint::GlobalPosition,
                    "per-joint global error",
                ),
            ] {
                let p = dir.join(file);
                plot::per_joint_bars(&p, &self.configs, which)?;
                plots.push((file.to_string(), title.to_string()));
                files.push(p);
            }
            let p = dir.join("error_over_time.png");
            plot::error_over_time(&p, &self.configs, f64::from(self.fps))?;
            plots.push(("error_over_time.png".into(), "error over time".into()));
            files.push(p);
        }
        let md = dir.join("report.md");
        std::fs::write(&md, self.markdown(&plots)).map_err(|e| io(&md, e))?;
        files.push(md);
        let js = dir.join("report.json");
        std::fs::write(&js, self.json()?).map_err(|e| io(&js, e))?;
        files.push(js);
        Ok(files)
    }
}
