//! Tests on the shared motion data (skipped, with a message, when it is absent): every source
//! imports, its retargeted bone directions match the source's, and one frame per source is
//! rendered to PNG (front and side orthographic views) for a person to look at.
//!
//! PNGs go to `$SIMUCAP_RENDER_DIR`, else `target/render/` under the workspace.
#![allow(clippy::unwrap_used)] // tests may unwrap (developers guide)

use image::{Rgb, RgbImage};
use simucap_body::{forward_kinematics, Body, Joint, Pose, PARENTS};
use simucap_motion::{catalog, default_data_dir, direction_errors, import, retarget, Source};
use std::path::PathBuf;

fn data() -> Option<PathBuf> {
    let d = default_data_dir();
    if d.join("motion").is_dir() {
        Some(d)
    } else {
        eprintln!(
            "SKIP: shared motion data not found at {} (set SIMUCAP_DATA)",
            d.display()
        );
        None
    }
}

fn render_dir() -> PathBuf {
    std::env::var_os("SIMUCAP_RENDER_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/render"))
}

fn line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), c: Rgb<u8>, w: i32) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) as usize).max(1);
    for i in 0..=n {
        let t = i as f32 / n as f32;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        for dx in -w / 2..=w / 2 {
            for dy in -w / 2..=w / 2 {
                let (px, py) = (x as i32 + dx, y as i32 + dy);
                if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                    img.put_pixel(px as u32, py as u32, c);
                }
            }
        }
    }
}

/// Front view (camera on +z looking at the person: their left, +x, on the image's right) and side
/// view (camera on the person's right, -x: forward, +z, to the image's right). The pose's
/// horizontal root position is removed; the floor (y = 0) is the grey line. Left limbs red, right
/// blue, spine and head green, foot contact points yellow.
fn render(body: &Body, pose: &Pose, title_y: u32) -> RgbImage {
    let (w, h) = (300u32, 360u32);
    let mut img = RgbImage::from_pixel(2 * w, h, Rgb([255, 255, 255]));
    // Remove the root's horizontal position and heading (yaw of the pelvis's forward axis), so that
    // the person faces +z in the picture whatever their walking direction.
    let mut p = *pose;
    p.root.x = 0.0;
    p.root.z = 0.0;
    let fwd = p.local[0] * glam::Vec3::Z;
    let yaw = fwd.x.atan2(fwd.z);
    p.local[0] = glam::Quat::from_rotation_y(-yaw) * p.local[0];
    let g = forward_kinematics(body, &p);
    let s = (h as f32 - 20.0) / 2.1; // pixels per metre
    let floor = h as f32 - 10.0;
    for view in 0..2 {
        let ox = (view * w) as f32 + w as f32 / 2.0;
        let proj = |v: glam::Vec3| (ox + if view == 0 { v.x } else { v.z } * s, floor - v.y * s);
        line(
            &mut img,
            ((view * w) as f32 + 5.0, floor),
            ((view * w + w) as f32 - 5.0, floor),
            Rgb([160, 160, 160]),
            1,
        );
        for j in 1..24 {
            let Some(par) = PARENTS[j] else { continue };
            let name = Joint::ALL[j].name();
            let c = if name.starts_with("L_") {
                Rgb([220, 30, 30])
            } else if name.starts_with("R_") {
                Rgb([30, 60, 220])
            } else {
                Rgb([20, 150, 40])
            };
            line(&mut img, proj(g.positions[par]), proj(g.positions[j]), c, 3);
        }
        // Nose: a short forward tick from the head, to show the facing.
        let head = g.positions[15];
        line(
            &mut img,
            proj(head),
            proj(head + g.rotations[15] * glam::Vec3::new(0.0, 0.0, 0.12)),
            Rgb([0, 0, 0]),
            2,
        );
        let contacts = body.foot_contact_points();
        for (side, ankle) in [7usize, 8].into_iter().enumerate() {
            for c in [contacts[side].heel, contacts[side].toe] {
                let q = proj(g.positions[ankle] + g.rotations[ankle] * c);
                line(&mut img, q, q, Rgb([230, 180, 0]), 5);
            }
        }
    }
    let _ = title_y;
    img
}

/// A representative clip per source (file-name fragment) and the fraction of it to render.
const PICKS: [(Source, &str, f32); 7] = [
    (Source::CmuLi, "walking_1.", 0.3),
    (Source::CmuBvh131, "131_01", 0.5),
    (Source::CmuExtra, "113_15", 0.45),
    (Source::CmuSalsa, "60_01", 0.5),
    (Source::CmuIclone, "002_01", 0.5),
    (Source::DeepMimic, "humanoid3d_walk", 0.5),
    (Source::Bandai, "dataset-1_walk_normal_001", 0.5),
];

#[test]
fn every_source_retargets_with_matching_bone_directions_and_renders() {
    let Some(dir) = data() else { return };
    let entries = catalog(&dir);
    let body = Body::new(1.75, 70.0);
    let out = render_dir();
    std::fs::create_dir_all(&out).unwrap();
    for (src, pick, at) in PICKS {
        let mut clips: Vec<_> = entries.iter().filter(|e| e.source == src).collect();
        assert!(!clips.is_empty(), "{src:?}: no clips in the catalogue");
        // The picked clip first, then up to 4 more spread over the set.
        clips.sort_by_key(|e| !e.path.to_string_lossy().contains(pick));
        let step = (clips.len() / 4).max(1);
        let chosen: Vec<_> = std::iter::once(clips[0])
            .chain(clips.iter().skip(1).step_by(step).take(4).copied())
            .collect();
        let (mut mean, mut max, mut br) = (0.0f32, 0.0f32, 0.0f32);
        for (i, e) in chosen.iter().enumerate() {
            let sc = import(&e.path).unwrap();
            let clip = retarget(&sc, &body, 60.0).unwrap();
            let d = direction_errors(&sc, &body, &clip).unwrap();
            assert!(d.frames > 0 && d.bones >= 10, "{}: {d:?}", e.path.display());
            mean += d.mean_deg / chosen.len() as f32;
            max = max.max(d.max_deg);
            br += d.branch_mean_deg / chosen.len() as f32;
            assert!(
                d.mean_deg < 2.0,
                "{}: bone directions off by {:.3}° on average",
                e.path.display(),
                d.mean_deg
            );
            // Feet on the floor.
            assert!(clip.meta.floor_shift.is_finite());
            let mut lows: Vec<f32> = clip
                .poses
                .iter()
                .map(|p| {
                    let g = forward_kinematics(&body, p);
                    let c = body.foot_contact_points();
                    [(7, c[0].heel), (7, c[0].toe), (8, c[1].heel), (8, c[1].toe)]
                        .iter()
                        .map(|(a, q)| (g.positions[*a] + g.rotations[*a] * *q).y)
                        .fold(f32::INFINITY, f32::min)
                })
                .collect();
            lows.sort_by(f32::total_cmp);
            // The floor statistic (1st percentile of each frame's lowest foot point) is at 0, and
            // in the median frame a foot is within a few cm of the floor (jumps and flips aside).
            let (p1, median) = (lows[lows.len() / 100], lows[lows.len() / 2]);
            assert!(
                p1.abs() < 0.01,
                "{}: 1st percentile of the lowest foot point {p1}",
                e.path.display()
            );
            assert!(
                median < 0.10,
                "{}: median lowest foot point {median}",
                e.path.display()
            );
            // Handedness and facing: in the pelvis's frame, the toes point forward (+z), the left
            // hip is on +x and the head is up, on average over the clip.
            let (mut toe_fwd, mut left, mut up) = (0.0f32, 0.0f32, 0.0f32);
            for p in &clip.poses {
                let g = forward_kinematics(&body, p);
                let inv = g.rotations[0].conjugate();
                for (a, t) in [(7usize, 10usize), (8, 11)] {
                    toe_fwd += (inv * (g.positions[t] - g.positions[a])).z;
                }
                left += (inv * (g.positions[1] - g.positions[2])).x;
                up += (g.positions[15] - g.positions[0]).y;
            }
            assert!(
                toe_fwd > 0.0 && left > 0.0,
                "{}: toes {toe_fwd}, left {left}",
                e.path.display()
            );
            if src != Source::DeepMimic {
                // (DeepMimic has cartwheels, flips and rolls.)
                assert!(
                    up > 0.0,
                    "{}: head below the pelvis on average",
                    e.path.display()
                );
            }
            if i == 0 {
                let f = ((clip.poses.len() as f32 * at) as usize).min(clip.poses.len() - 1);
                let img = render(&body, &clip.poses[f], 0);
                let name = out.join(format!("{src:?}.png").to_lowercase());
                img.save(&name).unwrap();
                println!(
                    "{src:?}: rendered {} frame {f} to {}",
                    e.path.display(),
                    name.display()
                );
            }
        }
        println!("{src:?}: {} clips, bone directions mean {mean:.4}° max {max:.4}° (branch bones mean {br:.2}°)", chosen.len());
    }
}

#[test]
fn every_clip_in_the_shared_data_imports() {
    let Some(dir) = data() else { return };
    let t = std::time::Instant::now();
    let mut per: std::collections::BTreeMap<Source, (usize, f64, Vec<String>)> = Default::default();
    for e in catalog(&dir) {
        let s = per.entry(e.source).or_default();
        match import(&e.path) {
            Ok(c) => {
                s.0 += 1;
                s.1 += c.duration() as f64 / 60.0;
            }
            Err(err) => s.2.push(err.to_string()),
        }
    }
    for (src, (n, min, failed)) in &per {
        println!("{src:?}: {n} clips, {min:.2} min, {} failed", failed.len());
        for f in failed {
            println!("    {f}");
        }
    }
    println!("imported in {:.1} s", t.elapsed().as_secs_f64());
    assert_eq!(
        per.len(),
        Source::ALL.len(),
        "a source is missing from the catalogue"
    );
    assert!(
        per.values().all(|s| s.2.is_empty()),
        "some clips failed to import"
    );
    assert_eq!(per.values().map(|s| s.0).sum::<usize>(), 1413);
}
