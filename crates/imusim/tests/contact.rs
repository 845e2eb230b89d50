//! Foot-contact labels on walking-like motion.
#![allow(clippy::unwrap_used)] // tests may unwrap (developers' guide)
use glam::{Quat, Vec3};
use simucap_body::{Body, Pose};
use simucap_imusim::contact::contacts_from_positions;
use simucap_imusim::{contact_labels, contact_labels_with, ContactConfig, Floor};

const FPS: f32 = 60.0;

/// Feet of a walker at 1.2 m/s, stride period 1.0 s: each foot is planted for 60 % of its cycle
/// and swings (forward at ~3 m/s, up to 0.12 m high) for 40 %; the feet are half a cycle apart.
/// Returns (feet, true stance per foot).
fn walker(frames: usize) -> (Vec<[Vec3; 2]>, Vec<[bool; 2]>) {
    let step = 1.2; // m per cycle
    let foot = |phase: f32, side: f32| -> (Vec3, bool) {
        let cycle = phase.floor();
        let u = phase - cycle;
        let (z, y, stance) = if u < 0.6 {
            (cycle * step, 0.03, true)
        } else {
            let s = (u - 0.6) / 0.4; // 0..1 through swing
            let ease = 0.5 - 0.5 * (std::f32::consts::PI * s).cos();
            (
                cycle * step + step * ease,
                0.03 + 0.12 * (std::f32::consts::PI * s).sin(),
                false,
            )
        };
        (Vec3::new(side * 0.1, y, z), stance)
    };
    (0..frames)
        .map(|k| {
            let t = k as f32 / FPS;
            let (l, ls) = foot(t, 1.0);
            let (r, rs) = foot(t + 0.5, -1.0);
            ([l, r], [ls, rs])
        })
        .unzip()
}

#[test]
fn walking_stance_is_labelled() {
    let (feet, truth) = walker(600);
    let c = contacts_from_positions(&feet, FPS, &ContactConfig::default(), 1);
    let mut agree = 0;
    for (a, b) in c.iter().zip(&truth) {
        for s in 0..2 {
            agree += (a[s] == b[s]) as usize;
        }
    }
    // Disagreement only at the swing's first/last frames, where the foot is still slow.
    let frac = agree as f32 / (2.0 * 600.0);
    assert!(frac > 0.93, "{frac}");
    // Every stance frame away from the transitions is in contact; mid-swing never is.
    for (k, (a, b)) in c.iter().zip(&truth).enumerate() {
        let u = (k as f32 / FPS).fract();
        if (0.05..0.55).contains(&u) {
            assert!(a[0] && b[0], "frame {k}");
        }
        if (0.7..0.9).contains(&u) {
            assert!(!a[0] && !b[0], "frame {k}");
        }
    }
    // At least one foot is down at all times in walking: no double flight.
    assert!(c.iter().all(|f| f[0] || f[1]));
}

#[test]
fn height_window_rejects_a_slow_raised_foot() {
    // Left foot held still 0.3 m up (a leg raise), right foot planted.
    let feet: Vec<[Vec3; 2]> = (0..120)
        .map(|_| [Vec3::new(0.1, 0.33, 0.2), Vec3::new(-0.1, 0.03, 0.0)])
        .collect();
    let c = contacts_from_positions(&feet, FPS, &ContactConfig::default(), 1);
    assert!(c.iter().all(|f| !f[0] && f[1]));
    // Velocity-only (TransPose) would label it as contact.
    let vel_only = ContactConfig {
        height_max: f32::INFINITY,
        ..ContactConfig::default()
    };
    let c = contacts_from_positions(&feet, FPS, &vel_only, 1);
    assert!(c.iter().all(|f| f[0] && f[1]));
}

#[test]
fn threshold_is_a_speed_not_per_frame() {
    // 0.4 m/s is below 0.48 m/s at any frame rate.
    for fps in [30.0f32, 60.0, 120.0] {
        let feet: Vec<[Vec3; 2]> = (0..60)
            .map(|k| {
                [
                    Vec3::new(0.0, 0.03, 0.4 * k as f32 / fps),
                    Vec3::new(0.0, 0.03, 0.6 * k as f32 / fps),
                ]
            })
            .collect();
        let c = contacts_from_positions(
            &feet,
            fps,
            &ContactConfig {
                floor: Floor::Fixed(0.03),
                ..Default::default()
            },
            1,
        );
        assert!(c.iter().all(|f| f[0] && !f[1]), "fps {fps}");
    }
}

#[test]
fn body_poses_standing_sliding_jumping() {
    let body = Body::default();
    // Standing still: both feet down.
    let stand = vec![Pose::rest(body.offsets[0]); 30];
    assert!(contact_labels(&body, &stand, FPS)
        .iter()
        .all(|c| c[0] && c[1]));
    // Whole body gliding at 2 m/s: too fast, no contact.
    let glide: Vec<Pose> = (0..30)
        .map(|k| Pose::rest(body.offsets[0] + Vec3::Z * 2.0 * k as f32 / FPS))
        .collect();
    assert!(contact_labels(&body, &glide, FPS)
        .iter()
        .all(|c| !c[0] && !c[1]));
    // Standing, then hovering 0.4 m up (apex of a jump, slow): no contact up there.
    let mut seq = stand.clone();
    seq.extend((0..30).map(|_| Pose::rest(body.offsets[0] + Vec3::Y * 0.4)));
    let c = contact_labels(&body, &seq, FPS);
    assert!(c[..30].iter().all(|c| c[0] && c[1]));
    assert!(c[31..].iter().all(|c| !c[0] && !c[1]));
    // Lifting the left leg (hip flexion 90°): left foot up, right foot down.
    let mut lift = Pose::rest(body.offsets[0]);
    lift.local[simucap_body::Joint::LHip.index()] = Quat::from_rotation_x(-1.5);
    let c = contact_labels_with(
        &body,
        &[lift; 20],
        FPS,
        &ContactConfig {
            floor: Floor::Fixed(forward_foot_height(&body)),
            ..Default::default()
        },
    );
    assert!(c.iter().all(|c| !c[0] && c[1]));
}

fn forward_foot_height(body: &Body) -> f32 {
    let g = simucap_body::forward_kinematics(body, &Pose::rest(body.offsets[0]));
    g.positions[simucap_body::Joint::RFoot.index()].y
}

#[test]
fn empty_and_single_frame() {
    assert!(contacts_from_positions(&[], FPS, &ContactConfig::default(), 1).is_empty());
    let one = contacts_from_positions(
        &[[Vec3::ZERO, Vec3::ZERO]],
        FPS,
        &ContactConfig::default(),
        1,
    );
    assert_eq!(one, vec![[true, true]]);
}
