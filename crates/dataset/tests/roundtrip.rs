//! Build a small dataset from the performer, read it back, and check the tensors against the
//! body model; plus the FK parity vectors shared with Python.
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
use simucap_body::{forward_kinematics, Body, Pose, NUM_JOINTS};
use simucap_dataset::*;
use std::path::PathBuf;

fn tiny(dir: &std::path::Path, licence: LicenceFilter) -> BuildReport {
    let source = PerformerSource {
        clips: vec![(1, 6.0, 1.75), (2, 4.0, 1.60)],
    };
    build(
        &source,
        dir,
        &BuildOptions {
            licence,
            noise_seed: 9,
            ..BuildOptions::default()
        },
        &|_| {},
    )
    .unwrap()
}

#[test]
fn build_read_back_and_check_tensors() {
    let dir = tempfile::tempdir().unwrap();
    let report = tiny(dir.path(), LicenceFilter::Any);
    assert!(report.failures.is_empty(), "{:?}", report.failures);
    let index = Index::read(dir.path()).unwrap();
    assert_eq!(index, report.index);
    assert_eq!(index.sequences.len(), 2);
    assert_eq!(index.quaternion_order, "xyzw");
    assert_eq!(index.sensor_order[1], "left_lower_leg");
    for meta in &index.sequences {
        let seq = read_sequence(&dir.path().join(&meta.file)).unwrap();
        assert_eq!(seq.frames, meta.frames);
        assert_eq!(meta.licence_class, "permissive");
        let mut body = Body::new(meta.subject_height, 70.0);
        body.offsets = seq.offsets();
        let poses = seq.poses();
        for (t, pose) in poses.iter().enumerate() {
            let g = forward_kinematics(&body, pose);
            for j in 0..NUM_JOINTS {
                let b = (t * NUM_JOINTS + j) * 3;
                let p = glam::Vec3::from_slice(&seq.joint_pos[b..b + 3]);
                assert!((p - g.positions[j]).length() < 1e-6);
            }
            // Sensor orientation = global rotation of the sensor's segment (ideal mounting).
            for (s, sensor) in simucap_body::Sensor::ALL.iter().enumerate() {
                let b = (t * 6 + s) * 4;
                let q = glam::Quat::from_slice(&seq.imu_ori[b..b + 4]);
                let want = g.rotations[sensor.segment().index()];
                assert!(
                    q.dot(want).abs() > 1.0 - 1e-6,
                    "frame {t} sensor {s}: {q} vs {want}"
                );
            }
        }
        // Velocity: central difference of positions.
        let t = 10;
        for j in 0..NUM_JOINTS {
            let p = |f: usize| {
                glam::Vec3::from_slice(
                    &seq.joint_pos[(f * NUM_JOINTS + j) * 3..(f * NUM_JOINTS + j) * 3 + 3],
                )
            };
            let v = glam::Vec3::from_slice(
                &seq.joint_vel[(t * NUM_JOINTS + j) * 3..(t * NUM_JOINTS + j) * 3 + 3],
            );
            assert!((v - (p(t + 1) - p(t - 1)) * 30.0).length() < 1e-3);
        }
        // Contacts happen, and the noisy IMU differs from the clean one.
        assert!(seq.contact.iter().sum::<f32>() > seq.frames as f32 * 0.3);
        assert_ne!(seq.imu_acc, seq.imu_acc_noisy);
    }
    let stats = Stats::from_index(&index);
    assert_eq!(stats.total.frames, 360 + 240);
    assert!(stats.to_text().contains("performer"));
}

#[test]
fn deterministic_builds() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let ra = tiny(a.path(), LicenceFilter::Permissive);
    let rb = tiny(b.path(), LicenceFilter::Permissive);
    assert_eq!(ra.index, rb.index);
    for m in &ra.index.sequences {
        let fa = std::fs::read(a.path().join(&m.file)).unwrap();
        let fb = std::fs::read(b.path().join(&m.file)).unwrap();
        assert!(fa == fb, "{} differs between two builds", m.file);
    }
}

#[test]
fn bad_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.safetensors");
    std::fs::write(&p, b"\x10\x00\x00\x00\x00\x00\x00\x00{not json").unwrap();
    assert!(read_sequence(&p).is_err());
    std::fs::write(&p, b"").unwrap();
    assert!(read_sequence(&p).is_err());
    assert!(Index::read(dir.path()).is_err());
    std::fs::write(dir.path().join("index.json"), r#"{"format":"other"}"#).unwrap();
    assert!(Index::read(dir.path()).is_err());
}

/// The FK vectors shared with Python (`models/training/tests/data/fk_vectors.safetensors`):
/// performer poses, the offsets used, and the expected joint positions and global rotations.
/// `UPDATE_VECTORS=1 cargo test -p simucap-dataset fk_vectors` regenerates the file; otherwise the
/// test checks that today's FK still reproduces it.
#[test]
fn fk_vectors() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/training/tests/data/fk_vectors.safetensors");
    let update = std::env::var_os("UPDATE_VECTORS").is_some() || !path.exists();
    if update {
        let body = Body::new(1.7, 65.0);
        // 40 frames spread over a performer run (every activity's extremes are in range).
        let poses: Vec<Pose> = simucap_performer::generate(&body, 4, 120.0, 60.0)
            .into_iter()
            .step_by(180)
            .collect();
        let seq = sequence_from_poses(&body, &poses, 0);
        let mut rot = Vec::new();
        for p in &poses {
            let g = forward_kinematics(&body, p);
            for q in g.rotations {
                rot.extend_from_slice(&q.to_array());
            }
        }
        write_vectors(&path, &seq, &rot);
        eprintln!("wrote {}", path.display());
    }
    let (local, root, offsets, pos, rot) = read_vectors(&path);
    let t = root.len() / 3;
    let mut body = Body::default();
    for j in 0..NUM_JOINTS {
        body.offsets[j] = glam::Vec3::from_slice(&offsets[j * 3..j * 3 + 3]);
    }
    for f in 0..t {
        let mut pose = Pose::rest(glam::Vec3::from_slice(&root[f * 3..f * 3 + 3]));
        for j in 0..NUM_JOINTS {
            pose.local[j] = glam::Quat::from_slice(
                &local[(f * NUM_JOINTS + j) * 4..(f * NUM_JOINTS + j) * 4 + 4],
            );
        }
        let g = forward_kinematics(&body, &pose);
        for j in 0..NUM_JOINTS {
            let b = (f * NUM_JOINTS + j) * 3;
            assert!((g.positions[j] - glam::Vec3::from_slice(&pos[b..b + 3])).length() < 1e-6);
            let q = glam::Quat::from_slice(
                &rot[(f * NUM_JOINTS + j) * 4..(f * NUM_JOINTS + j) * 4 + 4],
            );
            assert!(g.rotations[j].dot(q).abs() > 1.0 - 1e-6);
        }
    }
}

fn write_vectors(path: &std::path::Path, seq: &Sequence, global_rot: &[f32]) {
    use safetensors::tensor::{Dtype, TensorView};
    let t = seq.frames;
    let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let data = [
        ("local_rot", bytes(&seq.local_rot), vec![t, 24, 4]),
        ("root_pos", bytes(&seq.root_pos), vec![t, 3]),
        ("offsets", bytes(&seq.offsets), vec![24, 3]),
        ("joint_pos", bytes(&seq.joint_pos), vec![t, 24, 3]),
        ("global_rot", bytes(global_rot), vec![t, 24, 4]),
    ];
    let views: Vec<(String, TensorView<'_>)> = data
        .iter()
        .map(|(n, d, s)| {
            (
                n.to_string(),
                TensorView::new(Dtype::F32, s.clone(), d).unwrap(),
            )
        })
        .collect();
    let mut info = std::collections::HashMap::new();
    info.insert(
        "generator".to_string(),
        "crates/dataset/tests/roundtrip.rs fk_vectors (performer seed 4, Body::new(1.7, 65))"
            .to_string(),
    );
    info.insert("quaternion_order".to_string(), "xyzw".to_string());
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, safetensors::serialize(views, Some(info)).unwrap()).unwrap();
}

type Vectors = (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>);

fn read_vectors(path: &std::path::Path) -> Vectors {
    let buf = std::fs::read(path).unwrap();
    let st = safetensors::SafeTensors::deserialize(&buf).unwrap();
    let get = |n: &str| -> Vec<f32> {
        st.tensor(n)
            .unwrap()
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    };
    (
        get("local_rot"),
        get("root_pos"),
        get("offsets"),
        get("joint_pos"),
        get("global_rot"),
    )
}
