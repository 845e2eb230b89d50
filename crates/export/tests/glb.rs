//! The .glb writer: read back with the `gltf` crate, checked by the Khronos glTF-Validator, and a
//! JSON snapshot.
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use common::*;
use gltf::animation::util::ReadOutputs;
use simucap_body::{Joint, Pose, Quat, NUM_JOINTS, PARENTS};
use simucap_export::{to_glb, write_glb, ExportError, Take, GENERATOR};
use std::borrow::Cow;
use std::path::Path;

fn read(bytes: &[u8]) -> gltf::Gltf {
    gltf::Gltf::from_slice(bytes).unwrap()
}

#[test]
fn reads_back_exactly() {
    let take = sine_take(2.0, 60.0);
    let bytes = to_glb(&take).unwrap();
    let g = read(&bytes);
    let blob = g.blob.as_deref().unwrap();
    let get = |b: gltf::Buffer<'_>| (b.index() == 0).then_some(blob);
    assert_eq!(g.as_json().asset.generator.as_deref(), Some(GENERATOR));

    // Skeleton: names, hierarchy, rest translations, inverse bind matrices.
    let skins: Vec<_> = g.skins().collect();
    assert_eq!(skins.len(), 1);
    let skin = &skins[0];
    let joints: Vec<_> = skin.joints().collect();
    assert_eq!(joints.len(), NUM_JOINTS);
    assert_eq!(skin.skeleton().unwrap().index(), joints[0].index());
    let rest = take.body.rest_positions();
    let ibm: Vec<[[f32; 4]; 4]> = skin
        .reader(get)
        .read_inverse_bind_matrices()
        .unwrap()
        .collect();
    for (j, node) in joints.iter().enumerate() {
        assert_eq!(node.name(), Some(Joint::ALL[j].name()));
        let (t, r, s) = node.transform().decomposed();
        assert_eq!(t, take.body.offsets[j].to_array());
        assert_eq!(r, [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(s, [1.0; 3]);
        let kids: Vec<usize> = node.children().map(|c| c.index()).collect();
        let want: Vec<usize> = (0..NUM_JOINTS).filter(|&c| PARENTS[c] == Some(j)).collect();
        assert_eq!(kids, want, "children of {}", Joint::ALL[j].name());
        // IBM · rest global transform = identity (translation-only at rest).
        assert_eq!(ibm[j][3][..3], (-rest[j]).to_array());
        assert_eq!(ibm[j][0], [1.0, 0.0, 0.0, 0.0]);
    }

    // Mesh: positions within min/max, unit normals, weights sum to one, joints in range.
    let mesh = g.meshes().next().unwrap();
    let prim = mesh.primitives().next().unwrap();
    let r = prim.reader(get);
    let pos: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
    let bb = prim.bounding_box();
    for p in &pos {
        for k in 0..3 {
            assert!(p[k] >= bb.min[k] && p[k] <= bb.max[k]);
        }
    }
    assert!(bb.max[1] > 1.7 && bb.min[1] < 0.1, "{bb:?}");
    for n in r.read_normals().unwrap() {
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((l - 1.0).abs() < 1e-5);
    }
    let w: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
    let jt: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
    assert_eq!(w.len(), pos.len());
    assert_eq!(jt.len(), pos.len());
    assert!(w.iter().all(|w| w.iter().sum::<f32>() == 1.0));
    assert!(jt.iter().all(|j| (j[0] as usize) < NUM_JOINTS));
    let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
    assert_eq!(idx.len() % 3, 0);
    assert!(idx.iter().all(|&i| (i as usize) < pos.len()));

    // Animation: times, rotations (up to sign) and root translation as given.
    let anims: Vec<_> = g.animations().collect();
    assert_eq!(anims.len(), 1);
    let mut rot_seen = [false; NUM_JOINTS];
    let mut trans_seen = false;
    for ch in anims[0].channels() {
        assert_eq!(
            ch.sampler().interpolation(),
            gltf::animation::Interpolation::Linear
        );
        let node = ch.target().node().index();
        let rd = ch.reader(get);
        let times: Vec<f32> = rd.read_inputs().unwrap().collect();
        assert_eq!(times.len(), take.poses.len());
        for (f, t) in times.iter().enumerate() {
            assert_eq!(*t, f as f32 / take.fps);
        }
        match rd.read_outputs().unwrap() {
            ReadOutputs::Rotations(q) => {
                rot_seen[node] = true;
                for (f, q) in q.into_f32().enumerate() {
                    let got = Quat::from_array(q);
                    let want = take.poses[f].local[node].normalize();
                    assert!(got.dot(want).abs() > 1.0 - 1e-6, "joint {node} frame {f}");
                    assert!((got.length() - 1.0).abs() < 1e-6);
                }
            }
            ReadOutputs::Translations(t) => {
                assert_eq!(node, 0);
                trans_seen = true;
                for (f, t) in t.enumerate() {
                    assert_eq!(t, take.poses[f].root.to_array());
                }
            }
            _ => panic!("unexpected channel"),
        }
    }
    assert!(rot_seen.iter().all(|&s| s) && trans_seen);
}

#[test]
fn rotations_are_sign_continuous() {
    // Feed alternating signs: the file must not (LINEAR would spin the long way).
    let mut take = sine_take(0.5, 60.0);
    for (f, p) in take.poses.iter_mut().enumerate() {
        if f % 2 == 1 {
            p.local[5] = -p.local[5];
        }
    }
    let bytes = to_glb(&take).unwrap();
    let g = read(&bytes);
    let blob = g.blob.as_deref().unwrap();
    let anim = g.animations().next().unwrap();
    let ch = anim
        .channels()
        .find(|c| {
            c.target().node().index() == 5
                && c.target().property() == gltf::animation::Property::Rotation
        })
        .unwrap();
    let ReadOutputs::Rotations(q) = ch.reader(|_| Some(blob)).read_outputs().unwrap() else {
        panic!()
    };
    let q: Vec<Quat> = q.into_f32().map(Quat::from_array).collect();
    for w in q.windows(2) {
        assert!(w[0].dot(w[1]) > 0.0);
    }
}

#[test]
fn bad_takes_are_errors() {
    let good = sine_take(0.1, 60.0);
    let empty = Take::new(good.body.clone(), 60.0, vec![]);
    assert!(matches!(to_glb(&empty), Err(ExportError::Empty)));
    for fps in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let t = Take::new(good.body.clone(), fps, good.poses.clone());
        assert!(matches!(to_glb(&t), Err(ExportError::BadFps(_))), "{fps}");
    }
    let mut t = good.clone();
    t.poses[3].local[7] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let e = to_glb(&t).unwrap_err().to_string();
    assert!(e.contains("frame 3") && e.contains("L_ankle"), "{e}");
    let mut t = good.clone();
    t.poses[1].root.x = f32::NAN;
    assert!(matches!(
        to_glb(&t),
        Err(ExportError::BadPose { frame: 1, .. })
    ));
    let mut t = good.clone();
    t.body.offsets[4].y = f32::INFINITY;
    assert!(matches!(
        to_glb(&t),
        Err(ExportError::BadBody { joint: "L_knee" })
    ));
    // A writer that fails is an error too.
    struct Broken;
    impl std::io::Write for Broken {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("disk full"))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    assert!(matches!(write_glb(&good, Broken), Err(ExportError::Io(_))));
}

#[test]
fn a_single_frame_take_is_valid_gltf() {
    let take = Take::new(
        simucap_body::Body::default(),
        60.0,
        vec![Pose::rest(simucap_body::Body::default().offsets[0])],
    );
    let bytes = to_glb(&take).unwrap();
    let g = read(&bytes);
    assert_eq!(
        g.animations().next().unwrap().channels().count(),
        NUM_JOINTS + 1
    );
    if skip_unless_available("glTF-Validator", validator_missing()) {
        return;
    }
    let path = out_dir().join("single_frame.glb");
    std::fs::write(&path, &bytes).unwrap();
    let r = validate(&path);
    assert_eq!((r.errors, r.warnings), (0, 0), "{:#}", r.json);
}

/// Sizes of a 10 s take at 60 Hz: the binary chunk holds exactly the mesh, the skin and, per
/// frame, one time, 24 quaternions and one root position.
#[test]
fn size_of_a_ten_second_take() {
    let take = sine_take(10.0, 60.0);
    let bytes = to_glb(&take).unwrap();
    let glb = gltf::binary::Glb::from_slice(&bytes).unwrap();
    let bin = glb.bin.as_ref().unwrap().len();
    let g = read(&bytes);
    let prim = g.meshes().next().unwrap().primitives().next().unwrap();
    let verts = prim.get(&gltf::Semantic::Positions).unwrap().count();
    let indices = prim.indices().unwrap().count();
    let mesh_bytes = verts * (12 + 12 + 4 + 16) + (indices * 2).div_ceil(4) * 4;
    let n = take.poses.len();
    assert_eq!(n, 600);
    let anim_bytes = n * 4 + NUM_JOINTS * n * 16 + n * 12;
    assert_eq!(bin, mesh_bytes + NUM_JOINTS * 64 + anim_bytes);
    assert_eq!(bytes.len(), 28 + glb.json.len().div_ceil(4) * 4 + bin);
    eprintln!(
        "10 s at 60 Hz: .glb {} bytes (JSON {} bytes, BIN {} bytes: mesh {} vertices / {} indices)",
        bytes.len(),
        glb.json.len(),
        bin,
        verts,
        indices
    );
}

#[test]
fn khronos_validator_accepts_the_export() {
    if skip_unless_available("glTF-Validator", validator_missing()) {
        return;
    }
    // A 10 s take at 60 Hz (600 frames).
    let take = sine_take(10.0, 60.0);
    let path = out_dir().join("sine.glb");
    write_glb(&take, std::fs::File::create(&path).unwrap()).unwrap();
    let r = validate(&path);
    eprintln!(
        "glTF-Validator: {} errors, {} warnings, {} infos, {} hints: {}",
        r.errors, r.warnings, r.infos, r.hints, r.json["messages"]
    );
    assert_eq!(r.errors, 0, "{:#}", r.json);
    assert_eq!(r.warnings, 0, "{:#}", r.json);
    assert_eq!(r.infos, 0, "{:#}", r.json);
}

/// Re-pack a .glb with an edited JSON chunk.
fn with_json(bytes: &[u8], edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let glb = gltf::binary::Glb::from_slice(bytes).unwrap();
    let mut v: serde_json::Value = serde_json::from_slice(&glb.json).unwrap();
    edit(&mut v);
    let json = serde_json::to_vec(&v).unwrap();
    let bin = glb.bin.unwrap().into_owned();
    let length = (28 + json.len().div_ceil(4) * 4 + bin.len()) as u32;
    gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length,
        },
        json: Cow::Owned(json),
        bin: Some(Cow::Owned(bin)),
    }
    .to_vec()
    .unwrap()
}

#[test]
fn khronos_validator_rejects_broken_files() {
    if skip_unless_available("glTF-Validator", validator_missing()) {
        return;
    }
    let bytes = to_glb(&sine_take(0.5, 60.0)).unwrap();
    let dir = out_dir();
    // Each edit breaks one of the rules the writer keeps.
    type Edit = Box<dyn FnOnce(&mut serde_json::Value)>;
    let cases: [(&str, &str, Edit); 4] = [
        (
            "no_position_bounds",
            "MESH_PRIMITIVE_POSITION_ACCESSOR_WITHOUT_BOUNDS",
            Box::new(|v| {
                let a = &mut v["accessors"][0];
                a.as_object_mut().unwrap().remove("min");
                a.as_object_mut().unwrap().remove("max");
            }),
        ),
        (
            "bad_joint",
            "UNRESOLVED_REFERENCE",
            Box::new(|v| v["skins"][0]["joints"][3] = 99.into()),
        ),
        (
            "unaligned_view",
            "ACCESSOR_TOTAL_OFFSET_ALIGNMENT",
            Box::new(|v| {
                let o = v["bufferViews"][1]["byteOffset"].as_u64().unwrap();
                v["bufferViews"][1]["byteOffset"] = (o + 2).into();
            }),
        ),
        (
            "output_too_long",
            "ACCESSOR_TOO_LONG",
            Box::new(|v| {
                let n = v["accessors"].as_array().unwrap().len();
                // The last accessor is the root translation: claim more elements than it holds.
                v["accessors"][n - 1]["count"] = 100_000.into();
            }),
        ),
    ];
    for (name, codes, edit) in cases {
        let path = dir.join(format!("broken_{name}.glb"));
        std::fs::write(&path, with_json(&bytes, edit)).unwrap();
        let r = validate(&path);
        eprintln!("{name}: {} errors: {}", r.errors, r.json["messages"]);
        assert!(r.errors + r.warnings > 0, "{name} was not reported");
        let msgs = r.json["messages"].as_array().unwrap();
        assert!(
            msgs.iter()
                .any(|m| codes.split('|').any(|c| m["code"] == c)),
            "{name}: expected one of {codes}: {:#}",
            r.json
        );
    }
}

#[test]
fn json_snapshot() {
    let bytes = to_glb(&fixed_take()).unwrap();
    let glb = gltf::binary::Glb::from_slice(&bytes).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&glb.json).unwrap();
    let mut got = serde_json::to_string_pretty(&v).unwrap();
    got.push('\n');
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/glb_fixed_take.json");
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&path, &got).unwrap();
        eprintln!("wrote {}", path.display());
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; run with UPDATE_SNAPSHOTS=1 to create it",
            path.display()
        )
    });
    if got != want {
        let mut diff = String::new();
        let (g, w): (Vec<_>, Vec<_>) = (got.lines().collect(), want.lines().collect());
        for i in 0..g.len().max(w.len()) {
            let (a, b) = (w.get(i).copied(), g.get(i).copied());
            if a != b {
                diff.push_str(&format!(
                    "line {}:\n- {}\n+ {}\n",
                    i + 1,
                    a.unwrap_or("<none>"),
                    b.unwrap_or("<none>")
                ));
            }
        }
        panic!(
            "the glTF JSON changed ({}; UPDATE_SNAPSHOTS=1 rewrites it):\n{diff}",
            path.display()
        );
    }
}
