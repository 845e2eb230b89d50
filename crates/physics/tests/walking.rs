//! The real walking clip (CMU subject 131, start-walk-stop) tracked through the optimiser, with the
//! clip's own rotations and FK joint velocities as the "network" inputs and contact labels from foot
//! height and speed. Skips (with a message) when `../shared/data` is absent.
#![allow(clippy::unwrap_used)] // tests may unwrap
use glam::Vec3;
use simucap_body::{forward_kinematics, Body};
use simucap_physics::reference::{
    contact_positions, estimate_floor, frames_from_poses, ContactLabels,
};
use simucap_physics::{PhysicsConfig, PhysicsOptimiser, StepStatus};

const CLIP: &str = "motion/cmu_subject131_bvh/131_01.bvh";

#[test]
fn walking_clip_is_tracked_physically() {
    let path = simucap_motion::default_data_dir().join(CLIP);
    if !path.exists() {
        println!(
            "SKIP walking_clip_is_tracked_physically: {} not found (set SIMUCAP_DATA)",
            path.display()
        );
        return;
    }
    let body = Body::default();
    let src = simucap_motion::import(&path).unwrap();
    let clip = simucap_motion::retarget(&src, &body, 60.0).unwrap();
    let poses = &clip.poses;
    let cfg = PhysicsConfig::default();
    // Floor: the median lowest foot point (the clip's stance height).
    let floor = estimate_floor(&body, poses);
    let frames = frames_from_poses(&body, poses, clip.fps, floor, ContactLabels::default());
    let mut opt = PhysicsOptimiser::new(
        &body,
        PhysicsConfig {
            floor_height: f64::from(floor),
            ..cfg
        },
    )
    .unwrap();
    opt.reset(
        &poses[0],
        frames
            .get(1)
            .map(|f| f.joint_velocity[0])
            .unwrap_or(Vec3::ZERO),
    );

    let n = poses.len();
    let mut max_pen = 0.0f32;
    let mut max_cone = 0.0f32;
    let mut err_global = 0.0f64;
    let mut err_aligned = 0.0f64;
    let mut counted = 0usize;
    // Sliding: per point, the horizontal distance travelled since the point last touched down, while
    // its foot is labelled in contact and the point is within 1 cm of the floor.
    let mut anchor: [Option<Vec3>; 8] = [None; 8];
    let mut max_slide = 0.0f32;
    let mut slide_frames = 0usize;
    let mut statuses = [0usize; 3];
    let (mut res_f, mut res_m, mut grf) = (0.0f64, 0.0f64, 0.0f64);
    let mut qp_us = Vec::with_capacity(n);
    let mut step_us = Vec::with_capacity(n);
    for k in 1..n {
        let out = *opt.step(&frames[k]);
        statuses[out.status as usize] += 1;
        res_f += f64::from(out.residual_force.length());
        res_m += f64::from(out.residual_moment.length());
        grf += f64::from(out.contacts.iter().map(|c| c.force.y).sum::<f32>());
        qp_us.push(out.qp_time.as_secs_f64() * 1e6);
        step_us.push(out.step_time.as_secs_f64() * 1e6);
        let sim = contact_positions(&body, &out.pose, cfg.foot_half_width);
        for (i, p) in sim.iter().enumerate() {
            max_pen = max_pen.max(floor - p.y);
            let foot = i / 4;
            if frames[k].contact[foot] > 0.5 && p.y - floor < 0.01 {
                let a = *anchor[i].get_or_insert(*p);
                let d = Vec3::new(p.x - a.x, 0.0, p.z - a.z).length();
                max_slide = max_slide.max(d);
                slide_frames += 1;
            } else {
                anchor[i] = None;
            }
        }
        for c in &out.contacts {
            let t = (c.force.x * c.force.x + c.force.z * c.force.z).sqrt();
            max_cone = max_cone.max(t - cfg.mu as f32 * c.force.y);
            assert!(c.force.y >= -1e-3, "pulling force {:?}", c.force);
        }
        let gs = forward_kinematics(&body, &out.pose);
        let gr = forward_kinematics(&body, &poses[k]);
        for j in 0..24 {
            err_global += f64::from((gs.positions[j] - gr.positions[j]).length());
            err_aligned += f64::from(
                ((gs.positions[j] - gs.positions[0]) - (gr.positions[j] - gr.positions[0]))
                    .length(),
            );
        }
        counted += 24;
    }
    let end_drift = (opt.output().pose.root - poses[n - 1].root).length();
    let travel = (poses[n - 1].root - poses[0].root).length();
    qp_us.sort_by(f64::total_cmp);
    step_us.sort_by(f64::total_cmp);
    let med = |v: &[f64]| v[v.len() / 2];
    let h = *opt.health();
    println!(
        "walking {} ({} frames at {} Hz, {:.2} m travelled): max penetration {:.2} mm, max sliding in contact {:.2} mm \
         ({} point-frames), max friction-cone excess {:.2e} N, mean joint position error {:.2} cm global / {:.2} cm \
         root-aligned, root off the reference at the end {:.1} cm; status solved/relaxed/kinematic {:?}; \
         mean residual root force {:.1} N and moment {:.1} N m (mean vertical GRF {:.0} N, m g = {:.0} N); \
         step median {:.0} us, QP median {:.0} us (test profile); health {:?}",
        CLIP,
        n,
        clip.fps,
        travel,
        max_pen * 1000.0,
        max_slide * 1000.0,
        slide_frames,
        max_cone,
        100.0 * err_global / counted as f64,
        100.0 * err_aligned / counted as f64,
        100.0 * end_drift,
        statuses,
        res_f / (n - 1) as f64,
        res_m / (n - 1) as f64,
        grf / (n - 1) as f64,
        opt.model().total_mass * 9.81,
        med(&step_us),
        med(&qp_us),
        h
    );
    assert_eq!(
        statuses[StepStatus::Kinematic as usize],
        0,
        "kinematic fallbacks"
    );
    assert!(max_pen < 0.01, "penetration {max_pen} m");
    assert!(max_slide < 0.02, "sliding {max_slide} m");
    assert!(max_cone < 1e-2, "friction cone exceeded by {max_cone} N");
    assert!(
        100.0 * err_aligned / (counted as f64) < 5.0,
        "pose drifted from the reference"
    );
}
