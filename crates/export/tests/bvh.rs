//! BVH round trip through our own importer: the generic BVH reader (`simucap_motion::bvh::parse`)
//! for exact rotations, and the user's path (`simucap_motion::import` + `retarget`, which recognises
//! our own skeleton as `SkeletonKind::Simucap24`).
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use common::*;
use simucap_body::{forward_kinematics, Joint, Pose, Quat, Vec3, NUM_JOINTS, PARENTS};
use simucap_export::{channel_order, to_bvh, write_bvh, ExportError, Take};
use std::path::Path;

fn angle_deg(a: Quat, b: Quat) -> f64 {
    let (a, b) = (a.as_dquat().normalize(), b.as_dquat().normalize());
    let d = a.dot(b).abs().min(1.0);
    (2.0 * d.acos()).to_degrees()
}

/// Parse with the motion crate and map our joints by name.
fn reimport(text: &str) -> (simucap_motion::SourceClip, [usize; NUM_JOINTS]) {
    let clip = simucap_motion::bvh::parse(Path::new("export.bvh"), text).unwrap();
    let mut map = [0; NUM_JOINTS];
    for j in Joint::ALL {
        map[j.index()] = clip.skeleton.find(j.name()).unwrap();
    }
    (clip, map)
}

fn round_trip(take: &Take) -> (f64, f32, f32) {
    let text = to_bvh(take).unwrap();
    let (clip, map) = reimport(&text);
    assert_eq!(clip.frames, take.poses.len());
    assert!((clip.fps - take.fps).abs() < 1e-3, "{}", clip.fps);
    // Hierarchy and offsets.
    for j in 1..NUM_JOINTS {
        let p = PARENTS[j].unwrap();
        assert_eq!(clip.skeleton.parents[map[j]], Some(map[p]));
        let o = clip.skeleton.offsets[map[j]];
        assert!((o - take.body.offsets[j]).length() < 1e-5);
    }
    let n = clip.skeleton.len();
    let (mut max_deg, mut max_root, mut max_pos) = (0f64, 0f32, 0f32);
    for (f, pose) in take.poses.iter().enumerate() {
        let mut local = [Quat::IDENTITY; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            local[j] = clip.rotations[f * n + map[j]];
            max_deg = max_deg.max(angle_deg(local[j], pose.local[j]));
        }
        let root = clip.translations[f * n + map[0]];
        max_root = max_root.max((root - pose.root).length());
        // Joint positions through our FK on both poses.
        let a = forward_kinematics(&take.body, pose);
        let b = forward_kinematics(&take.body, &Pose { local, root });
        for j in 0..NUM_JOINTS {
            max_pos = max_pos.max((a.positions[j] - b.positions[j]).length());
        }
    }
    (max_deg, max_root, max_pos)
}

#[test]
fn round_trip_reproduces_rotations_and_positions() {
    let take = sine_take(4.0, 60.0);
    let (deg, root, pos) = round_trip(&take);
    eprintln!(
        "BVH round trip: max angular error {deg:.2e} deg, root {root:.2e} m, joints {pos:.2e} m"
    );
    assert!(deg < 0.01, "{deg}");
    assert!(root < 1e-4 && pos < 1e-4, "{root} {pos}");
}

#[test]
fn round_trip_through_gimbal_lock_and_flips() {
    // Every joint passes exactly through its channel order's singular middle angle (±90°) and
    // through 180° turns, where a naive decomposition jumps.
    let body = simucap_body::Body::new(1.6, 60.0);
    let mut poses = Vec::new();
    for f in 0..241 {
        let s = f as f32 / 240.0;
        let mut p = Pose::rest(body.offsets[0]);
        for j in Joint::ALL {
            let ax = channel_order(j).axes();
            let axis = |c: char| match c {
                'X' => Vec3::X,
                'Y' => Vec3::Y,
                _ => Vec3::Z,
            };
            let middle = std::f32::consts::PI * (s * 2.0 - 1.0); // -180°..180°, through ±90°
            p.local[j.index()] = Quat::from_axis_angle(axis(ax[0]), 2.0 * middle)
                * Quat::from_axis_angle(axis(ax[1]), middle)
                * Quat::from_axis_angle(axis(ax[2]), -middle);
        }
        poses.push(p);
    }
    let take = Take::new(body, 120.0, poses);
    let (deg, root, pos) = round_trip(&take);
    eprintln!("BVH through gimbal lock: max angular error {deg:.2e} deg, joints {pos:.2e} m");
    assert!(deg < 0.01, "{deg}");
    assert!(root < 1e-4 && pos < 1e-4, "{root} {pos}");
}

#[test]
fn angles_are_continuous_between_frames() {
    // A smooth motion must give smooth channels: no jumps of whole turns or half turns.
    let take = sine_take(4.0, 60.0);
    let text = to_bvh(&take).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip_while(|l| !l.starts_with("Frame Time:"))
        .skip(1)
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), take.poses.len());
    let mut worst = 0f64;
    for w in rows.windows(2) {
        for k in 3..w[0].len() {
            worst = worst.max((w[1][k] - w[0][k]).abs());
        }
    }
    // The fastest joint turns well under 20° per frame at 60 Hz.
    assert!(worst < 20.0, "largest frame-to-frame step {worst}°");
}

#[test]
fn header_is_as_documented() {
    let take = fixed_take();
    let text = to_bvh(&take).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("HIERARCHY"));
    assert_eq!(lines.next(), Some("ROOT pelvis"));
    assert!(text.contains("CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation"));
    assert!(text.contains("JOINT L_elbow"));
    assert!(text.contains("Frames: 3\nFrame Time: 0.033333333\n"));
    assert_eq!(text.matches("End Site").count(), 5);
    assert_eq!(text.matches("JOINT ").count(), NUM_JOINTS - 1);
    assert!(matches!(
        to_bvh(&Take::new(take.body.clone(), 30.0, vec![])),
        Err(ExportError::Empty)
    ));
    let mut buf = Vec::new();
    write_bvh(&take, &mut buf).unwrap();
    assert_eq!(buf, text.as_bytes());
}

#[test]
fn size_of_a_ten_second_take() {
    let take = sine_take(10.0, 60.0);
    let text = to_bvh(&take).unwrap();
    eprintln!("10 s at 60 Hz: .bvh {} bytes", text.len());
    assert_eq!(
        text.lines()
            .filter(|l| l.starts_with('-') || l.starts_with(|c: char| c.is_ascii_digit()))
            .count(),
        600
    );
}

#[test]
fn format_from_path() {
    use simucap_export::Format;
    assert_eq!(
        Format::from_path(Path::new("a/take.GLB")),
        Some(Format::Glb)
    );
    assert_eq!(Format::from_path(Path::new("take.bvh")), Some(Format::Bvh));
    assert_eq!(Format::from_path(Path::new("take.gltf")), None);
    assert_eq!(Format::from_path(Path::new("take")), None);
    let take = fixed_take();
    let mut a = Vec::new();
    Format::Bvh.write(&take, &mut a).unwrap();
    assert_eq!(a, to_bvh(&take).unwrap().as_bytes());
    let mut b = Vec::new();
    Format::Glb.write(&take, &mut b).unwrap();
    assert_eq!(b, simucap_export::to_glb(&take).unwrap());
}

/// The full import path a user takes: `simucap_motion::import` recognises our own skeleton, and
/// retargeting it onto the same body gives back the joint positions.
#[test]
fn import_and_retarget_of_our_own_bvh_reproduces_the_take() {
    let take = sine_take(2.0, 60.0);
    let dir = out_dir();
    let path = dir.join("own_skeleton_roundtrip.bvh");
    std::fs::write(&path, to_bvh(&take).unwrap()).unwrap();
    let clip = simucap_motion::import(&path).unwrap();
    assert_eq!(clip.kind, simucap_motion::SkeletonKind::Simucap24);
    let back = simucap_motion::retarget(&clip, &take.body, take.fps).unwrap();
    assert_eq!(back.poses.len(), take.poses.len());
    let mut max_pos = 0f32;
    let mut sum_pos = 0f32;
    let mut count = 0;
    for (a, b) in take.poses.iter().zip(&back.poses) {
        let ga = forward_kinematics(&take.body, a);
        let gb = forward_kinematics(&take.body, b);
        // Retargeting places the clip on the floor: compare root-relative positions.
        for j in 0..NUM_JOINTS {
            let d = ((ga.positions[j] - ga.positions[0]) - (gb.positions[j] - gb.positions[0]))
                .length();
            max_pos = max_pos.max(d);
            sum_pos += d;
            count += 1;
        }
    }
    let mean = sum_pos / count as f32;
    println!(
        "own-skeleton import + retarget: joint positions mean {mean:.2e} m, max {max_pos:.2e} m"
    );
    // Retargeting re-derives every bone direction from joint positions (f32), so agreement is at
    // float precision over a 1.75 m body; 1 mm max leaves room for the f32 FK chain.
    assert!(max_pos < 1e-3, "max {max_pos} m");
}
