//! Runs the tiny fixture models (see `fixtures/make_fixtures.py` for how each was made) and checks
//! them against values computed independently (numpy in the script, or the maths redone here).
//!
//! Tests that need the ONNX Runtime library skip with a message when it is missing, and fail when
//! env `CI` is set (`common::runtime_or_skip`).
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod common;

use common::{fixtures, floats, json, max_abs_diff, runtime_or_skip};
use simucap_nets::{
    Dim, FeedForwardNet, Manifest, Model, ModelSet, ModelSpec, Net, NetsError, RecurrentNet,
    SessionOptions, TensorSpec, TsnRunner,
};
use std::path::Path;

fn manifest() -> Manifest {
    Manifest::load(&fixtures().join("manifest.json")).unwrap()
}

/// A copy of the fixture manifest in a temp dir, edited by `edit`, with the listed fixture files
/// copied next to it.
fn edited_manifest(
    dir: &Path,
    copy: &[&str],
    edit: impl FnOnce(&mut serde_json::Value),
) -> std::path::PathBuf {
    let mut v = json("manifest.json");
    edit(&mut v);
    for f in copy {
        std::fs::copy(fixtures().join(f), dir.join(f)).unwrap();
    }
    let path = dir.join("manifest.json");
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    path
}

/// `lstm_step.onnx` (1-layer LSTM, single step, explicit state) fed its own state back for 300
/// steps equals numpy's LSTM over the whole sequence, and ONNX Runtime's whole-sequence graph
/// `lstm_seq.onnx` (same weights).
#[test]
fn lstm_state_carries_over_300_steps() {
    let Some(rt) = runtime_or_skip("lstm_state_carries_over_300_steps") else {
        return;
    };
    let seq = json("lstm_sequence.json");
    let (x, h0, c0, y) = (
        floats(&seq, "x"),
        floats(&seq, "h0"),
        floats(&seq, "c0"),
        floats(&seq, "y"),
    );
    let t = seq["T"].as_u64().unwrap() as usize;
    assert_eq!(t, 300);
    let m = manifest();
    let mut net = RecurrentNet::from_manifest(rt, &m, "pose", SessionOptions::default()).unwrap();
    assert_eq!(net.input_names(), vec!["x"]);
    assert_eq!(net.state_len(), 8);
    net.set_state(&h0, &c0).unwrap();
    let mut steps = Vec::with_capacity(t * 3);
    let mut worst_numpy = 0.0f32;
    for k in 0..t {
        net.step(&[&x[k * 4..k * 4 + 4]]).unwrap();
        let out = net.output(0);
        assert_eq!(out.len(), 3);
        worst_numpy = worst_numpy.max(max_abs_diff(out, &y[k * 3..k * 3 + 3]));
        steps.extend_from_slice(out);
    }
    // float32 ONNX Runtime against float64 numpy on O(1) values over 300 recurrent steps.
    assert!(
        worst_numpy < 1e-5,
        "step outputs differ from numpy by {worst_numpy}"
    );
    assert!(max_abs_diff(net.hidden(), &floats(&seq, "h_last")) < 1e-5);
    assert!(max_abs_diff(net.cell(), &floats(&seq, "c_last")) < 1e-5);
    assert!(net.state_is_finite());

    // The whole sequence in one ONNX Runtime call.
    let spec = ModelSpec {
        inputs: vec![
            TensorSpec::new(
                "x_seq",
                vec![Dim::Named("time".into()), Dim::Fixed(1), Dim::Fixed(4)],
            ),
            TensorSpec::new("h0", vec![Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(8)]),
            TensorSpec::new("c0", vec![Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(8)]),
        ],
        outputs: vec![
            TensorSpec::new(
                "y_seq",
                vec![Dim::Named("time".into()), Dim::Fixed(1), Dim::Fixed(3)],
            ),
            TensorSpec::new("h_last", vec![Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(8)]),
            TensorSpec::new("c_last", vec![Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(8)]),
        ],
        dims: vec![],
    };
    let mut whole = Model::load(
        rt,
        &fixtures().join("lstm_seq.onnx"),
        &spec,
        None,
        SessionOptions::default(),
    )
    .unwrap();
    let outs = whole
        .run(&[
            ("x_seq", &[300, 1, 4], &x),
            ("h0", &[1, 1, 8], &h0),
            ("c0", &[1, 1, 8], &c0),
        ])
        .unwrap();
    assert_eq!(outs[0].name, "y_seq");
    assert_eq!(outs[0].shape, vec![300, 1, 3]);
    let d = max_abs_diff(&steps, &outs[0].data);
    println!("step-by-step vs whole-sequence ONNX Runtime: max |diff| = {d:e}; vs numpy: {worst_numpy:e}");
    // Same kernels, same order of operations: STACK.md saw bit-identical results; allow 1 ulp-ish.
    assert!(d <= 1e-6, "step-by-step and whole-sequence differ by {d}");
}

/// `lstm_init.onnx` (MLP 5-6-16, split into h, c) sets the state; numpy computed the expected h, c.
#[test]
fn init_net_sets_state_and_reset_zeros_it() {
    let Some(rt) = runtime_or_skip("init_net_sets_state_and_reset_zeros_it") else {
        return;
    };
    let expect = json("lstm_init.json");
    let mut net =
        RecurrentNet::from_manifest(rt, &manifest(), "pose", SessionOptions::default()).unwrap();
    assert!(net.has_init());
    net.init(&[&floats(&expect, "init_pose")]).unwrap();
    assert!(max_abs_diff(net.hidden(), &floats(&expect, "h")) < 1e-5);
    assert!(max_abs_diff(net.cell(), &floats(&expect, "c")) < 1e-5);

    // From the initialised state, one step differs from a step from zeros; reset() gives zeros.
    let x = [0.3f32, -0.2, 0.1, 0.5];
    net.step(&[&x]).unwrap();
    let from_init = net.output(0).to_vec();
    net.reset();
    assert!(net.hidden().iter().chain(net.cell()).all(|&v| v == 0.0));
    net.step(&[&x]).unwrap();
    let from_zero = net.output(0).to_vec();
    assert!(max_abs_diff(&from_init, &from_zero) > 1e-3);
    net.reset();
    net.step(&[&x]).unwrap();
    assert_eq!(
        net.output(0),
        from_zero.as_slice(),
        "reset is not deterministic"
    );

    // Wrong init input length is an error.
    assert!(matches!(
        net.init(&[&[1.0, 2.0]]),
        Err(NetsError::InputLength {
            expected: 5,
            got: 2,
            ..
        })
    ));
}

#[test]
fn wrong_input_is_an_error_and_leaves_the_state_alone() {
    let Some(rt) = runtime_or_skip("wrong_input_is_an_error_and_leaves_the_state_alone") else {
        return;
    };
    let mut net =
        RecurrentNet::from_manifest(rt, &manifest(), "pose", SessionOptions::default()).unwrap();
    net.step(&[&[0.1, 0.2, 0.3, 0.4]]).unwrap();
    let h = net.hidden().to_vec();
    let err = net.step(&[&[0.1, 0.2]]).unwrap_err();
    assert!(
        matches!(
            err,
            NetsError::InputLength {
                got: 2,
                expected: 4,
                ..
            }
        ),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("input `x` has 2 values, expected 4"),
        "{err}"
    );
    assert!(matches!(net.step(&[]), Err(NetsError::InputCount { .. })));
    assert_eq!(net.hidden(), h.as_slice());
}

/// `tsn_cache_linear.onnx` (make_fixtures.py): `kv_new[r] = frame * (r + 1) / 4` for the cache row
/// `r = (2 layer + kv) heads + head`, and `root_vel = frame @ M + flatten(sum_s valid/age * kv[.., s, ..]) @ N + b`
/// — redone here from the frames themselves, so the ring placement (row stride over slots), the
/// ages (1 for the previous frame, up to the slot count), empty slots and `reset` are all checked.
#[test]
fn tsn_runner_keeps_its_key_value_cache_exactly() {
    let Some(rt) = runtime_or_skip("tsn_runner_keeps_its_key_value_cache_exactly") else {
        return;
    };
    let mut tsn = TsnRunner::from_manifest(rt, &manifest(), SessionOptions::default()).unwrap();
    let (w, f) = (tsn.window_len(), tsn.features());
    assert_eq!((w, f), (5, 2));
    let c = tsn.cache().clone();
    let (rows, slots) = ((c.layers * 2 * c.heads) as usize, c.slots as usize);
    assert_eq!((rows, slots, c.head_dim as usize), (8, 4, 2));
    let frame = |t: usize| [t as f32 * 0.5 + 1.0, (t as f32 * 0.7).sin()];
    let expected = |t: usize, start: usize| -> [f32; 3] {
        let mut out = [0.0f32, 0.25, 0.5];
        for (o, acc) in out.iter_mut().enumerate() {
            for (d, v) in frame(t).iter().enumerate() {
                *acc += v * ((((7 * d + 3 * o) % 11) as f32 - 5.0) / 10.0);
            }
        }
        // Frames t-1 .. t-slots (not before `start`), weight 1 / age.
        for age in 1..=slots {
            if t < start + age {
                break;
            }
            let fr = frame(t - age);
            for r in 0..rows {
                for (d, v) in fr.iter().enumerate() {
                    let k = r * f + d;
                    let cached = v * (r as f32 + 1.0) / 4.0;
                    for (o, acc) in out.iter_mut().enumerate() {
                        *acc += cached / age as f32 * ((((5 * k + 3 * o) % 7) as f32 - 3.0) / 10.0);
                    }
                }
            }
        }
        out
    };
    for t in 0..13 {
        let out = tsn.push(&frame(t)).unwrap().to_vec();
        let want = expected(t, 0);
        assert!(
            max_abs_diff(&out, &want) < 1e-5,
            "t={t}: {out:?} vs {want:?}"
        );
        assert_eq!(tsn.filled(), (t + 1).min(w));
        assert_eq!(tsn.output(), out.as_slice());
    }
    tsn.reset();
    assert_eq!(tsn.filled(), 0);
    for t in 20..27 {
        let out = tsn.push(&frame(t)).unwrap().to_vec();
        let want = expected(t, 20);
        assert!(
            max_abs_diff(&out, &want) < 1e-5,
            "after reset t={t}: {out:?} vs {want:?}"
        );
    }
    // A wrong-length frame is an error and leaves the cache as it was.
    let before = expected(27, 20);
    assert!(matches!(
        tsn.push(&[1.0]),
        Err(NetsError::InputLength { .. })
    ));
    let out = tsn.push(&frame(27)).unwrap().to_vec();
    assert!(max_abs_diff(&out, &before) < 1e-5, "{out:?} vs {before:?}");
}

/// A TSN entry of the old whole-window kind (or without a cache) is one clear manifest error.
#[test]
fn tsn_entry_of_another_kind_is_a_clear_error() {
    let text = std::fs::read_to_string(fixtures().join("manifest.json")).unwrap();
    let mut j: serde_json::Value = serde_json::from_str(&text).unwrap();
    j["tsn"]["kind"] = serde_json::json!("window");
    let err = Manifest::parse(&j.to_string(), Path::new("m.json")).unwrap_err();
    assert!(err.to_string().contains("key/value cache"), "{err}");
    j["tsn"]["kind"] = serde_json::json!("kv_cache");
    j["tsn"]["cache"]["slots"] = serde_json::json!(7);
    let err = Manifest::parse(&j.to_string(), Path::new("m.json")).unwrap_err();
    assert!(err.to_string().contains("slots = window - 1 = 4"), "{err}");
}

#[test]
fn missing_model_file_is_one_clear_error() {
    let Some(rt) = runtime_or_skip("missing_model_file_is_one_clear_error") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = edited_manifest(dir.path(), &["lstm_init.onnx"], |_| {});
    let m = Manifest::load(&path).unwrap();
    let err = RecurrentNet::from_manifest(rt, &m, "pose", SessionOptions::default()).unwrap_err();
    let msg = err.to_string();
    println!("missing: {msg}");
    assert!(matches!(err, NetsError::ModelMissing { .. }));
    assert!(
        msg.contains("lstm_step.onnx") && msg.contains("is missing"),
        "{msg}"
    );
    assert!(msg.contains("inputs x[batch, 4] float32"), "{msg}");
}

#[test]
fn corrupt_model_file_is_one_clear_error() {
    let Some(rt) = runtime_or_skip("corrupt_model_file_is_one_clear_error") else {
        return;
    };
    // Checksum in the manifest: caught before ONNX Runtime sees the bytes.
    let dir = tempfile::tempdir().unwrap();
    let path = edited_manifest(dir.path(), &["lstm_init.onnx"], |_| {});
    std::fs::write(
        dir.path().join("lstm_step.onnx"),
        b"this is not an onnx model",
    )
    .unwrap();
    let err = RecurrentNet::from_manifest(
        rt,
        &Manifest::load(&path).unwrap(),
        "pose",
        SessionOptions::default(),
    )
    .unwrap_err();
    let msg = err.to_string();
    println!("corrupt (sha256): {msg}");
    assert!(matches!(err, NetsError::ModelCorrupt { .. }));
    assert!(
        msg.contains("lstm_step.onnx") && msg.contains("sha256"),
        "{msg}"
    );

    // No checksum: ONNX Runtime's parse error, still naming the file and what was expected.
    let dir = tempfile::tempdir().unwrap();
    let path = edited_manifest(dir.path(), &["lstm_init.onnx"], |v| {
        v["nets"][0].as_object_mut().unwrap().remove("sha256");
    });
    let bytes = std::fs::read(fixtures().join("lstm_step.onnx")).unwrap();
    std::fs::write(dir.path().join("lstm_step.onnx"), &bytes[..bytes.len() / 2]).unwrap();
    let err = RecurrentNet::from_manifest(
        rt,
        &Manifest::load(&path).unwrap(),
        "pose",
        SessionOptions::default(),
    )
    .unwrap_err();
    let msg = err.to_string();
    println!("corrupt (truncated): {msg}");
    assert!(matches!(err, NetsError::ModelCorrupt { .. }));
    assert!(
        msg.contains("lstm_step.onnx") && msg.contains("ONNX Runtime cannot load it"),
        "{msg}"
    );
}

#[test]
fn mismatched_model_is_one_clear_error() {
    let Some(rt) = runtime_or_skip("mismatched_model_is_one_clear_error") else {
        return;
    };
    type Edit = Box<dyn FnOnce(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "shape",
            Box::new(|v| v["nets"][0]["inputs"][0]["shape"] = serde_json::json!(["batch", 5])),
            "input `x` has shape [-1, 4]",
        ),
        (
            "name",
            Box::new(|v| v["nets"][0]["inputs"][0]["name"] = serde_json::json!("imu")),
            "no input named `imu`",
        ),
        (
            "hidden",
            Box::new(|v| v["nets"][0]["state"]["hidden"] = serde_json::json!(16)),
            "input `h` has shape [1, -1, 8]",
        ),
        (
            "output",
            Box::new(|v| v["nets"][0]["outputs"][0]["name"] = serde_json::json!("pose")),
            "no output named `pose`",
        ),
    ];
    for (what, edit, needle) in cases {
        let dir = tempfile::tempdir().unwrap();
        let path = edited_manifest(dir.path(), &["lstm_step.onnx", "lstm_init.onnx"], edit);
        let err = RecurrentNet::from_manifest(
            rt,
            &Manifest::load(&path).unwrap(),
            "pose",
            SessionOptions::default(),
        )
        .unwrap_err();
        let msg = err.to_string();
        println!("mismatch ({what}): {msg}");
        assert!(
            matches!(err, NetsError::ModelMismatch { .. }),
            "{what}: {msg}"
        );
        assert!(
            msg.contains("lstm_step.onnx") && msg.contains(needle),
            "{what}: {msg}"
        );
    }
    // The init net is checked too.
    let dir = tempfile::tempdir().unwrap();
    let path = edited_manifest(dir.path(), &["lstm_step.onnx", "lstm_init.onnx"], |v| {
        v["nets"][0]["init"]["inputs"][0]["shape"] = serde_json::json!(["batch", 6]);
    });
    let msg = RecurrentNet::from_manifest(
        rt,
        &Manifest::load(&path).unwrap(),
        "pose",
        SessionOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        msg.contains("lstm_init.onnx") && msg.contains("init_pose"),
        "{msg}"
    );
}

#[test]
fn manifest_format_and_version_are_checked() {
    // No runtime needed.
    let dir = tempfile::tempdir().unwrap();
    let path = edited_manifest(dir.path(), &[], |v| v["version"] = serde_json::json!(2));
    let msg = Manifest::load(&path).unwrap_err().to_string();
    assert!(msg.contains("version 2 is not supported"), "{msg}");
    let path = edited_manifest(dir.path(), &[], |v| {
        v["format"] = serde_json::json!("other")
    });
    assert!(Manifest::load(&path)
        .unwrap_err()
        .to_string()
        .contains("format"));
    let path = edited_manifest(dir.path(), &[], |v| {
        v["nets"][0].as_object_mut().unwrap().remove("state");
    });
    assert!(Manifest::load(&path)
        .unwrap_err()
        .to_string()
        .contains("needs a state"));
    std::fs::write(dir.path().join("bad.json"), "{").unwrap();
    assert!(matches!(
        Manifest::load(&dir.path().join("bad.json")),
        Err(NetsError::Manifest { .. })
    ));
    assert!(Manifest::load(&dir.path().join("absent.json"))
        .unwrap_err()
        .to_string()
        .contains("cannot read"));
    let m = manifest();
    assert!(m.net("nope").unwrap_err().to_string().contains("\"pose\""));
    assert_eq!(m.tsn.as_ref().unwrap().window, 5);
}

/// The training code's manifest schema, when a model directory exists (models/<config>/).
#[test]
fn training_manifests_parse_when_present() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let Ok(dirs) = std::fs::read_dir(&models) else {
        eprintln!("SKIPPED training_manifests_parse_when_present: no models/ directory");
        return;
    };
    let mut n = 0;
    for d in dirs.flatten() {
        let p = d.path().join("manifest.json");
        if p.is_file() {
            let m = Manifest::load(&p).unwrap();
            for net in &m.nets {
                let _ = net.step_spec();
            }
            n += 1;
        }
    }
    eprintln!("parsed {n} manifest(s) under models/");
}

#[test]
fn runtime_is_initialised_once() {
    let Some(a) = runtime_or_skip("runtime_is_initialised_once") else {
        return;
    };
    let b = simucap_nets::runtime(Some(Path::new("/does/not/matter"))).unwrap();
    assert!(
        std::ptr::eq(a, b),
        "a second call must return the same runtime"
    );
    println!(
        "ONNX Runtime from {:?}: {}",
        a.library().source,
        a.library().path.display()
    );
}

/// A stateless net: the init MLP (`lstm_init.onnx`) listed as kind `mlp`; numpy's h, c.
#[test]
fn feedforward_net_runs_the_mlp() {
    let Some(rt) = runtime_or_skip("feedforward_net_runs_the_mlp") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = edited_manifest(dir.path(), &["lstm_init.onnx"], |v| {
        v["nets"] = serde_json::json!([{
            "name": "mlp", "kind": "mlp", "file": "lstm_init.onnx",
            "inputs": [{"name": "init_pose", "shape": ["batch", 5]}],
            "outputs": [{"name": "h", "shape": [1, "batch", 8]}, {"name": "c", "shape": [1, "batch", 8]}]
        }]);
    });
    let m = Manifest::load(&path).unwrap();
    let mut net = FeedForwardNet::from_manifest(rt, &m, "mlp", SessionOptions::default()).unwrap();
    let expect = json("lstm_init.json");
    net.run(&[&floats(&expect, "init_pose")]).unwrap();
    assert!(max_abs_diff(net.output(0), &floats(&expect, "h")) < 1e-5);
    assert!(max_abs_diff(net.output(1), &floats(&expect, "c")) < 1e-5);
    assert!(matches!(
        net.run(&[&[0.0; 4]]),
        Err(NetsError::InputLength { .. })
    ));
    // A recurrent entry is refused.
    assert!(
        FeedForwardNet::from_manifest(rt, &manifest(), "pose", SessionOptions::default()).is_err()
    );
}

#[test]
fn model_set_loads_everything_at_start() {
    let Some(rt) = runtime_or_skip("model_set_loads_everything_at_start") else {
        return;
    };
    let mut set = ModelSet::load(rt, &manifest(), SessionOptions::default()).unwrap();
    assert_eq!(set.nets.len(), 1);
    assert!(set.tsn.is_some());
    match set.net_mut("pose") {
        Some(Net::Recurrent(n)) => n.step(&[&[0.0; 4]]).unwrap(),
        other => panic!("expected the recurrent net, got {other:?}"),
    }
    // One bad file fails the whole set, naming it.
    let dir = tempfile::tempdir().unwrap();
    let path = edited_manifest(dir.path(), &["lstm_step.onnx", "lstm_init.onnx"], |_| {});
    let err = ModelSet::load(
        rt,
        &Manifest::load(&path).unwrap(),
        SessionOptions::default(),
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("tsn_cache_linear.onnx is missing"),
        "{err}"
    );
}
