//! One full physics step (dynamics + condensation + Clarabel QP + integration) on the real walking
//! clip (CMU 131_01 retargeted, 60 Hz), or, when `../shared/data` is absent, on a synthetic
//! in-place motion (knee bends and arm swings, both feet down).
//!
//! `cargo bench -p simucap-physics --bench physics` (set `CARGO_TARGET_DIR`). Besides criterion's
//! estimate it prints the median and p99 of the step's own diagnostic timers over a few passes of
//! the clip, split into QP and the rest.
use criterion::{criterion_group, criterion_main, Criterion};
use glam::{Quat, Vec3};
use simucap_body::{Body, Joint, Pose};
use simucap_dynamics::{compute_all_terms, Data, Model};
use simucap_physics::reference::{frames_from_poses, ContactLabels};
use simucap_physics::{KinematicFrame, PhysicsConfig, PhysicsOptimiser, QpSolver};
use std::hint::black_box;
use std::time::{Duration, Instant};

fn synthetic(body: &Body, n: usize) -> Vec<Pose> {
    (0..n)
        .map(|k| {
            let t = k as f32 / 60.0;
            let s = (t * std::f32::consts::TAU * 0.5).sin();
            let mut p = Pose::rest(body.offsets[0] - Vec3::new(0.0, 0.03 * (1.0 - s.abs()), 0.0));
            p.local[Joint::LShoulder.index()] = Quat::from_rotation_z(-1.2 + 0.3 * s);
            p.local[Joint::RShoulder.index()] = Quat::from_rotation_z(1.2 - 0.3 * s);
            p.local[Joint::LElbow.index()] = Quat::from_rotation_y(0.5 * s);
            p
        })
        .collect()
}

fn load(body: &Body) -> (String, Vec<Pose>, f32) {
    let path = simucap_motion::default_data_dir().join("motion/cmu_subject131_bvh/131_01.bvh");
    if let Ok(src) = simucap_motion::import(&path) {
        if let Ok(clip) = simucap_motion::retarget(&src, body, 60.0) {
            return ("CMU 131_01 walk".into(), clip.poses, clip.fps);
        }
    }
    println!(
        "note: {} not available, benchmarking a synthetic in-place motion",
        path.display()
    );
    ("synthetic".into(), synthetic(body, 600), 60.0)
}

/// Diagnostic timers and the criterion measurement of one step with `solver` tried first.
fn bench_solver(
    c: &mut Criterion,
    name: &str,
    poses: &[Pose],
    frames: &[KinematicFrame],
    floor: f32,
    solver: QpSolver,
) {
    let body = Body::default();
    let cfg = PhysicsConfig {
        floor_height: f64::from(floor),
        qp_solver: solver,
        ..PhysicsConfig::default()
    };
    let mut opt = PhysicsOptimiser::new(&body, cfg).expect("optimiser");
    let restart = |opt: &mut PhysicsOptimiser| opt.reset(&poses[0], frames[1].joint_velocity[0]);
    restart(&mut opt);

    // Diagnostic timers over three passes of the clip.
    let mut step_us = Vec::new();
    let mut qp_us = Vec::new();
    let mut prep_us = Vec::new();
    let mut iters = Vec::new();
    for _ in 0..3 {
        restart(&mut opt);
        for f in &frames[1..] {
            let out = opt.step(f);
            step_us.push(out.step_time.as_secs_f64() * 1e6);
            qp_us.push(out.qp_time.as_secs_f64() * 1e6);
            prep_us.push(out.prepare_time.as_secs_f64() * 1e6);
            iters.push(out.qp_iterations as f64);
        }
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[(v.len() * 99) / 100])
    };
    let (sm, s99) = stats(&mut step_us);
    let (qm, q99) = stats(&mut qp_us);
    let (im, i99) = stats(&mut iters);
    let (pm, p99) = stats(&mut prep_us);
    println!(
        "physics step [{solver:?}] on {name} ({} frames x 3): step median {sm:.1} us, p99 {s99:.1} us; QP median {qm:.1} us, \
         p99 {q99:.1} us; dynamics + PD + condensation median {pm:.1} us, p99 {p99:.1} us; QP iterations median {im}, p99 {i99}; health {:?}",
        frames.len() - 1,
        opt.health()
    );

    if std::env::var_os("PHYSICS_BENCH_QUICK").is_some() {
        return;
    }
    c.bench_function(&format!("physics step [{solver:?}] ({name})"), |b| {
        let mut k = 1;
        restart(&mut opt);
        b.iter_custom(|n| {
            let mut total = Duration::ZERO;
            for _ in 0..n {
                if k == frames.len() {
                    restart(&mut opt);
                    k = 1;
                }
                let t = Instant::now();
                black_box(opt.step(&frames[k]));
                total += t.elapsed();
                k += 1;
            }
            total
        })
    });
}

fn bench(c: &mut Criterion) {
    let body = Body::default();
    let (name, poses, fps) = load(&body);
    let floor = simucap_physics::reference::estimate_floor(&body, &poses);
    let frames: Vec<KinematicFrame> =
        frames_from_poses(&body, &poses, fps, floor, ContactLabels::default());
    for solver in [QpSolver::Dense, QpSolver::Clarabel] {
        bench_solver(c, &name, &poses, &frames, floor, solver);
    }

    // The dynamics terms alone (CRBA + RNEA + kinematics), for the split.
    let model = Model::from_body(&body);
    let mut data = Data::new(&model);
    let q = model.q_from_pose(&poses[poses.len() / 2]);
    let v = [0.1; 75];
    c.bench_function("dynamics terms (crba + nle + fk_v)", |b| {
        b.iter(|| compute_all_terms(&model, &mut data, black_box(&q), black_box(&v)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);
