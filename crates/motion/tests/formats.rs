//! Importers on small hand-written snippets (no shared data needed).
#![allow(clippy::unwrap_used)] // tests may unwrap (developers guide)

use glam::{Quat, Vec3};
use simucap_body::Body;
use simucap_motion::*;
use std::io::Write;

const SKEL: &str = r#"{"frame_rate_hz": 120,
 "joint_names": ["root", "lhipjoint", "lfemur", "ltibia", "lfoot", "rhipjoint", "rfemur", "rtibia", "rfoot"],
 "parents": [-1, 0, 1, 2, 3, 0, 5, 6, 7],
 "offsets": [[0,0,0],[0,0,0],[1.6,-1.8,0],[0,-7.5,0],[0,-7,0],[0,0,0],[-1.6,-1.8,0],[0,-7.5,0],[0,-7,0]]}"#;

fn csv_row(root: [f32; 3], rots: &[[f32; 3]; 9]) -> String {
    let mut v: Vec<String> = root.iter().map(|x| x.to_string()).collect();
    for r in rots {
        v.extend(r.iter().map(|x| x.to_string()));
    }
    v.join(",")
}

#[test]
fn cmu_li_csv_units_and_convention() {
    let mut rots = [[0.0f32; 3]; 9];
    rots[0] = [0.0, 0.1, 0.0]; // a real frame never has an exactly zero root orientation
    let a = csv_row([1.0, 17.0, 2.0], &rots);
    rots[3] = [0.5, 0.0, 0.0]; // left knee: exp map 0.5 rad about x
    let b = csv_row([1.0, 17.0, 2.0], &rots);
    let text = format!("{a}\n{b}\n");
    let c = parse_cmu_li(
        std::path::Path::new("clip.txt"),
        &text,
        std::path::Path::new("skel.json"),
        SKEL,
    )
    .unwrap();
    assert_eq!((c.frames, c.fps), (2, 120.0));
    // ASF units → metres.
    assert!((c.translations[0] - Vec3::new(1.0, 17.0, 2.0) * CMU_UNIT).length() < 1e-6);
    // Row-vector convention: our local rotation is the transpose, i.e. -0.5 rad about x.
    let q = c.rotations[c.skeleton.len() + 3];
    assert!(q.dot(Quat::from_rotation_x(-0.5)).abs() > 0.99999, "{q:?}");
    assert_eq!(c.skipped_frames, 0);
    // Li et al.'s leading rest-pose row (root orientation exactly zero) is dropped.
    let rest = csv_row([1.0, 17.0, 2.0], &[[-0.0f32; 3]; 9]);
    let c = parse_cmu_li(
        std::path::Path::new("clip.txt"),
        &format!("{rest}\n{text}"),
        std::path::Path::new("skel.json"),
        SKEL,
    )
    .unwrap();
    assert_eq!((c.frames, c.skipped_frames), (2, 1));
}

#[test]
fn cmu_li_bad_rows_name_the_line() {
    let rots = [[0.0f32; 3]; 9];
    let good = csv_row([0.0, 17.0, 0.0], &rots);
    let short = good.rsplit_once(',').unwrap().0.to_string();
    let e = parse_cmu_li(
        std::path::Path::new("c.txt"),
        &format!("{good}\n{short}\n"),
        std::path::Path::new("s.json"),
        SKEL,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("c.txt:2:") && e.contains("29 values, expected 30"),
        "{e}"
    );
    let nan = good.replacen("17", "NaN", 1);
    let e = parse_cmu_li(
        std::path::Path::new("c.txt"),
        &format!("{good}\n{good}\n{nan}\n"),
        std::path::Path::new("s.json"),
        SKEL,
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("c.txt:3:") && e.contains("not finite"), "{e}");
    let e = parse_cmu_li(
        std::path::Path::new("c.txt"),
        &good,
        std::path::Path::new("s.json"),
        "{\"joint_names\": [1}",
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("s.json:1:"), "{e}");
}

const CHARACTER: &str = r#"{"Skeleton": {"Joints": [
 {"Name": "root", "Type": "none", "Parent": -1, "AttachX": 0, "AttachY": 0, "AttachZ": 0},
 {"Name": "chest", "Type": "spherical", "Parent": 0, "AttachX": 0, "AttachY": 0.24, "AttachZ": 0},
 {"Name": "right_knee", "Type": "revolute", "Parent": 0, "AttachX": 0, "AttachY": -0.42, "AttachZ": 0.08},
 {"Name": "right_wrist", "Type": "fixed", "Parent": 1, "AttachX": 0, "AttachY": 0.1, "AttachZ": 0}
]}}"#;

#[test]
fn deepmimic_layout_and_axes() {
    // dt, root pos, root quat (w x y z), chest quat, knee angle.
    let clip = r#"{"Loop": "wrap", "Frames": [
      [0.0333, 1.0, 0.9, 0.0, 1, 0, 0, 0, 1, 0, 0, 0, -0.5],
      [0.0333, 1.1, 0.9, 0.0, 1, 0, 0, 0, 1, 0, 0, 0, -0.6]]}"#;
    let c = parse_deepmimic(
        std::path::Path::new("m.txt"),
        clip,
        std::path::Path::new("c.json"),
        CHARACTER,
    )
    .unwrap();
    assert_eq!(c.frames, 2);
    assert!((c.fps - 30.03).abs() < 0.01);
    // DeepMimic faces +x with its right on +z; ours faces +z with the right on -x.
    assert!(
        (c.translations[0] - Vec3::new(0.0, 0.9, 1.0)).length() < 1e-5,
        "{}",
        c.translations[0]
    );
    assert!(
        (c.skeleton.offsets[2] - Vec3::new(-0.08, -0.42, 0.0)).length() < 1e-5,
        "{}",
        c.skeleton.offsets[2]
    );
    // The revolute knee turns about DeepMimic's z, i.e. our -x after the turn: its negative angle
    // (flexion) becomes a positive turn about our x, the shin swinging back (-z).
    let q = c.rotations[2];
    assert!(q.dot(Quat::from_rotation_x(0.5)).abs() > 0.99999, "{q:?}");
    assert!((q * Vec3::NEG_Y).z < 0.0);
    let bad = clip.replace("-0.6]", "-0.6, 7]");
    let e = parse_deepmimic(
        std::path::Path::new("m.txt"),
        &bad,
        std::path::Path::new("c.json"),
        CHARACTER,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("m.txt") && e.contains("frame 1 has 14 values"),
        "{e}"
    );
}

const BVH: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT LeftHip
  {
    OFFSET 10 -2 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftKnee
    {
      OFFSET 0 -45 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftAnkle
      {
        OFFSET 0 -42 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT LeftToe
        {
          OFFSET 0 -8 15
          CHANNELS 3 Zrotation Xrotation Yrotation
        }
      }
    }
  }
  JOINT RightHip
  {
    OFFSET -10 -2 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT RightKnee
    {
      OFFSET 0 -45 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT RightAnkle
      {
        OFFSET 0 -42 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT RightToe
        {
          OFFSET 0 -8 15
          CHANNELS 3 Zrotation Xrotation Yrotation
        }
      }
    }
  }
  JOINT UpperLeg_L
  {
    OFFSET 0 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
  }
}
MOTION
Frames: 0
Frame Time: 0.0333333
";

#[test]
fn gzip_is_detected_by_content_not_name() {
    let dir = std::env::temp_dir().join(format!("simucap-motion-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plain = dir.join("a.bvh");
    std::fs::write(&plain, BVH).unwrap();
    let gz = dir.join("b.dat"); // no .gz in the name
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    enc.write_all(BVH.as_bytes()).unwrap();
    std::fs::write(&gz, enc.finish().unwrap()).unwrap();
    assert!(read::is_gzip(&std::fs::read(&gz).unwrap()));
    assert_eq!(read::read_text(&gz).unwrap(), BVH);
    // An unknown skeleton is a clear error, not a panic.
    let e = import(&plain).unwrap_err().to_string();
    assert!(
        e.contains("a.bvh") && e.contains("unknown BVH skeleton"),
        "{e}"
    );
    let e = import(&dir.join("missing.bvh")).unwrap_err().to_string();
    assert!(e.contains("missing.bvh"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn retarget_rejects_bad_rates_and_empty_clips() {
    let c = SourceClip {
        path: "x.bvh".into(),
        format: Format::Bvh,
        kind: SkeletonKind::Cmu31,
        skeleton: SourceSkeleton {
            names: vec!["Hips".into()],
            parents: vec![None],
            offsets: vec![Vec3::ZERO],
        },
        fps: 120.0,
        frames: 0,
        rotations: vec![],
        translations: vec![],
        skipped_frames: 0,
    };
    let b = Body::default();
    assert!(retarget(&c, &b, 0.0)
        .unwrap_err()
        .to_string()
        .contains("x.bvh"));
    assert!(retarget(&c, &b, 60.0)
        .unwrap_err()
        .to_string()
        .contains("no frames"));
}
