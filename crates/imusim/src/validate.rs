//! Validation of the synthesis against a real sensor: BROAD (Laidig, Caruso, Cereatti & Seel,
//! *BROAD — A Benchmark for Robust Inertial Orientation Estimation*, Data 6(7), 2021; CC BY 4.0),
//! one rigid IMU (myon aktos-t) tracked by OptiTrack, 285.7 Hz, ENU (z-up).
//!
//! `(optical orientation + position) => synthesised gyro / accelerometer` with *this crate's*
//! [`synthesize_track`], compared with what the IMU measured:
//!
//! 1. **Time offset**: the integer lag maximising the Pearson correlation of the gyro *norms*
//!    (rotation-invariant, so it needs no alignment first), searched over ±0.5 s.
//! 2. **Sensor-to-marker rotation**: Wahba's problem on the gyro vectors,
//!    `min_q Σ |ω_meas − q ω_opt q*|²`, solved in closed form by Horn's quaternion method
//!    (Horn, *Closed-form solution of absolute orientation using unit quaternions*, JOSA A 4(4),
//!    1987: the eigenvector of the largest eigenvalue of the 4×4 matrix N), with a cyclic
//!    Jacobi eigensolver (`simucap_body::horn`).
//! 3. **Lever arm** (optional, off by default; `--lever-arm` in the example): the accelerometer
//!    is not at the optical rigid body's origin; the
//!    offset `r` (marker frame) enters the synthesised specific force linearly,
//!    `f = R_s^T (D²(p + R r) + g up)`, so it is a linear least-squares fit (ridge-regularised for
//!    the translation-only trials, where rotation does not excite it).
//! 4. **Metrics** on BROAD's `movement` samples where both signals are finite (optical gaps are
//!    NaN and propagate through the difference stencils): vector RMSE `√(mean |e|²)` and the mean
//!    over axes of the Pearson correlation, for the gyro, the raw accelerometer (sensor frame,
//!    with gravity) and the free acceleration (world frame: measured = `R_opt · f_meas − g up`).
//! 5. **60 Hz**: the optical track is resampled (slerp / linear) at 60 Hz and synthesised with
//!    n = 4; the measured signals are box-car averaged over each 1/60 s frame, which is what a
//!    60 Hz device output (strap-down integrated increments) approximates.
//!
//! Everything is estimated from the data (lag, rotation, lever arm); nothing is hand-tuned.
use crate::synth::{angular_velocity, second_difference, synthesize_track, SynthConfig};
use glam::{DVec3, Quat, Vec3};
use std::path::{Path, PathBuf};

/// BROAD's gravity: ENU, z-up. Local g in Berlin is 9.813 m/s²; we use the crate's 9.81.
pub const BROAD_UP: Vec3 = Vec3::Z;

/// Errors reading a dumped trial.
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {msg}")]
    Format { path: PathBuf, msg: String },
    #[error("could not run the HDF5 dump script with `{python}`: {msg} (needs Python 3 with numpy and h5py: `pip install numpy h5py`, or set SIMUCAP_PYTHON)")]
    Python { python: String, msg: String },
}

/// One BROAD trial (native rate).
#[derive(Clone, Debug)]
pub struct BroadTrial {
    pub name: String,
    pub fs: f64,
    /// Measured accelerometer, sensor frame, m/s².
    pub acc: Vec<Vec3>,
    /// Measured gyroscope, sensor frame, rad/s.
    pub gyr: Vec<Vec3>,
    /// Optical position (m), minus its mean (so f32 keeps sub-micrometre resolution). NaN in gaps.
    pub pos: Vec<Vec3>,
    /// Optical orientation (marker → ENU). NaN in gaps.
    pub quat: Vec<Quat>,
    /// BROAD's mask of the samples to evaluate.
    pub movement: Vec<bool>,
}

/// The dump script, embedded so the library can run it from a temporary folder.
pub const DUMP_SCRIPT: &str = include_str!("../scripts/broad_dump.py");

/// Python to use: `$SIMUCAP_PYTHON`, else the workspace venv (`.venv/bin/python` above this crate),
/// else `python3`.
pub fn default_python() -> String {
    if let Ok(p) = std::env::var("SIMUCAP_PYTHON") {
        return p;
    }
    // Canonicalise the venv folder (not the interpreter, which is a symlink out of the venv):
    // Python finds its venv from the path it is started with.
    if let Ok(venv) =
        std::fs::canonicalize(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv"))
    {
        let py = venv.join("bin/python");
        if py.exists() {
            return py.to_string_lossy().into_owned();
        }
    }
    "python3".to_string()
}

/// Run the dump script on `data_dir` into `out_dir` (a temporary folder); returns the trial names.
pub fn dump_hdf5(
    data_dir: &Path,
    out_dir: &Path,
    python: &str,
) -> Result<Vec<String>, ValidateError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ValidateError::Io { path, source }
    };
    std::fs::create_dir_all(out_dir).map_err(io(out_dir))?;
    let script = out_dir.join("broad_dump.py");
    std::fs::write(&script, DUMP_SCRIPT).map_err(io(&script))?;
    let out = std::process::Command::new(python)
        .arg(&script)
        .arg(data_dir)
        .arg(out_dir)
        .output()
        .map_err(|e| ValidateError::Python {
            python: python.into(),
            msg: e.to_string(),
        })?;
    if !out.status.success() {
        return Err(ValidateError::Python {
            python: python.into(),
            msg: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    Ok(String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty())
        .collect())
}

fn read_f64(path: &Path, rows: usize, cols: usize) -> Result<Vec<f64>, ValidateError> {
    let bytes = std::fs::read(path).map_err(|source| ValidateError::Io {
        path: path.into(),
        source,
    })?;
    if bytes.len() != rows * cols * 8 {
        return Err(ValidateError::Format {
            path: path.into(),
            msg: format!("{} bytes, expected {rows} x {cols} f64", bytes.len()),
        });
    }
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect())
}

/// Load a trial written by [`dump_hdf5`].
pub fn load_trial(dir: &Path) -> Result<BroadTrial, ValidateError> {
    let meta_path = dir.join("meta.txt");
    let meta = std::fs::read_to_string(&meta_path).map_err(|source| ValidateError::Io {
        path: meta_path.clone(),
        source,
    })?;
    let field = |k: &str| -> Result<f64, ValidateError> {
        meta.lines()
            .find_map(|l| l.strip_prefix(k).map(str::trim))
            .and_then(|v| v.parse::<f64>().ok())
            .ok_or_else(|| ValidateError::Format {
                path: meta_path.clone(),
                msg: format!("missing `{k}`"),
            })
    };
    let rows = field("rows ")? as usize;
    let fs = field("sampling_rate ")?;
    if !(fs.is_finite() && fs > 0.0) {
        return Err(ValidateError::Format {
            path: meta_path,
            msg: format!("bad sampling_rate {fs}"),
        });
    }
    let v3 = |d: Vec<f64>| -> Vec<Vec3> {
        d.chunks_exact(3)
            .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
            .collect()
    };
    let acc = v3(read_f64(&dir.join("imu_acc.f64"), rows, 3)?);
    let gyr = v3(read_f64(&dir.join("imu_gyr.f64"), rows, 3)?);
    let pos64 = read_f64(&dir.join("opt_pos.f64"), rows, 3)?;
    let (mut mean, mut cnt) = ([0f64; 3], 0usize);
    for c in pos64.chunks_exact(3) {
        if c.iter().all(|x| x.is_finite()) {
            for k in 0..3 {
                mean[k] += c[k];
            }
            cnt += 1;
        }
    }
    let mean = mean.map(|m| m / cnt.max(1) as f64);
    let pos = pos64
        .chunks_exact(3)
        .map(|c| {
            Vec3::new(
                (c[0] - mean[0]) as f32,
                (c[1] - mean[1]) as f32,
                (c[2] - mean[2]) as f32,
            )
        })
        .collect();
    // BROAD quaternions are w, x, y, z.
    let quat = read_f64(&dir.join("opt_quat.f64"), rows, 4)?
        .chunks_exact(4)
        .map(|c| Quat::from_xyzw(c[1] as f32, c[2] as f32, c[3] as f32, c[0] as f32))
        .collect();
    let mpath = dir.join("movement.u8");
    let m = std::fs::read(&mpath).map_err(|source| ValidateError::Io {
        path: mpath.clone(),
        source,
    })?;
    if m.len() != rows {
        return Err(ValidateError::Format {
            path: mpath,
            msg: format!("{} bytes, expected {rows}", m.len()),
        });
    }
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(BroadTrial {
        name,
        fs,
        acc,
        gyr,
        pos,
        quat,
        movement: m.iter().map(|&b| b != 0).collect(),
    })
}

// ---------------------------------------------------------------------------------------------
// Estimation helpers (pure).

/// Pearson correlation of paired samples (NaN pairs skipped); NaN if fewer than 2 or no variance.
pub fn pearson(pairs: impl Iterator<Item = (f32, f32)>) -> f64 {
    let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0f64, 0f64, 0f64, 0f64, 0f64, 0f64);
    for (x, y) in pairs {
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        let (x, y) = (x as f64, y as f64);
        n += 1.0;
        sx += x;
        sy += y;
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
    }
    if n < 2.0 {
        return f64::NAN;
    }
    let cov = sxy - sx * sy / n;
    let vx = sxx - sx * sx / n;
    let vy = syy - sy * sy / n;
    cov / (vx * vy).sqrt()
}

/// The lag `L` in `-max..=max` maximising `corr(x[k + L], y[k])`.
pub fn best_lag(x: &[f32], y: &[f32], max: usize) -> (isize, f64) {
    let mut best = (0isize, f64::NEG_INFINITY);
    let max = max as isize;
    for lag in -max..=max {
        let r = pearson((0..y.len()).filter_map(|k| {
            let j = k as isize + lag;
            (j >= 0 && (j as usize) < x.len()).then(|| (x[j as usize], y[k]))
        }));
        if r.is_finite() && r > best.1 {
            best = (lag, r);
        }
    }
    best
}

/// Offset in (-0.5, 0.5) of the vertex of the parabola through corr(lag - 1), corr(lag), corr(lag + 1).
fn parabolic_peak(x: &[f32], y: &[f32], lag: isize) -> f64 {
    let c = |l: isize| {
        pearson((0..y.len()).filter_map(|k| {
            let j = k as isize + l;
            (j >= 0 && (j as usize) < x.len()).then(|| (x[j as usize], y[k]))
        }))
    };
    let (a, b, d) = (c(lag - 1), c(lag), c(lag + 1));
    let den = a - 2.0 * b + d;
    if !(den.is_finite() && den < 0.0) {
        return 0.0;
    }
    (0.5 * (a - d) / den).clamp(-0.5, 0.5)
}

/// Solve Wahba's problem: the unit quaternion `q` minimising `Σ |b − q a q*|²` over pairs `(a, b)`
/// (Horn 1987). Non-finite pairs are skipped. Returns identity for degenerate input.
pub fn wahba(pairs: impl Iterator<Item = (Vec3, Vec3)>) -> Quat {
    let mut s = [[0f64; 3]; 3]; // s[i][j] = Σ a_i b_j
    for (a, b) in pairs {
        if !(a.is_finite() && b.is_finite()) {
            continue;
        }
        let (a, b) = (a.as_dvec3(), b.as_dvec3());
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += a[i] * b[j];
            }
        }
    }
    let q = simucap_body::horn_rotation(s);
    normalize_or_identity(Quat::from_xyzw(
        q.x as f32, q.y as f32, q.z as f32, q.w as f32,
    ))
}

fn normalize_or_identity(q: Quat) -> Quat {
    let l = q.length();
    if l.is_finite() && l > 1e-12 {
        q / l
    } else {
        Quat::IDENTITY
    }
}

/// Vector RMSE and mean per-axis Pearson correlation over samples where `mask` is set and both
/// are finite.
pub fn compare(synth: &[Vec3], meas: &[Vec3], mask: &[bool]) -> Metric {
    let idx: Vec<usize> = (0..synth.len().min(meas.len()).min(mask.len()))
        .filter(|&k| mask[k] && synth[k].is_finite() && meas[k].is_finite())
        .collect();
    let mut se = 0f64;
    for &k in &idx {
        se += (synth[k] - meas[k]).as_dvec3().length_squared();
    }
    let rmse = (se / idx.len().max(1) as f64).sqrt();
    let corr = (0..3)
        .map(|a| pearson(idx.iter().map(|&k| (synth[k][a], meas[k][a]))))
        .sum::<f64>()
        / 3.0;
    let rms_meas = (idx
        .iter()
        .map(|&k| meas[k].as_dvec3().length_squared())
        .sum::<f64>()
        / idx.len().max(1) as f64)
        .sqrt();
    Metric {
        rmse,
        corr,
        rms_meas,
        samples: idx.len(),
    }
}

/// One comparison.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metric {
    /// `√(mean |synth − meas|²)`.
    pub rmse: f64,
    /// Mean over x, y, z of the Pearson correlation.
    pub corr: f64,
    /// `√(mean |meas|²)` (the signal's size, to read the RMSE against).
    pub rms_meas: f64,
    pub samples: usize,
}

/// Least-squares lever arm: `r = argmin Σ |e_k − M_k r|²  + λ |r|²` for 3×3 `M_k`.
fn lever_arm_fit(ms: &[[Vec3; 3]], es: &[Vec3], lambda: f64) -> Vec3 {
    let mut ata = [[0f64; 3]; 3];
    let mut atb = [0f64; 3];
    for (m, e) in ms.iter().zip(es) {
        if !(m.iter().all(|c| c.is_finite()) && e.is_finite()) {
            continue;
        }
        // m = columns of M.
        for i in 0..3 {
            for j in 0..3 {
                ata[i][j] += m[i].as_dvec3().dot(m[j].as_dvec3());
            }
            atb[i] += m[i].as_dvec3().dot(e.as_dvec3());
        }
    }
    for i in 0..3 {
        ata[i][i] += lambda;
    }
    solve3(ata, atb)
        .map(|x| Vec3::new(x[0] as f32, x[1] as f32, x[2] as f32))
        .unwrap_or(Vec3::ZERO)
}

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let m = glam::DMat3::from_cols(
        DVec3::new(a[0][0], a[1][0], a[2][0]),
        DVec3::new(a[0][1], a[1][1], a[2][1]),
        DVec3::new(a[0][2], a[1][2], a[2][2]),
    );
    let det = m.determinant();
    if !det.is_finite() || det.abs() < 1e-300 {
        return None;
    }
    let x = m.inverse() * DVec3::from_array(b);
    Some(x.to_array())
}

/// Box-car average of `v` (rate `fs`) over `[t - w/2, t + w/2)` for each `t` in `times` (s).
pub fn boxcar(v: &[Vec3], fs: f64, times: &[f64], w: f64) -> Vec<Vec3> {
    times
        .iter()
        .map(|&t| {
            let a = ((t - w / 2.0) * fs).ceil().max(0.0) as usize;
            let b = (((t + w / 2.0) * fs).ceil().max(0.0) as usize).min(v.len());
            if b <= a {
                return Vec3::NAN;
            }
            let s: DVec3 = v[a..b].iter().map(|x| x.as_dvec3()).sum();
            (s / (b - a) as f64).as_vec3()
        })
        .collect()
}

/// Linear / slerp interpolation at times `times` (s) of a track sampled at `fs`.
pub fn resample(pos: &[Vec3], quat: &[Quat], fs: f64, times: &[f64]) -> (Vec<Vec3>, Vec<Quat>) {
    let len = pos.len().min(quat.len());
    times
        .iter()
        .map(|&t| {
            let x = t * fs;
            if !(x >= 0.0 && x <= (len - 1) as f64) || len < 2 {
                return (
                    Vec3::NAN,
                    Quat::from_xyzw(f32::NAN, f32::NAN, f32::NAN, f32::NAN),
                );
            }
            let i = (x.floor() as usize).min(len.saturating_sub(2));
            let u = (x - i as f64).clamp(0.0, 1.0) as f32;
            (pos[i].lerp(pos[i + 1], u), quat[i].slerp(quat[i + 1], u))
        })
        .unzip()
}

/// Heading drift of pure gyro integration (a 6-axis device without magnetometer after its tilt
/// is corrected by gravity drifts only in heading).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    /// Integration time, s (first to last movement sample).
    pub duration: f64,
    /// Heading error at the end, rad (twist about up of `q_ref · q_int⁻¹`).
    pub heading_end: f64,
    /// Largest |heading error| on the way, rad.
    pub heading_max: f64,
}

/// Integrate the measured gyro (bias = mean over the rest samples before the movement) from the
/// reference orientation at the first movement sample, `q(k+1) = q(k) Exp(ω(k) dt)`, and follow
/// the heading error against the reference.
pub fn heading_drift(
    ori_ref: &[Quat],
    gyr: &[Vec3],
    movement: &[bool],
    rest: &[bool],
    dt: f32,
) -> Drift {
    let len = ori_ref
        .len()
        .min(gyr.len())
        .min(movement.len())
        .min(rest.len());
    let none = Drift {
        duration: 0.0,
        heading_end: f64::NAN,
        heading_max: f64::NAN,
    };
    let Some(k0) = (0..len).find(|&k| movement[k] && ori_ref[k].is_finite()) else {
        return none;
    };
    let Some(k1) = (k0..len)
        .rev()
        .find(|&k| movement[k] && ori_ref[k].is_finite())
    else {
        return none;
    };
    let (mut b, mut nb) = (DVec3::ZERO, 0usize);
    for k in 0..k0 {
        if rest[k] {
            b += gyr[k].as_dvec3();
            nb += 1;
        }
    }
    let bias = (b / nb.max(1) as f64).as_vec3();
    let mut q = ori_ref[k0];
    let (mut end, mut max) = (0f64, 0f64);
    for k in k0..k1 {
        if ori_ref[k].is_finite() {
            let mut e = ori_ref[k] * q.inverse();
            if e.w < 0.0 {
                e = -e;
            }
            // Twist about up (z in BROAD) of the world-frame error.
            let psi = 2.0 * f64::from(e.z).atan2(f64::from(e.w));
            end = psi;
            max = max.max(psi.abs());
        }
        q = (q * Quat::from_scaled_axis((gyr[k] - bias) * dt)).normalize();
    }
    Drift {
        duration: f64::from(dt) * (k1 - k0) as f64,
        heading_end: end,
        heading_max: max,
    }
}

/// Per-trial validation result.
#[derive(Clone, Debug)]
pub struct TrialReport {
    /// Gyro-only heading drift against the optical reference.
    pub drift: Drift,
    pub name: String,
    /// Estimated time offset, samples at the native rate (optical sample k + lag ↔ IMU sample k).
    pub lag: f64,
    /// Correlation of gyro norms at that lag.
    pub lag_corr: f64,
    /// Estimated rotation, marker frame → sensor frame (angle reported in degrees by the example).
    pub q_sensor_from_marker: Quat,
    /// Estimated lever arm (marker frame, m), zero when not fitted.
    pub lever_arm: Vec3,
    /// (n, gyro, raw acc, free acc) at the native rate, one entry per n (movement samples).
    pub native: Vec<Row>,
    /// (n, gyro, raw acc, free acc) at 60 Hz (movement samples).
    pub at60: Vec<Row>,
    /// The same on the rest samples (1 s away from any movement): the comparison's noise floor
    /// (optical noise through the difference stencils + sensor noise + bias).
    pub native_rest: Vec<Row>,
    pub at60_rest: Vec<Row>,
    /// Residual `meas − synth` of the gyro and raw acc at 60 Hz (n = 4), every frame, for the
    /// noise fit; `mask60` / `rest60` mark the movement / rest frames.
    pub resid60_gyro: Vec<Vec3>,
    pub resid60_acc: Vec<Vec3>,
    pub mask60: Vec<bool>,
    pub rest60: Vec<bool>,
}

/// Settings of [`validate_trial`].
#[derive(Clone, Debug)]
pub struct ValidateConfig {
    pub max_lag_s: f64,
    /// Refine the lag below one sample (parabolic peak of the norm correlation).
    pub subsample_lag: bool,
    pub fit_lever_arm: bool,
    /// Second-difference half-windows to evaluate at the native rate.
    pub native_n: Vec<usize>,
    /// ... and at 60 Hz.
    pub n60: Vec<usize>,
    pub gravity: f32,
}

impl Default for ValidateConfig {
    fn default() -> Self {
        ValidateConfig {
            max_lag_s: 0.5,
            subsample_lag: true,
            fit_lever_arm: false,
            native_n: vec![1, 19],
            n60: vec![1, 4],
            gravity: crate::GRAVITY,
        }
    }
}

fn evaluate(
    ori_s: &[Quat],
    pos_s: &[Vec3],
    dt: f32,
    n: usize,
    gravity: f32,
    gyr: &[Vec3],
    acc: &[Vec3],
    mask: &[bool],
    rest: &[bool],
) -> (Row, Row, Vec<Vec3>, Vec<Vec3>) {
    let cfg = SynthConfig {
        n,
        gravity,
        up: BROAD_UP,
    };
    let tr = synthesize_track(ori_s, pos_s, dt, &cfg);
    let sg: Vec<Vec3> = tr.iter().map(|s| s.gyro).collect();
    let sa: Vec<Vec3> = tr.iter().map(|s| s.raw_acc).collect();
    let sf: Vec<Vec3> = tr.iter().map(|s| s.free_acc).collect();
    let mf: Vec<Vec3> = acc
        .iter()
        .zip(ori_s)
        .map(|(a, q)| *q * *a - gravity * BROAD_UP)
        .collect();
    let rg = gyr.iter().zip(&sg).map(|(m, s)| *m - *s).collect();
    let ra = acc.iter().zip(&sa).map(|(m, s)| *m - *s).collect();
    let row = |m: &[bool]| {
        (
            n,
            compare(&sg, gyr, m),
            compare(&sa, acc, m),
            compare(&sf, &mf, m),
        )
    };
    (row(mask), row(rest), rg, ra)
}

/// `(n, gyro, raw acc, free acc)`.
pub type Row = (usize, Metric, Metric, Metric);

/// Samples with `!movement` at least `margin` samples away from any movement sample.
pub fn rest_mask(movement: &[bool], margin: usize) -> Vec<bool> {
    let n = movement.len();
    let mut dist = vec![usize::MAX; n];
    let mut last: Option<usize> = None;
    for k in 0..n {
        if movement[k] {
            last = Some(k);
        }
        if let Some(l) = last {
            dist[k] = k - l;
        }
    }
    last = None;
    for k in (0..n).rev() {
        if movement[k] {
            last = Some(k);
        }
        if let Some(l) = last {
            dist[k] = dist[k].min(l - k);
        }
    }
    dist.iter().map(|&d| d > margin).collect()
}

/// Validate one trial (see the module docs for the steps).
pub fn validate_trial(t: &BroadTrial, cfg: &ValidateConfig) -> TrialReport {
    let len = t
        .acc
        .len()
        .min(t.gyr.len())
        .min(t.pos.len())
        .min(t.quat.len())
        .min(t.movement.len());
    let dt = (1.0 / t.fs) as f32;
    // 1. Lag from gyro norms (optical angular velocity in the marker frame).
    let w_opt = angular_velocity(&t.quat[..len], dt);
    let x: Vec<f32> = w_opt.iter().map(|w| w.length()).collect();
    let y: Vec<f32> = t.gyr[..len].iter().map(|w| w.length()).collect();
    let (lag, lag_corr) = best_lag(&x, &y, (cfg.max_lag_s * t.fs).round() as usize);
    // Sub-sample refinement: parabola through the correlations at lag - 1, lag, lag + 1.
    let lag = lag as f64
        + if cfg.subsample_lag {
            parabolic_peak(&x, &y, lag)
        } else {
            0.0
        };
    // Optical track interpolated onto the IMU's time base: opt(k + lag) ↔ imu[k].
    let times: Vec<f64> = (0..len).map(|k| (k as f64 + lag) / t.fs).collect();
    let (pos, quat) = resample(&t.pos[..len], &t.quat[..len], t.fs, &times);
    let w_opt = angular_velocity(&quat, dt);
    let mask = &t.movement[..len];
    // 2. Rotation marker → sensor from the gyro vectors (movement samples).
    let q_sm = wahba((0..len).filter(|&k| mask[k]).map(|k| (w_opt[k], t.gyr[k])));
    let ori_s: Vec<Quat> = quat.iter().map(|q| *q * q_sm.inverse()).collect();
    // 3. Lever arm (marker frame) from the accelerometer, n = default at the native rate.
    let n_fit = crate::synth::default_n(t.fs as f32);
    let lever_arm = if cfg.fit_lever_arm {
        let cols: [Vec<Vec3>; 3] = std::array::from_fn(|c| {
            let e = Vec3::AXES[c];
            second_difference(&quat.iter().map(|q| *q * e).collect::<Vec<_>>(), dt, n_fit)
        });
        let d2p = second_difference(&pos, dt, n_fit);
        let (mut ms, mut es) = (Vec::new(), Vec::new());
        for k in (0..len).filter(|&k| mask[k]) {
            let rt = ori_s[k].inverse();
            ms.push([rt * cols[0][k], rt * cols[1][k], rt * cols[2][k]]);
            es.push(t.acc[k] - rt * (d2p[k] + cfg.gravity * BROAD_UP));
        }
        // Ridge λ: a 1 cm offset must explain at least ~ as much as λ penalises; in the translation
        // trials (no rotation) the normal matrix is ~0 and λ keeps r ≈ 0.
        lever_arm_fit(&ms, &es, ms.len() as f64 * 1e-2)
    } else {
        Vec3::ZERO
    };
    let pos_s: Vec<Vec3> = pos
        .iter()
        .zip(&quat)
        .map(|(p, q)| *p + *q * lever_arm)
        .collect();
    let rest = rest_mask(mask, t.fs.round() as usize);
    let (mut native, mut native_rest) = (Vec::new(), Vec::new());
    for &n in &cfg.native_n {
        let (m, r, _, _) = evaluate(
            &ori_s,
            &pos_s,
            dt,
            n,
            cfg.gravity,
            &t.gyr[..len],
            &t.acc[..len],
            mask,
            &rest,
        );
        native.push(m);
        native_rest.push(r);
    }
    // 5. 60 Hz.
    let dur = len as f64 / t.fs;
    let times: Vec<f64> = (0..(dur * 60.0).floor() as usize)
        .map(|j| j as f64 / 60.0)
        .collect();
    let (p60, q60) = resample(&pos_s, &ori_s, t.fs, &times);
    let g60 = boxcar(&t.gyr[..len], t.fs, &times, 1.0 / 60.0);
    let a60 = boxcar(&t.acc[..len], t.fs, &times, 1.0 / 60.0);
    let m60: Vec<bool> = times
        .iter()
        .map(|&tt| {
            mask.get((tt * t.fs).round() as usize)
                .copied()
                .unwrap_or(false)
        })
        .collect();
    let r60: Vec<bool> = times
        .iter()
        .map(|&tt| {
            rest.get((tt * t.fs).round() as usize)
                .copied()
                .unwrap_or(false)
        })
        .collect();
    let (mut at60, mut at60_rest) = (Vec::new(), Vec::new());
    let (mut resid60_gyro, mut resid60_acc) = (Vec::new(), Vec::new());
    for &n in &cfg.n60 {
        let (m, r, rg, ra) = evaluate(
            &q60,
            &p60,
            1.0 / 60.0,
            n,
            cfg.gravity,
            &g60,
            &a60,
            &m60,
            &r60,
        );
        if n == crate::N_AT_60HZ {
            resid60_gyro = rg;
            resid60_acc = ra;
        }
        at60.push(m);
        at60_rest.push(r);
    }
    let drift = heading_drift(&ori_s, &t.gyr[..len], mask, &rest, dt);
    TrialReport {
        drift,
        name: t.name.clone(),
        lag,
        lag_corr,
        q_sensor_from_marker: q_sm,
        lever_arm,
        native,
        at60,
        native_rest,
        at60_rest,
        resid60_gyro,
        resid60_acc,
        mask60: m60,
        rest60: r60,
    }
}

// ---------------------------------------------------------------------------------------------
// Noise fit on the rest phases.

/// Overlapping Allan deviation of one axis at cluster size `m` samples (IEEE Std 952-1997,
/// Allan variance annex; overlapping estimator as in El-Sheimy, Hou & Niu, IEEE TIM 57(1), 2008).
pub fn allan_deviation(x: &[f32], m: usize) -> f64 {
    let n = x.len();
    if m == 0 || n < 2 * m + 1 {
        return f64::NAN;
    }
    // Cumulative sums give cluster averages in O(1).
    let mut c = vec![0f64; n + 1];
    for i in 0..n {
        c[i + 1] = c[i] + x[i] as f64;
    }
    let avg = |k: usize| (c[k + m] - c[k]) / m as f64;
    let terms = n - 2 * m + 1;
    let s: f64 = (0..terms).map(|k| (avg(k + m) - avg(k)).powi(2)).sum();
    (s / (2.0 * terms as f64)).sqrt()
}

/// Rest-phase statistics of one trial.
#[derive(Clone, Debug)]
pub struct RestStats {
    pub name: String,
    /// Per rest segment: (start s, end s, gyro mean, acc bias = mean(f_meas − R_sᵀ g up)).
    pub segments: Vec<(f64, f64, Vec3, Vec3)>,
    /// White-noise density per axis from the Allan deviation (median of σ(τ)√τ for
    /// τ in 0.1..=1 s), gyro (rad/s/√Hz) and acc (m/s²/√Hz), on the longest segment.
    pub gyro_density: Vec3,
    pub acc_density: Vec3,
    /// Allan deviation (τ s, gyro per axis, acc per axis) on the longest segment.
    pub adev: Vec<(f64, Vec3, Vec3)>,
}

/// Rest segments (`movement == false` runs of at least `min_s`, trimmed by 1 s at both ends) and
/// their noise statistics.
pub fn rest_stats(t: &BroadTrial, q_sm: Quat, gravity: f32, min_s: f64) -> RestStats {
    let len = t
        .acc
        .len()
        .min(t.gyr.len())
        .min(t.quat.len())
        .min(t.movement.len());
    let trim = t.fs.round() as usize;
    let mut runs = Vec::new();
    let mut k = 0;
    while k < len {
        if t.movement[k] {
            k += 1;
            continue;
        }
        let a = k;
        while k < len && !t.movement[k] {
            k += 1;
        }
        if (k - a) as f64 / t.fs >= min_s + 2.0 {
            runs.push((a + trim, k - trim));
        }
    }
    let mut segments = Vec::new();
    for &(a, b) in &runs {
        let mut g = DVec3::ZERO;
        let mut ab = DVec3::ZERO;
        let (mut ng, mut na) = (0usize, 0usize);
        for k in a..b {
            g += t.gyr[k].as_dvec3();
            ng += 1;
            let rs = t.quat[k] * q_sm.inverse();
            let e = t.acc[k] - rs.inverse() * (gravity * BROAD_UP);
            if e.is_finite() {
                ab += e.as_dvec3();
                na += 1;
            }
        }
        segments.push((
            a as f64 / t.fs,
            b as f64 / t.fs,
            (g / ng.max(1) as f64).as_vec3(),
            (ab / na.max(1) as f64).as_vec3(),
        ));
    }
    let longest = runs.iter().copied().max_by_key(|(a, b)| b - a);
    let mut adev = Vec::new();
    let (mut gd, mut ad) = (Vec3::NAN, Vec3::NAN);
    if let Some((a, b)) = longest {
        let axis = |v: &[Vec3], i: usize| v[a..b].iter().map(|x| x[i]).collect::<Vec<f32>>();
        let gx: [Vec<f32>; 3] = std::array::from_fn(|i| axis(&t.gyr, i));
        let ax: [Vec<f32>; 3] = std::array::from_fn(|i| axis(&t.acc, i));
        let mut dens: (Vec<Vec3>, Vec<Vec3>) = (Vec::new(), Vec::new());
        let mut m = 1usize;
        while 2 * m < b - a {
            let tau = m as f64 / t.fs;
            let g = Vec3::from_array(std::array::from_fn(|i| allan_deviation(&gx[i], m) as f32));
            let ac = Vec3::from_array(std::array::from_fn(|i| allan_deviation(&ax[i], m) as f32));
            if (0.1..=1.0).contains(&tau) {
                dens.0.push(g * (tau as f32).sqrt());
                dens.1.push(ac * (tau as f32).sqrt());
            }
            adev.push((tau, g, ac));
            m = ((m as f64 * 1.5).ceil() as usize).max(m + 1);
        }
        gd = median3(&dens.0);
        ad = median3(&dens.1);
    }
    RestStats {
        name: t.name.clone(),
        segments,
        gyro_density: gd,
        acc_density: ad,
        adev,
    }
}

fn median3(v: &[Vec3]) -> Vec3 {
    if v.is_empty() {
        return Vec3::NAN;
    }
    Vec3::from_array(std::array::from_fn(|i| {
        let mut a: Vec<f32> = v.iter().map(|x| x[i]).collect();
        a.sort_by(f32::total_cmp);
        a[a.len() / 2]
    }))
}

/// Noise magnitudes fitted over all trials.
#[derive(Clone, Debug)]
pub struct NoiseFit {
    /// Median over trials and axes of the Allan white-noise density.
    pub gyro_density: f64,
    pub acc_density: f64,
    /// Bias random walk `√(mean Δb² / Δt)` over (first, last) rest segment pairs and axes.
    pub gyro_bias_walk: f64,
    pub acc_bias_walk: f64,
    /// RMS per axis of the rest-phase biases (one unit, so one draw of the turn-on bias).
    pub gyro_bias_rms: f64,
    pub acc_bias_rms: f64,
    /// RMS per axis of the 60 Hz residual (meas − synth, n = 4) on the movement frames of the
    /// undisturbed trials, each trial's mean residual (its bias) removed.
    pub gyro_resid60: f64,
    pub acc_resid60: f64,
    /// The same on the rest frames: the comparison's floor (optical noise through the stencils
    /// plus sensor noise).
    pub gyro_rest60: f64,
    pub acc_rest60: f64,
    /// `√(moving² − rest²)`: the part of the residual that appears only with motion (the
    /// synthesis gap proper, as far as BROAD can separate it), per axis, per 60 Hz frame.
    pub gyro_gap60: f64,
    pub acc_gap60: f64,
    /// Heading random walk equivalent of the gyro-only drift, `√(mean ψ_end² / T)` over the
    /// undisturbed trials, rad/√s.
    pub heading_walk: f64,
    /// Lag-1 (one 60 Hz frame) autocorrelation of the movement residual: 0 for white noise.
    pub gyro_gap_lag1: f64,
    pub acc_gap_lag1: f64,
}

fn fit_noise(rest: &[RestStats], reports: &[TrialReport]) -> NoiseFit {
    let med = |mut v: Vec<f64>| -> f64 {
        v.retain(|x| x.is_finite());
        if v.is_empty() {
            return f64::NAN;
        }
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let gd = med(rest
        .iter()
        .flat_map(|r| r.gyro_density.to_array())
        .map(f64::from)
        .collect());
    let ad = med(rest
        .iter()
        .flat_map(|r| r.acc_density.to_array())
        .map(f64::from)
        .collect());
    let (mut gw, mut aw, mut cnt) = (0f64, 0f64, 0usize);
    let (mut gb, mut abias, mut nb) = (0f64, 0f64, 0usize);
    for r in rest {
        for s in &r.segments {
            gb += s.2.as_dvec3().length_squared();
            abias += s.3.as_dvec3().length_squared();
            nb += 3;
        }
        if let (Some(f), Some(l)) = (r.segments.first(), r.segments.last()) {
            let dt = 0.5 * (l.0 + l.1) - 0.5 * (f.0 + f.1);
            if r.segments.len() >= 2 && dt > 0.0 {
                gw += (l.2 - f.2).as_dvec3().length_squared() / dt;
                aw += (l.3 - f.3).as_dvec3().length_squared() / dt;
                cnt += 3;
            }
        }
    }
    // Per-axis RMS of a residual over the undisturbed trials, each trial's mean removed (its bias).
    let resid = |sel: fn(&TrialReport) -> &Vec<Vec3>, rest: bool| -> f64 {
        let (mut s, mut n) = (0f64, 0usize);
        for r in reports.iter().filter(|r| r.name.contains("undisturbed")) {
            let m = if rest { &r.rest60 } else { &r.mask60 };
            let v: Vec<DVec3> = sel(r)
                .iter()
                .zip(m)
                .filter(|(x, &k)| k && x.is_finite())
                .map(|(x, _)| x.as_dvec3())
                .collect();
            if v.is_empty() {
                continue;
            }
            let mean = v.iter().copied().sum::<DVec3>() / v.len() as f64;
            s += v.iter().map(|x| (*x - mean).length_squared()).sum::<f64>();
            n += 3 * v.len();
        }
        (s / n.max(1) as f64).sqrt()
    };
    // Lag-1 autocorrelation of the movement residual (undisturbed trials): is it white?
    let lag1 = |sel: fn(&TrialReport) -> &Vec<Vec3>| -> f64 {
        let mut pairs = Vec::new();
        for r in reports.iter().filter(|r| r.name.contains("undisturbed")) {
            let v = sel(r);
            for k in 1..v.len().min(r.mask60.len()) {
                if r.mask60[k] && r.mask60[k - 1] {
                    for a in 0..3 {
                        pairs.push((v[k - 1][a], v[k][a]));
                    }
                }
            }
        }
        pearson(pairs.into_iter())
    };
    let gap = |moving: f64, rest: f64| (moving * moving - rest * rest).max(0.0).sqrt();
    let (gm, gr) = (
        resid(|r| &r.resid60_gyro, false),
        resid(|r| &r.resid60_gyro, true),
    );
    let (am, ar) = (
        resid(|r| &r.resid60_acc, false),
        resid(|r| &r.resid60_acc, true),
    );
    NoiseFit {
        gyro_density: gd,
        acc_density: ad,
        gyro_bias_walk: (gw / cnt.max(1) as f64).sqrt(),
        acc_bias_walk: (aw / cnt.max(1) as f64).sqrt(),
        gyro_bias_rms: (gb / nb.max(1) as f64).sqrt(),
        acc_bias_rms: (abias / nb.max(1) as f64).sqrt(),
        gyro_resid60: gm,
        acc_resid60: am,
        gyro_rest60: gr,
        acc_rest60: ar,
        gyro_gap60: gap(gm, gr),
        acc_gap60: gap(am, ar),
        heading_walk: {
            let v: Vec<f64> = reports
                .iter()
                .filter(|r| {
                    r.name.contains("undisturbed")
                        && r.drift.heading_end.is_finite()
                        && r.drift.duration > 0.0
                })
                .map(|r| r.drift.heading_end.powi(2) / r.drift.duration)
                .collect();
            (v.iter().sum::<f64>() / v.len().max(1) as f64).sqrt()
        },
        gyro_gap_lag1: lag1(|r| &r.resid60_gyro),
        acc_gap_lag1: lag1(|r| &r.resid60_acc),
    }
}

/// The whole validation.
#[derive(Clone, Debug)]
pub struct BroadReport {
    pub trials: Vec<TrialReport>,
    pub rest: Vec<RestStats>,
    pub noise: NoiseFit,
}

/// `$SIMUCAP_DATA/real_imu/broad_optical_gt`, else `../shared/data/real_imu/broad_optical_gt`
/// relative to the workspace root.
pub fn default_broad_dir() -> PathBuf {
    let base = std::env::var_os("SIMUCAP_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    base.join("real_imu/broad_optical_gt")
}

/// Dump `data_dir` into `tmp` with Python, then validate every trial and fit the noise.
pub fn run_broad(
    data_dir: &Path,
    tmp: &Path,
    cfg: &ValidateConfig,
) -> Result<BroadReport, ValidateError> {
    let names = dump_hdf5(data_dir, tmp, &default_python())?;
    let mut trials = Vec::new();
    let mut rest = Vec::new();
    for n in names {
        let t = load_trial(&tmp.join(&n))?;
        let r = validate_trial(&t, cfg);
        rest.push(rest_stats(&t, r.q_sensor_from_marker, cfg.gravity, 5.0));
        trials.push(r);
    }
    let noise = fit_noise(&rest, &trials);
    Ok(BroadReport {
        trials,
        rest,
        noise,
    })
}

/// The report as Markdown tables.
pub fn markdown(r: &BroadReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "### Alignment (estimated per trial)\n");
    let _ = writeln!(s, "| trial | lag (samples) | norm corr | sensor←marker rotation (deg) | lever arm (mm, marker frame) |");
    let _ = writeln!(s, "|---|---:|---:|---:|---|");
    for t in &r.trials {
        let l = t.lever_arm * 1000.0;
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.4} | {:.2} | ({:.1}, {:.1}, {:.1}) |",
            t.name,
            t.lag,
            t.lag_corr,
            t.q_sensor_from_marker
                .angle_between(Quat::IDENTITY)
                .to_degrees(),
            l.x,
            l.y,
            l.z
        );
    }
    let table = |s: &mut String, title: &str, rows: &dyn Fn(&TrialReport) -> &Vec<Row>| {
        let _ = writeln!(s, "\n### {title}\n");
        let _ = writeln!(s, "RMSE (rms of the measured signal in brackets) and mean per-axis Pearson correlation.\n");
        let _ = writeln!(s, "| trial | n | gyro RMSE rad/s | gyro corr | raw acc RMSE m/s² | raw acc corr | free acc RMSE m/s² | free acc corr |");
        let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|");
        for t in &r.trials {
            for (n, g, a, f) in rows(t) {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.4} ({:.3}) | {:.4} | {:.3} ({:.2}) | {:.4} | {:.3} ({:.3}) | {:.4} |",
                    t.name, n, g.rmse, g.rms_meas, g.corr, a.rmse, a.rms_meas, a.corr, f.rmse, f.rms_meas, f.corr
                );
            }
        }
    };
    table(&mut s, "Native rate (285.7 Hz)", &|t| &t.native);
    table(
        &mut s,
        "Resampled to 60 Hz (measured: 1/60 s box-car average)",
        &|t| &t.at60,
    );
    let _ = writeln!(
        s,
        "\n### Noise floor of the comparison: the same at rest (1 s away from movement)\n"
    );
    let _ = writeln!(
        s,
        "| trial | rate | n | gyro RMSE rad/s | free acc RMSE m/s² |"
    );
    let _ = writeln!(s, "|---|---|---:|---:|---:|");
    for t in &r.trials {
        for (rate, rows) in [("native", &t.native_rest), ("60 Hz", &t.at60_rest)] {
            for (n, g, _, f) in rows {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:.4} | {:.3} |",
                    t.name, rate, n, g.rmse, f.rmse
                );
            }
        }
    }
    let _ = writeln!(s, "\n### Rest phases (noise fit)\n");
    let _ = writeln!(s, "| trial | rest segments (s) | gyro density rad/s/√Hz (x, y, z) | acc density m/s²/√Hz (x, y, z) | gyro bias first→last (rad/s) | acc bias first→last (m/s²) |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for t in &r.rest {
        let segs: Vec<String> = t
            .segments
            .iter()
            .map(|x| format!("{:.0}-{:.0}", x.0, x.1))
            .collect();
        let v = |v: Vec3, p: usize| format!("({:.p$e}, {:.p$e}, {:.p$e})", v.x, v.y, v.z, p = p);
        let (fg, lg, fa, la) = match (t.segments.first(), t.segments.last()) {
            (Some(f), Some(l)) => (v(f.2, 1), v(l.2, 1), v(f.3, 1), v(l.3, 1)),
            _ => Default::default(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} → {} | {} → {} |",
            t.name,
            segs.join(", "),
            v(t.gyro_density, 2),
            v(t.acc_density, 2),
            fg,
            lg,
            fa,
            la
        );
    }
    let _ = writeln!(
        s,
        "\n### Heading drift of gyro-only integration (bias from the first rest phase)\n"
    );
    let _ = writeln!(s, "| trial | duration (s) | heading error at end (deg) | max |heading error| (deg) | equivalent random walk (deg/√s) |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|");
    for t in &r.trials {
        let d = t.drift;
        let _ = writeln!(
            s,
            "| {} | {:.0} | {:.2} | {:.2} | {:.3} |",
            t.name,
            d.duration,
            d.heading_end.to_degrees(),
            d.heading_max.to_degrees(),
            d.heading_end.abs().to_degrees() / d.duration.max(1e-9).sqrt()
        );
    }
    let n = &r.noise;
    let _ = writeln!(s, "\n### Fitted magnitudes\n");
    let _ = writeln!(s, "| quantity | gyro | acc |");
    let _ = writeln!(s, "|---|---:|---:|");
    let _ = writeln!(s, "| white-noise density (Allan, median over trials and axes) | {:.3e} rad/s/√Hz | {:.3e} m/s²/√Hz |", n.gyro_density, n.acc_density);
    let _ = writeln!(s, "| bias random walk √(mean Δb²/Δt), first vs last rest phase | {:.3e} rad/s/√s | {:.3e} m/s²/√s |", n.gyro_bias_walk, n.acc_bias_walk);
    let _ = writeln!(
        s,
        "| rest bias, RMS per axis | {:.3e} rad/s | {:.3e} m/s² |",
        n.gyro_bias_rms, n.acc_bias_rms
    );
    let _ = writeln!(s, "| 60 Hz residual meas − synth (n = 4), undisturbed trials, movement, bias removed, RMS per axis | {:.3e} rad/s | {:.3e} m/s² |", n.gyro_resid60, n.acc_resid60);
    let _ = writeln!(
        s,
        "| the same at rest (optical noise + sensor noise) | {:.3e} rad/s | {:.3e} m/s² |",
        n.gyro_rest60, n.acc_rest60
    );
    let _ = writeln!(
        s,
        "| motion-only gap √(moving² − rest²) per 60 Hz frame | {:.3e} rad/s | {:.3e} m/s² |",
        n.gyro_gap60, n.acc_gap60
    );
    let _ = writeln!(s, "| heading random walk √(mean ψ_end² / T), undisturbed trials | {:.3e} rad/√s ({:.3} deg/√s) | |", n.heading_walk, n.heading_walk.to_degrees());
    let _ = writeln!(
        s,
        "| lag-1 autocorrelation of the movement residual (0 = white) | {:.3} | {:.3} |",
        n.gyro_gap_lag1, n.acc_gap_lag1
    );
    let tau = |r: f64| -1.0 / (60.0 * r.ln());
    let _ = writeln!(
        s,
        "| → Gauss–Markov correlation time τ = −(1/60 s)/ln ρ₁ | {:.1} ms | {:.1} ms |",
        1e3 * tau(n.gyro_gap_lag1),
        1e3 * tau(n.acc_gap_lag1)
    );
    s
}
