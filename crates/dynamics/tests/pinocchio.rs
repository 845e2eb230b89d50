//! simucap-dynamics against Pinocchio 4.1 on the same model (exported as JSON, rebuilt in
//! Pinocchio in depth-first order by `benches/reference/pinocchio_model.py`), on random draws.
//!
//! Interpreter: `$SIMUCAP_PYTHON`, else `<workspace>/.venv/bin/python`, else `python3`. Without
//! Pinocchio the test skips with a message, except when `CI` is set: then it fails.
#![allow(clippy::unwrap_used)] // tests may unwrap (developers' guide)
mod common;

use common::{rel_err, Rng};
use glam::DVec3;
use serde_json::{json, Value};
use simucap_body::Body;
use simucap_dynamics::*;
use std::path::PathBuf;
use std::process::Command;

const DRAWS: usize = 40;

/// Tolerance for every algorithm: 1e-9 relative (‖ours − Pinocchio‖∞ / ‖Pinocchio‖∞).
/// Reasoning: both sides compute the same quantities in f64 (unit roundoff 1.1e-16) with different
/// but backward-stable operation orders; the deepest chain is 7 joints, each step a handful of
/// 3×3 products, so the accumulated rounding is a few hundred ulps of the largest term (~1e-13
/// relative), and M's conditioning (light hands next to a heavy trunk, cond(M) ~ 1e5-1e6) amplifies
/// ABA's error to at most ~1e-10. 1e-9 leaves that margin while any modelling slip (a wrong frame,
/// a missing term, a mis-ordered block) shows up at 1e-3 or more.
const TOL: f64 = 1e-9;

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("SIMUCAP_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = workspace_root().join(".venv/bin/python");
    if venv.exists() {
        return venv;
    }
    PathBuf::from("python3")
}

/// Skip (or fail in CI) when the reference is unavailable.
fn unavailable(why: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("Pinocchio reference unavailable in CI: {why} (pip install pin into the venv, or set SIMUCAP_PYTHON)");
    }
    eprintln!("SKIPPED pinocchio comparison: {why} (pip install pin, or set SIMUCAP_PYTHON)");
}

fn vec(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn mat(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().flat_map(vec).collect()
}

#[test]
fn matches_pinocchio_on_random_draws() {
    let model = Model::from_body(&Body::default());
    let mut data = Data::new(&model);
    let mut rng = Rng(0x5EED_D1A0);
    // Contact-like points on the feet, hands, head, and a point on the pelvis.
    let points: Vec<(Joint, DVec3)> = vec![
        (Joint::LFoot, DVec3::new(0.1, -0.05, 0.1)),
        (Joint::RFoot, DVec3::new(-0.1, -0.05, -0.1)),
        (Joint::LAnkle, DVec3::new(0.0, -0.08, 0.15)),
        (Joint::LHand, DVec3::new(0.05, 0.0, 0.0)),
        (Joint::Head, DVec3::new(0.0, 0.1, 0.05)),
        (Joint::Pelvis, DVec3::new(0.02, -0.03, 0.04)),
    ];
    let mut draws = Vec::new();
    for _ in 0..DRAWS {
        let q = rng.q();
        let v = rng.v(2.0);
        let a = rng.v(5.0);
        let tau = rng.v(50.0);
        let q1 = rng.q();
        draws.push((q, v, a, tau, q1));
    }
    let model_json: Value = serde_json::from_str(&model.description_json()).unwrap();
    let input = json!({
        "model": model_json,
        "points": points.iter().map(|(b, o)| json!({"body": b.index(), "offset": [o.x, o.y, o.z]})).collect::<Vec<_>>(),
        "draws": draws.iter().map(|(q, v, a, tau, q1)| json!({"q": q.to_vec(), "v": v.to_vec(), "a": a.to_vec(), "tau": tau.to_vec(), "q1": q1.to_vec()})).collect::<Vec<_>>(),
    });
    let dir = std::env::temp_dir().join(format!("simucap-dynamics-pin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (inp, outp) = (dir.join("in.json"), dir.join("out.json"));
    std::fs::write(&inp, serde_json::to_string(&input).unwrap()).unwrap();
    let script = workspace_root().join("benches/reference/pinocchio_check.py");
    let py = python();
    let status = match Command::new(&py).arg(&script).arg(&inp).arg(&outp).status() {
        Ok(s) => s,
        Err(e) => return unavailable(&format!("cannot run {}: {e}", py.display())),
    };
    if status.code() == Some(3) {
        return unavailable(&format!("{} cannot import pinocchio", py.display()));
    }
    assert!(status.success(), "pinocchio_check.py failed: {status}");
    let out: Value = serde_json::from_str(&std::fs::read_to_string(&outp).unwrap()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let results = out["results"].as_array().unwrap();
    assert_eq!(results.len(), DRAWS);

    let names = [
        "rnea",
        "nle",
        "crba (M)",
        "aba",
        "placements",
        "jacobians",
        "classical acc",
        "jdot v",
        "com",
        "jcom",
        "integrate",
        "difference",
    ];
    let mut worst = [0.0f64; 12];
    let mut j6 = [[0.0; NV]; 6];
    let mut j3 = [[0.0; NV]; 3];
    for ((q, v, a, tau, q1), r) in draws.iter().zip(results) {
        let mut e = [0.0f64; 12];
        e[0] = rel_err(rnea(&model, &mut data, q, v, a), &vec(&r["rnea"]), 0.0);
        e[1] = rel_err(
            nonlinear_effects(&model, &mut data, q, v),
            &vec(&r["nle"]),
            0.0,
        );
        let m: Vec<f64> = crba(&model, &mut data, q)
            .iter()
            .flatten()
            .copied()
            .collect();
        e[2] = rel_err(&m, &mat(&r["M"]), 0.0);
        e[3] = rel_err(aba(&model, &mut data, q, v, tau), &vec(&r["aba"]), 0.0);
        forward_kinematics_va(&model, &mut data, q, v, a);
        let pl: Vec<f64> = data.o_mi.iter().flat_map(|x| x.trans.to_array()).collect();
        e[4] = rel_err(&pl, &mat(&r["placements"]), 0.0);
        for (k, (body, off)) in points.iter().enumerate() {
            frame_jacobian(&model, &data, *body, *off, &mut j6);
            let ours: Vec<f64> = j6.iter().flatten().copied().collect();
            e[5] = e[5].max(rel_err(&ours, &mat(&r["jacobians"][k]), 0.0));
            // The linear rows of the frame Jacobian are the point Jacobian.
            point_jacobian(&model, &data, *body, *off, &mut j3);
            assert_eq!(&j3[..], &j6[..3]);
            let acc = frame_classical_acceleration(&data, *body, *off);
            let ours = [acc.lin.to_array(), acc.ang.to_array()].concat();
            e[6] = e[6].max(rel_err(&ours, &vec(&r["acc"][k]), 0.0));
        }
        forward_kinematics_v(&model, &mut data, q, v);
        for (k, (body, off)) in points.iter().enumerate() {
            let acc = frame_classical_acceleration(&data, *body, *off);
            let ours = [acc.lin.to_array(), acc.ang.to_array()].concat();
            e[7] = e[7].max(rel_err(&ours, &vec(&r["jdotv"][k]), 0.0));
        }
        forward_kinematics(&model, &mut data, q);
        let com = jacobian_center_of_mass(&model, &mut data, &mut j3);
        e[8] = rel_err(&com.to_array(), &vec(&r["com"]), 0.0);
        let ours: Vec<f64> = j3.iter().flatten().copied().collect();
        e[9] = rel_err(&ours, &mat(&r["jcom"]), 0.0);
        let mut qi = [0.0; NQ];
        integrate(q, v, &mut qi);
        e[10] = rel_err(&qi, &vec(&r["integrate"]), 0.0);
        let mut d = [0.0; NV];
        difference(q, q1, &mut d);
        e[11] = rel_err(&d, &vec(&r["difference"]), 0.0);
        for k in 0..12 {
            worst[k] = worst[k].max(e[k]);
        }
    }
    println!(
        "max relative error vs Pinocchio {} over {DRAWS} draws:",
        out["pinocchio_version"]
    );
    for (n, w) in names.iter().zip(worst) {
        println!("  {n:<14} {w:.2e}");
    }
    for (n, w) in names.iter().zip(worst) {
        assert!(
            w < TOL,
            "{n}: relative error {w:e} vs Pinocchio exceeds {TOL:e}"
        );
    }
}
