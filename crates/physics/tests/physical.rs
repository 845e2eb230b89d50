//! Physical tests of the optimiser on synthetic inputs (fast: a few seconds in CI).
#![allow(clippy::unwrap_used)] // tests may unwrap
use glam::{Quat, Vec3};
use simucap_body::{Body, Pose, NUM_JOINTS};
use simucap_dynamics::{center_of_mass, forward_kinematics, Data, Model};
use simucap_physics::{KinematicFrame, PhysicsConfig, PhysicsOptimiser, StepStatus};

fn total_force(out: &simucap_physics::StepOutput) -> Vec3 {
    out.contacts.iter().map(|c| c.force).sum()
}

/// Standing still on both feet for 10 s: the root drifts less than 1 mm and the floor carries the
/// body weight.
#[test]
fn standing_pose_stays_put() {
    let body = Body::default();
    let mut cfg = PhysicsConfig::default();
    if let Ok(t) = std::env::var("TORQUE_W") {
        cfg.weights.torque = t.parse().unwrap();
    }
    if let Ok(t) = std::env::var("FH_W") {
        cfg.weights.force_height = t.parse().unwrap();
    }
    if let Ok(t) = std::env::var("F_W") {
        cfg.weights.force = t.parse().unwrap();
    }
    let mut opt = PhysicsOptimiser::new(&body, cfg).unwrap();
    let rest = Pose::rest(body.offsets[0]);
    let frame = KinematicFrame::still(&rest);
    let start = opt.output().pose.root;
    let weight = opt.model().total_mass * 9.81;
    let mut max_drift = 0.0f32;
    let mut max_grf_err = 0.0f64;
    let mut max_cone = 0.0f32;
    let mut max_rot_err = 0.0f32;
    for k in 0..600 {
        let out = *opt.step(&frame);
        assert_eq!(
            out.status,
            StepStatus::Solved,
            "frame {k}: {:?}",
            opt.health()
        );
        max_drift = max_drift.max((out.pose.root - start).length());
        let f = total_force(&out);
        if k >= 30 {
            max_grf_err = max_grf_err.max((f64::from(f.y) - weight).abs() / weight);
        }
        for c in &out.contacts {
            let t = (c.force.x * c.force.x + c.force.z * c.force.z).sqrt();
            max_cone = max_cone.max(t - 0.6 * c.force.y);
        }
        for (a, b) in out.pose.local.iter().zip(rest.local.iter()) {
            max_rot_err = max_rot_err.max(a.angle_between(*b));
        }
    }
    let f = total_force(opt.output());
    println!(
        "standing 10 s: root drift {:.4} mm, vertical GRF {:.2} N (m g = {:.2} N, max rel. error after 0.5 s {:.2e}), \
         max joint rotation error {:.3} deg, max cone violation {:.2e} N, health {:?}",
        max_drift * 1000.0,
        f.y,
        weight,
        max_grf_err,
        max_rot_err.to_degrees(),
        max_cone,
        opt.health()
    );
    assert!(max_drift < 1e-3, "drift {max_drift} m");
    assert!(max_grf_err < 0.01, "vertical GRF off by {max_grf_err}");
    assert!(f.x.abs() < 1.0 && f.z.abs() < 1.0, "horizontal GRF {f}");
    assert!(max_cone < 1e-3, "friction cone violated by {max_cone} N");
    assert_eq!(opt.health().qp_failures, 0);
}

/// Without contact the body falls with g: its centre of mass exactly (the root rows of the equation
/// of motion are unactuated: nothing holds the body up), and its root too when the predicted joint
/// velocities are those of a falling body.
#[test]
fn without_contact_the_root_falls_at_g() {
    let body = Body::default();
    let cfg = PhysicsConfig::default();
    let model = Model::from_body(&body);
    let mut data = Data::new(&model);
    let com = |data: &mut Data, q: &[f64; 99]| {
        forward_kinematics(&model, data, q);
        center_of_mass(&model, data)
    };
    let g = 9.81;
    for consistent in [false, true] {
        let mut opt = PhysicsOptimiser::new(&body, cfg).unwrap();
        let pose = Pose::rest(body.offsets[0] + Vec3::new(0.0, 5.0, 0.0));
        opt.reset(&pose, Vec3::ZERO);
        let c0 = com(&mut data, opt.q());
        let mut frame = KinematicFrame::still(&pose);
        frame.contact = [0.0, 0.0];
        let n = 30;
        for k in 0..n {
            if consistent {
                // The velocity network's prediction for a falling body (velocity after this step).
                frame.joint_velocity =
                    [Vec3::new(0.0, -(g * cfg.dt * (k + 1) as f64) as f32, 0.0); NUM_JOINTS];
            }
            let out = *opt.step(&frame);
            assert_eq!(out.status, StepStatus::Solved);
            assert!(out
                .contacts
                .iter()
                .all(|c| !c.active && c.force == Vec3::ZERO));
        }
        let out = opt.output();
        let t = n as f64 * cfg.dt;
        // Semi-implicit Euler: v_n = −g n dt, y_n = y_0 − g dt² n (n + 1) / 2.
        let drop_expect = -g * cfg.dt * cfg.dt * (n * (n + 1)) as f64 / 2.0;
        let c1 = com(&mut data, opt.q());
        let com_drop = c1 - c0;
        let vy = f64::from(out.root_velocity.y);
        let dy = f64::from(out.pose.root.y - pose.root.y);
        println!(
            "free fall {t:.3} s (reference velocities {}): CoM drop {:.5} m (expected {drop_expect:.5}), CoM horizontal {:.2e} m; \
             root vy {vy:.4} m/s (expected {:.4}), root drop {dy:.4} m",
            if consistent { "falling" } else { "zero" },
            com_drop.y,
            (com_drop.x.powi(2) + com_drop.z.powi(2)).sqrt(),
            -g * t
        );
        // The CoM obeys m c̈ = m g exactly up to the manifold integration (second order in dt).
        assert!(
            (com_drop.y - drop_expect).abs() < 1e-3 * drop_expect.abs(),
            "CoM drop {}",
            com_drop.y
        );
        assert!(com_drop.x.abs() < 1e-6 && com_drop.z.abs() < 1e-4);
        if consistent {
            assert!((vy + g * t).abs() < 0.005 * g * t, "vy {vy}");
            assert!(
                (dy - drop_expect).abs() < 0.005 * drop_expect.abs(),
                "dy {dy}"
            );
        }
    }
}

fn finite_output(out: &simucap_physics::StepOutput) -> bool {
    out.pose.root.is_finite()
        && out
            .pose
            .local
            .iter()
            .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-3)
        && out.root_velocity.is_finite()
        && out
            .contacts
            .iter()
            .all(|c| c.force.is_finite() && c.position.is_finite())
        && out.eom_residual.is_finite()
}

/// NaN inputs are replaced and counted; the output never contains NaN.
#[test]
fn nan_inputs_never_reach_the_output() {
    let body = Body::default();
    let mut opt = PhysicsOptimiser::new(&body, PhysicsConfig::default()).unwrap();
    let rest = Pose::rest(body.offsets[0]);
    let good = KinematicFrame::still(&rest);
    let mut bad = good;
    bad.local[3] = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
    bad.local[0] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    bad.joint_velocity[5] = Vec3::new(f32::INFINITY, 0.0, 0.0);
    bad.contact = [f32::NAN, 1.0];
    let mut all_nan = good;
    all_nan.local = [Quat::from_xyzw(f32::NAN, f32::NAN, f32::NAN, f32::NAN); NUM_JOINTS];
    all_nan.joint_velocity = [Vec3::splat(f32::NAN); NUM_JOINTS];
    all_nan.contact = [f32::NAN; 2];
    for k in 0..120 {
        let f = match k % 3 {
            0 => &good,
            1 => &bad,
            _ => &all_nan,
        };
        let out = opt.step(f);
        assert!(finite_output(out), "frame {k}: {out:?}");
    }
    let h = *opt.health();
    println!("NaN inputs: {h:?}");
    assert!(h.bad_inputs >= 40 * (2 + 1 + 1) + 40 * (2 * NUM_JOINTS as u64 + 2));
}

/// Absurd targets (random rotations every frame, joint velocities of 10⁶ m/s, probabilities out of
/// range) and an absurd state: the optimiser stays finite, and resets when the state is unhealthy.
#[test]
fn absurd_targets_stay_finite() {
    let body = Body::default();
    let mut opt = PhysicsOptimiser::new(&body, PhysicsConfig::default()).unwrap();
    let mut s: u64 = 12345;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) as f32 * 2.0 - 1.0
    };
    for k in 0..120 {
        let mut f = KinematicFrame::still(&Pose::rest(Vec3::ZERO));
        for j in 0..NUM_JOINTS {
            f.local[j] = Quat::from_xyzw(rnd(), rnd(), rnd(), rnd());
            f.joint_velocity[j] = Vec3::new(rnd(), rnd(), rnd()) * 1e6;
        }
        f.contact = [rnd() * 5.0, rnd() * 5.0];
        let out = opt.step(&f);
        assert!(finite_output(out), "frame {k}: {out:?}");
    }
    // An absurd state (root at 1e9 m, huge velocities) is reset.
    let mut pose = Pose::rest(Vec3::new(0.0, 1.0e9, 0.0));
    pose.local[4] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    opt.reset(&pose, Vec3::splat(1e9));
    for _ in 0..10 {
        let out = opt.step(&KinematicFrame::still(&Pose::rest(Vec3::ZERO)));
        assert!(finite_output(out));
    }
    let h = *opt.health();
    println!("absurd targets: {h:?}");
    assert!(h.clamped_inputs > 0);
    assert!(h.state_resets > 0, "the absurd state was not reset");
}
