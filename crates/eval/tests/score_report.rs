#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
//! Scoring and reporting without the networks: a prediction made from the truth itself (every
//! error zero), a known perturbation of it (known errors), and the report folder with its plots.
use glam::{Quat, Vec3};
use simucap_body::{forward_kinematics, Body, Pose};
use simucap_eval::runner::HealthSummary;
use simucap_eval::sequence::global_rotations;
use simucap_eval::source::synthesise;
use simucap_eval::{score, ConfigResult, EvalSequence, Imu, Prediction, Report, SequenceResult};

fn performer_sequence(seed: u64, seconds: f32, height: f32) -> EvalSequence {
    let body = Body::new(height, 23.0 * height * height);
    let poses = simucap_performer::generate(&body, seed, seconds, 60.0);
    synthesise(
        &format!("performer/seed{seed}"),
        "performer",
        "mixed",
        "permissive",
        &body,
        &poses,
        seed,
        Imu::Noisy,
    )
    .unwrap()
}

/// The truth as the pipeline would report it, with `f` applied to each pose first.
fn predict(seq: &EvalSequence, f: &dyn Fn(usize, &Pose) -> Pose) -> Prediction {
    let mut p = Prediction::default();
    for (k, pose) in seq.poses.iter().enumerate() {
        let q = f(k, pose);
        let g = forward_kinematics(&seq.body, &q);
        p.joints.push(g.positions);
        p.rotations.push(global_rotations(&q.local));
        p.root.push(q.root);
        p.contact
            .push(seq.contact[k].map(|c| if c { 0.9 } else { 0.1 }));
    }
    p
}

#[test]
fn the_truth_scores_zero_error() {
    let seq = performer_sequence(11, 8.0, 1.72);
    let m = score(&seq, &predict(&seq, &|_, p| *p)).metrics();
    for (name, v) in [
        ("mpjpe", m.mpjpe_mm),
        ("pa", m.pa_mpjpe_mm),
        ("sip", m.sip_deg),
        ("angular", m.angular_deg),
        ("root-aligned", m.root_aligned_cm),
    ] {
        assert!(v.unwrap() < 1e-3, "{name} = {v:?}");
    }
    assert!(m.drift_percent.unwrap_or(0.0) < 1e-6);
    assert_eq!(m.contact_accuracy, Some(1.0));
    // The truth's own jitter equals the prediction's here, and is not zero (it moves).
    assert!((m.jitter.unwrap() - m.jitter_truth.unwrap()).abs() < 1e-9);
    assert!(m.jitter.unwrap() > 0.0);
    // The floor is the 2nd percentile of the truth's lower foot: at most about 2 % of frames (of
    // the lower foot, so about 1 % of foot samples) are below it (none when the planted feet tie).
    let pf = m.penetration_fraction.unwrap();
    assert!(pf < 0.03, "{pf}");
}

#[test]
fn a_known_perturbation_gives_known_errors() {
    let seq = performer_sequence(12, 6.0, 1.80);
    // A 5 cm sideways offset of the whole body and a 20° extra rotation at the right shoulder.
    let extra = Quat::from_rotation_z(20f32.to_radians());
    let pred = predict(&seq, &|_, p| {
        let mut q = *p;
        q.root += Vec3::new(0.05, 0.0, 0.0);
        q.local[17] *= extra;
        q
    });
    let m = score(&seq, &pred).metrics();
    // SIP: 20° on one of four joints; angular: shoulder, elbow, wrist (→ elbow), hand (→ elbow).
    assert!((m.sip_deg.unwrap() - 5.0).abs() < 1e-3, "{:?}", m.sip_deg);
    assert!((m.angular_deg.unwrap() - 80.0 / 24.0).abs() < 1e-3);
    // The arm's joints move, so global MPJPE is above 50 mm, and PA removes the offset only.
    let mpjpe = m.mpjpe_mm.unwrap();
    assert!(mpjpe > 50.0 && mpjpe < 120.0, "{mpjpe}");
    assert!(
        m.pa_mpjpe_mm.unwrap() < mpjpe - 30.0,
        "{:?} vs {mpjpe}",
        m.pa_mpjpe_mm
    );
    assert!(m.root_aligned_cm.unwrap() > 0.5);
    // A constant offset does not drift.
    assert!(m.drift_percent.unwrap_or(0.0) < 1e-3);
}

fn config_result(name: &str, seqs: &[EvalSequence], lift: f32) -> ConfigResult {
    let mut pooled = simucap_eval::Scores::default();
    let mut sequences = Vec::new();
    for s in seqs {
        let pred = predict(s, &|k, p| {
            let mut q = *p;
            q.root.y += lift * (k as f32 / 60.0).sin();
            q.local[16] *= Quat::from_rotation_x(lift * 3.0);
            q
        });
        let sc = score(s, &pred);
        pooled.merge(&sc);
        sequences.push(SequenceResult {
            name: s.name.clone(),
            source: s.source.clone(),
            activity: s.activity.clone(),
            licence_class: s.licence_class.clone(),
            frames: s.frames(),
            metrics: sc.metrics(),
            health: HealthSummary::default(),
            step_ns: 1000 * s.frames() as u64,
            error: None,
            mpjpe_over_time_mm: (0..s.frames())
                .map(|k| {
                    simucap_eval::metrics::mpjpe_mm(&pred.joints[k..=k], &s.joints[k..=k])
                        .value()
                        .unwrap() as f32
                })
                .collect(),
            root_aligned_over_time_cm: vec![1.0; s.frames()],
            physics_root: pred.root.clone(),
            scores: sc,
        });
    }
    let frames: usize = seqs.iter().map(EvalSequence::frames).sum();
    ConfigResult {
        config: name.into(),
        models_version: "test".into(),
        workers: 1,
        frames: frames as u64,
        wall_s: 1.0,
        frames_per_s: frames as f64,
        mean_step_us: 1.0,
        overall: pooled.metrics(),
        health: HealthSummary::default(),
        failed_sequences: 0,
        sequences,
        scores: pooled,
    }
}

/// Pixels of exactly `rgb` in a PNG file.
fn count_pixels(path: &std::path::Path, rgb: [u8; 3]) -> usize {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    assert!(ch >= 3, "{:?}", info.color_type);
    buf[..info.buffer_size()]
        .chunks_exact(ch)
        .filter(|p| p[..3] == rgb)
        .count()
}

#[test]
fn report_folder_has_markdown_json_and_plots_of_the_data() {
    let seqs = vec![
        performer_sequence(21, 5.0, 1.65),
        performer_sequence(22, 7.0, 1.85),
    ];
    let a = config_result("alpha", &seqs, 0.02);
    let b = config_result("beta", &seqs, 0.10);
    let data = simucap_eval::DataDescription {
        kind: "test".into(),
        path: "memory".into(),
        split: "test".into(),
        imu: "noisy".into(),
        noise_seed: Some(0),
        sequences: 2,
        frames: seqs.iter().map(EvalSequence::frames).sum(),
        minutes: 0.2,
        failures: vec![],
    };
    let report = Report::new(data, 60.0, vec![a.clone(), b.clone()], vec![]);
    let table = report.table_text();
    assert!(table.contains("MPJPE mm") && table.contains("alpha") && table.contains("beta"));
    let mpjpe_a = format!("{:.2}", a.overall.mpjpe_mm.unwrap());
    assert!(table.contains(&mpjpe_a), "{table}");

    let dir = tempfile::tempdir().unwrap();
    let files = report.write(dir.path()).unwrap();
    assert_eq!(files.len(), 6, "{files:?}");
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(md.contains("per_joint_angular.png") && md.contains("performer/seed22"));
    assert!(md.contains(&mpjpe_a));
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    let got = js["configs"][1]["overall"]["sip_deg"].as_f64().unwrap();
    assert!((got - b.overall.sip_deg.unwrap()).abs() < 1e-9);
    assert_eq!(js["configs"][0]["sequences"].as_array().unwrap().len(), 2);

    // The bars are drawn from the data: beta's errors are larger, so its colour (the second of
    // the palette) covers more pixels than alpha's (the first).
    let bars = dir.path().join("per_joint_angular.png");
    let (pa, pb) = (
        count_pixels(&bars, [31, 119, 180]),
        count_pixels(&bars, [255, 127, 14]),
    );
    assert!(pa > 50 && pb > 2 * pa, "alpha {pa} px, beta {pb} px");
    let over_time = dir.path().join("error_over_time.png");
    assert!(count_pixels(&over_time, [255, 127, 14]) > 200);
}
