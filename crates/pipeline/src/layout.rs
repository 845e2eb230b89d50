//! The numbers the networks were trained with (`models/training/simucap_train/layout.py`), and the
//! one input normalisation, in Rust.
//!
//! Everything here is pure and allocation-free; [`ModelLayout::from_manifest`] reads the constants
//! that the manifest carries (so a retrained model with another `acc_scale` still normalises like its
//! training) and refuses a manifest whose layout this runtime cannot honour.
//!
//! # Input normalisation (layout.normalize_imu; TransPose appendix A.2)
//!
//! With `R_i` the global orientation of sensor `i`'s segment and `a_i` its global free acceleration
//! (m/s²), sensor 0 the pelvis:
//!
//! ```text
//! a_0' = R_0ᵀ a_0 / s,   a_i' = R_0ᵀ (a_i − a_0) / s   (i = 1..5),   s = acc_scale (30)
//! R_0' = R_0,            R_i' = R_0ᵀ R_i
//! x = [a_0' .. a_5' (6 × 3), R_0' .. R_5' (6 × 9, row-major)]
//! ```
//!
//! computed in f64 from normalised quaternions and rounded to f32 once, as the Python does.
//!
//! # 6D rotations (Zhou et al. 2019)
//!
//! The first two columns `[R00, R10, R20, R01, R11, R21]`; back to a matrix by Gram–Schmidt
//! (`b1 = n(a1)`, `b2 = n(a2 − (b1·a2) b1)`, `b3 = b1 × b2`).
use crate::PipelineError;
use glam::{DMat3, DQuat, DVec3, Mat3, Quat, Vec3};
use simucap_body::{NUM_JOINTS, NUM_SENSORS};
use std::path::Path;

/// Length of the normalised input `x`.
pub const INPUT_DIM: usize = NUM_SENSORS * (3 + 9);
/// TransPose's acceleration divisor (what `layout.py` uses; the manifest's value wins).
pub const DEFAULT_ACC_SCALE: f64 = 30.0;
/// The reduced joints the pose networks predict (TransPose/PIP), in output order.
pub const REDUCED_JOINTS: [usize; 15] = [1, 2, 3, 4, 5, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19];
/// Length of the pose vector (15 × 6D).
pub const POSE_DIM: usize = REDUCED_JOINTS.len() * 6;
/// Length of the VRN's velocity-site vector (the init nets' `init_vel`).
pub const VEL_DIM: usize = NUM_SENSORS * 3;
/// Length of the VEN's joint-velocity vector.
pub const JVEL_DIM: usize = NUM_JOINTS * 3;
/// Features per TSN frame: physics root velocity (3) + six accelerations / acc_scale (18).
pub const TSN_FEATURES: usize = 3 + 3 * NUM_SENSORS;
/// Sensor order the runtime uses (`simucap_body::Sensor`), as the manifest names it.
pub const SENSOR_ORDER: [&str; NUM_SENSORS] = [
    "pelvis",
    "left_lower_leg",
    "right_lower_leg",
    "head",
    "left_forearm",
    "right_forearm",
];

/// The layout constants of one model folder, checked against what this runtime implements.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelLayout {
    /// Acceleration divisor, m/s² per network unit.
    pub acc_scale: f64,
    /// Frame rate the nets were trained at, Hz.
    pub fps: f64,
}

impl ModelLayout {
    /// Reads and checks `layout` (the manifest's `layout` section) and `fps`.
    pub fn from_manifest(
        path: &Path,
        layout: &serde_json::Value,
        fps: Option<f64>,
    ) -> Result<ModelLayout, PipelineError> {
        let bad = |message: String| PipelineError::Layout {
            path: path.to_path_buf(),
            message,
        };
        if layout.is_null() {
            return Err(bad(
                "it has no `layout` section (the input normalisation is not stated)".into(),
            ));
        }
        let order: Option<Vec<&str>> = layout["sensor_order"]
            .as_array()
            .map(|a| a.iter().filter_map(|v| v.as_str()).collect());
        if order.as_deref() != Some(&SENSOR_ORDER[..]) {
            return Err(bad(format!(
                "layout.sensor_order is {:?}, expected {SENSOR_ORDER:?}",
                layout["sensor_order"]
            )));
        }
        if layout["quaternion_order"].as_str() != Some("xyzw") {
            return Err(bad(format!(
                "layout.quaternion_order is {}, expected \"xyzw\"",
                layout["quaternion_order"]
            )));
        }
        let input = &layout["input"];
        if input["dim"].as_u64() != Some(INPUT_DIM as u64) {
            return Err(bad(format!(
                "layout.input.dim is {}, expected {INPUT_DIM}",
                input["dim"]
            )));
        }
        let acc_scale = input["acc_scale"].as_f64().unwrap_or(f64::NAN);
        if !(acc_scale.is_finite() && acc_scale > 0.0) {
            return Err(bad(format!(
                "layout.input.acc_scale is {}, expected a positive number (training uses {DEFAULT_ACC_SCALE})",
                input["acc_scale"]
            )));
        }
        let joints: Option<Vec<u64>> = layout["pose"]["joints"]
            .as_array()
            .map(|a| a.iter().filter_map(|v| v.as_u64()).collect());
        let want: Vec<u64> = REDUCED_JOINTS.iter().map(|&j| j as u64).collect();
        if joints.as_deref() != Some(&want[..]) {
            return Err(bad(format!(
                "layout.pose.joints is {}, expected {want:?}",
                layout["pose"]["joints"]
            )));
        }
        let fps = fps.unwrap_or(60.0);
        if !(fps.is_finite() && fps > 0.0) {
            return Err(bad(format!("fps is {fps}, expected a positive rate")));
        }
        Ok(ModelLayout { acc_scale, fps })
    }
}

/// Rotation matrix of a quaternion (normalised first), in f64.
fn dmat(q: Quat) -> DMat3 {
    let d = DQuat::from_xyzw(q.x as f64, q.y as f64, q.z as f64, q.w as f64);
    let n = d.length().max(1e-12);
    DMat3::from_quat(DQuat::from_xyzw(d.x / n, d.y / n, d.z / n, d.w / n))
}

/// THE input normalisation (module docs): segment orientations and global free accelerations in
/// [`simucap_body::Sensor`] order ⇒ `x` (72 values). No allocation.
pub fn normalise_imu(
    bone: &[Quat; NUM_SENSORS],
    acc: &[Vec3; NUM_SENSORS],
    acc_scale: f64,
    x: &mut [f32; INPUT_DIM],
) {
    let r: [DMat3; NUM_SENSORS] = std::array::from_fn(|i| dmat(bone[i]));
    let rt = r[0].transpose();
    let a: [DVec3; NUM_SENSORS] = std::array::from_fn(|i| acc[i].as_dvec3());
    for i in 0..NUM_SENSORS {
        let rel = if i == 0 { a[0] } else { a[i] - a[0] };
        let v = rt * rel / acc_scale;
        x[3 * i] = v.x as f32;
        x[3 * i + 1] = v.y as f32;
        x[3 * i + 2] = v.z as f32;
        let m = if i == 0 { r[0] } else { rt * r[i] };
        let base = 3 * NUM_SENSORS + 9 * i;
        for row in 0..3 {
            for col in 0..3 {
                // glam is column-major: col(c)[r] = M[r][c].
                x[base + 3 * row + col] = m.col(col)[row] as f32;
            }
        }
    }
}

/// Root-relative 6D of the reduced joints from global joint rotations (layout.pose_r6d): the
/// init nets' `init_pose` and the pose outputs' representation.
pub fn pose_r6d(global: &[Quat; NUM_JOINTS], out: &mut [f32; POSE_DIM]) {
    let rt = dmat(global[0]).transpose();
    for (k, &j) in REDUCED_JOINTS.iter().enumerate() {
        let m = rt * dmat(global[j]);
        let c0 = m.col(0);
        let c1 = m.col(1);
        let o = &mut out[6 * k..6 * k + 6];
        o[0] = c0.x as f32;
        o[1] = c0.y as f32;
        o[2] = c0.z as f32;
        o[3] = c1.x as f32;
        o[4] = c1.y as f32;
        o[5] = c1.z as f32;
    }
}

/// 6D ⇒ rotation by Gram–Schmidt (module docs). `None` when the vectors are degenerate or not
/// finite (the caller holds the previous value).
pub fn r6d_to_quat(r6: &[f32]) -> Option<Quat> {
    if r6.len() < 6 || r6[..6].iter().any(|v| !v.is_finite()) {
        return None;
    }
    let a1 = DVec3::new(r6[0] as f64, r6[1] as f64, r6[2] as f64);
    let a2 = DVec3::new(r6[3] as f64, r6[4] as f64, r6[5] as f64);
    let n1 = a1.length();
    if n1 < 1e-9 {
        return None;
    }
    let b1 = a1 / n1;
    let b2 = a2 - b1.dot(a2) * b1;
    let n2 = b2.length();
    if n2 < 1e-9 {
        return None;
    }
    let b2 = b2 / n2;
    let b3 = b1.cross(b2);
    let q = DQuat::from_mat3(&DMat3::from_cols(b1, b2, b3)).normalize();
    let q = Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32);
    q.is_finite().then_some(q)
}

/// Row-major 3 × 3 of `x`'s rotation block for sensor `i` as a matrix (tests, diagnostics).
pub fn x_rotation(x: &[f32; INPUT_DIM], i: usize) -> Mat3 {
    let b = 3 * NUM_SENSORS + 9 * i;
    Mat3::from_cols(
        Vec3::new(x[b], x[b + 3], x[b + 6]),
        Vec3::new(x[b + 1], x[b + 4], x[b + 7]),
        Vec3::new(x[b + 2], x[b + 5], x[b + 8]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_pose_normalises_to_identities_and_scaled_accelerations() {
        let bone = [Quat::IDENTITY; NUM_SENSORS];
        let mut acc = [Vec3::ZERO; NUM_SENSORS];
        acc[0] = Vec3::new(3.0, 0.0, 0.0);
        acc[2] = Vec3::new(3.0, 6.0, 0.0);
        let mut x = [0.0; INPUT_DIM];
        normalise_imu(&bone, &acc, 30.0, &mut x);
        assert_eq!(&x[0..3], &[0.1, 0.0, 0.0]);
        // a_2' = (a_2 - a_0) / 30
        assert_eq!(&x[6..9], &[0.0, 0.2, 0.0]);
        // a_1' = (0 - a_0) / 30
        assert_eq!(&x[3..6], &[-0.1, 0.0, 0.0]);
        for i in 0..NUM_SENSORS {
            assert!(x_rotation(&x, i).abs_diff_eq(Mat3::IDENTITY, 1e-7));
        }
    }

    #[test]
    fn rotated_root_expresses_everything_in_its_frame() {
        let yaw = Quat::from_rotation_y(0.7);
        let mut bone = [yaw; NUM_SENSORS];
        bone[4] = yaw * Quat::from_rotation_z(0.3);
        let mut acc = [Vec3::ZERO; NUM_SENSORS];
        acc[0] = yaw * Vec3::new(0.0, 0.0, 30.0);
        let mut x = [0.0; INPUT_DIM];
        normalise_imu(&bone, &acc, 30.0, &mut x);
        assert!(Vec3::from_slice(&x[0..3]).abs_diff_eq(Vec3::Z, 1e-6));
        // R_0' is the root's own global rotation, R_4' the relative one.
        assert!(x_rotation(&x, 0).abs_diff_eq(Mat3::from_quat(yaw), 1e-6));
        assert!(x_rotation(&x, 4).abs_diff_eq(Mat3::from_rotation_z(0.3), 1e-6));
    }

    #[test]
    fn six_d_round_trip() {
        let mut g = [Quat::IDENTITY; NUM_JOINTS];
        for (j, q) in g.iter_mut().enumerate() {
            *q = Quat::from_euler(glam::EulerRot::YXZ, 0.1 * j as f32, -0.05 * j as f32, 0.3);
        }
        let mut r6 = [0.0; POSE_DIM];
        pose_r6d(&g, &mut r6);
        for (k, &j) in REDUCED_JOINTS.iter().enumerate() {
            let rel = r6d_to_quat(&r6[6 * k..6 * k + 6]).expect("valid 6D");
            let want = g[0].inverse() * g[j];
            assert!(rel.dot(want).abs() > 1.0 - 1e-6, "joint {j}");
        }
        assert!(r6d_to_quat(&[0.0; 6]).is_none());
        assert!(r6d_to_quat(&[1.0, 0.0, 0.0, 2.0, 0.0, 0.0]).is_none());
        assert!(r6d_to_quat(&[f32::NAN, 0.0, 0.0, 0.0, 1.0, 0.0]).is_none());
    }
}
