//! Recompute the body proportions from the shared skeletons and check they match the constants in
//! `simucap_body` (skips without the data).
#![allow(clippy::unwrap_used)] // tests may unwrap (developers guide)

use simucap_motion::proportions::{hand_forearm_ratio, proportions_from_tposes};
use simucap_motion::{default_data_dir, import};

#[test]
fn proportions_match_the_shared_skeletons() {
    let data = default_data_dir();
    let dir = data.join("body/sparseposer_tpose_bvh");
    let Ok(rd) = std::fs::read_dir(&dir) else {
        eprintln!("SKIP: {} not found (set SIMUCAP_DATA)", dir.display());
        return;
    };
    let mut people = Vec::new();
    let mut files: Vec<_> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    files.sort();
    for p in files {
        // sex_height-cm_... .bvh
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        let h: f32 = name.split('_').nth(1).unwrap().parse::<f32>().unwrap() / 100.0;
        people.push((h, import(&p).unwrap()));
    }
    assert_eq!(people.len(), 9);
    let m = data.join("motion");
    let hands = [
        m.join("cmu_subject131_bvh/131_01.bvh"),
        m.join("cmu_salsa_bvh/bvh/60_01_scaled.bvh.gz"),
        m.join("cmu_iclone_bvh/bvh/002_01.bvh.gz"),
    ];
    let ratios: Vec<f32> = hands
        .iter()
        .map(|p| hand_forearm_ratio(&import(p).unwrap()).unwrap())
        .collect();
    let hand = ratios.iter().sum::<f32>() / ratios.len() as f32;
    println!("hand/forearm ratios {ratios:?} -> {hand:.4}");
    let got = proportions_from_tposes(&people, hand).unwrap();
    println!("ankle_height: {:.5},", got.ankle_height);
    for o in &got.offsets {
        println!("[{:.5}, {:.5}, {:.5}],", o[0], o[1], o[2]);
    }
    assert!(
        (hand - simucap_body::HAND_FOREARM_RATIO).abs() < 5e-4,
        "hand ratio {hand}"
    );
    let want = simucap_body::PROPORTIONS;
    assert!(
        (got.ankle_height - want.ankle_height).abs() < 1e-4,
        "ankle {} vs {}",
        got.ankle_height,
        want.ankle_height
    );
    for j in 1..24 {
        for k in 0..3 {
            // Constants are printed with 5 decimals; the hand inherits the ratio's rounding.
            let tol = if j >= 22 { 2e-3 } else { 1e-4 };
            assert!(
                (got.offsets[j][k] - want.offsets[j][k]).abs() < tol,
                "joint {j} axis {k}: {} vs {}",
                got.offsets[j][k],
                want.offsets[j][k]
            );
        }
    }
}

#[test]
fn sparseposer_tposes_retarget_to_our_rest_pose() {
    let dir = default_data_dir().join("body/sparseposer_tpose_bvh");
    let Ok(rd) = std::fs::read_dir(&dir) else {
        eprintln!("SKIP: {} not found (set SIMUCAP_DATA)", dir.display());
        return;
    };
    let body = simucap_body::Body::default();
    for p in rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
    {
        let src = import(&p).unwrap();
        let clip = simucap_motion::retarget(&src, &body, 60.0).unwrap();
        let d = simucap_motion::direction_errors(&src, &body, &clip).unwrap();
        // A T-pose on a T-pose: every local rotation is small (the file's frame holds a few
        // degrees of posture), and the bone directions agree.
        let worst = clip.poses[0]
            .local
            .iter()
            .map(|q| q.angle_between(glam::Quat::IDENTITY).to_degrees())
            .fold(0.0f32, f32::max);
        println!(
            "{}: worst local rotation {worst:.1}°, directions {:.4}°",
            p.display(),
            d.mean_deg
        );
        assert!(
            d.mean_deg < 2.0 && worst < 25.0,
            "{}: {worst} {d:?}",
            p.display()
        );
    }
}
