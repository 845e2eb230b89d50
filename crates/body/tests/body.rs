//! Body model checks: geometry, inertial parameters against de Leva's table (and the shared JSON
//! copy of it when present), measurements.
#![allow(clippy::unwrap_used)] // tests may unwrap (developers guide)

use simucap_body::*;

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn total_mass_is_body_mass_for_both_sexes() {
    for sex in [Sex::Male, Sex::Female] {
        for (h, m) in [(1.55, 48.0), (1.75, 70.0), (1.95, 105.0)] {
            let b = Body::with_sex(h, m, sex).unwrap();
            let total: f32 = b.segments.iter().map(|s| s.mass).sum();
            // de Leva's fractions sum to 1 within the table's rounding (male 1.0000, female 1.0000).
            assert!(close(total, m, 1e-3 * m), "{sex:?} {h} {m}: {total}");
        }
    }
}

#[test]
fn inertia_tensors_are_symmetric_positive_definite() {
    let b = Body::default();
    for (j, s) in b.segments.iter().enumerate() {
        let i = s.inertia;
        let a = i.to_cols_array_2d();
        for r in 0..3 {
            for c in 0..3 {
                assert!(close(a[r][c], a[c][r], 1e-9), "joint {j} not symmetric");
            }
        }
        // Sylvester's criterion.
        let m1 = a[0][0];
        let m2 = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        assert!(
            m1 > 0.0 && m2 > 0.0 && i.determinant() > 0.0,
            "joint {j} ({}) not positive definite: {i:?}",
            Joint::ALL[j].name()
        );
        assert!(s.mass > 0.0);
    }
}

#[test]
fn segment_values_follow_de_leva() {
    let b = Body::new(1.80, 80.0);
    let t = DE_LEVA_MALE;
    let seg = |j: Joint| b.segments[j.index()];
    // Thigh: mass fraction, CoM 40.95 % down the hip → knee line, longitudinal moment about y.
    let thigh = seg(Joint::LHip);
    let len = b.offsets[Joint::LKnee.index()].length();
    assert!(close(thigh.mass, t.thigh.mass * 80.0, 1e-4));
    assert!(
        close(thigh.com.y, -t.thigh.com * len, 1e-4),
        "{}",
        thigh.com
    );
    assert!(close(
        thigh.inertia.y_axis.y,
        thigh.mass * (t.thigh.r_gyr[2] * len).powi(2),
        1e-6
    ));
    // Forearm along +x in the T-pose: longitudinal moment about x.
    let fa = seg(Joint::LElbow);
    let l = b.offsets[Joint::LWrist.index()].length();
    assert!(close(
        fa.inertia.x_axis.x,
        fa.mass * (t.forearm.r_gyr[2] * l).powi(2),
        1e-7
    ));
    // The trunk pieces sum to de Leva's trunk mass.
    let trunk: f32 = [Joint::Pelvis, Joint::Spine1, Joint::Spine2, Joint::Spine3]
        .iter()
        .map(|j| seg(*j).mass)
        .sum();
    assert!(
        close(trunk + 2.0 * LEAF_MASS, t.trunk.mass * 80.0, 1e-3),
        "{trunk}"
    );
    // Whole-body CoM is near the pelvis, a little above it (about 55-58 % of the height).
    let rest = b.rest_positions();
    let com: Vec3 = b
        .segments
        .iter()
        .zip(rest.iter())
        .map(|(s, p)| (*p + s.com) * s.mass)
        .sum::<Vec3>()
        / 80.0;
    assert!(
        com.y > 0.52 * 1.8 && com.y < 0.60 * 1.8 && com.x.abs() < 1e-4,
        "{com}"
    );
}

#[test]
fn de_leva_constants_match_the_shared_json() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/body/de_leva_1996_table4.json");
    let p = std::env::var_os("SIMUCAP_DATA")
        .map(|d| std::path::PathBuf::from(d).join("body/de_leva_1996_table4.json"))
        .unwrap_or(p);
    let Ok(text) = std::fs::read_to_string(&p) else {
        eprintln!("SKIP: {} not found (set SIMUCAP_DATA)", p.display());
        return;
    };
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (sex, table) in [("male", DE_LEVA_MALE), ("female", DE_LEVA_FEMALE)] {
        for (name, row) in table.rows() {
            let r = &v[sex][name];
            let f = |x: &serde_json::Value| x.as_f64().unwrap() as f32;
            let json_mass = f(&r["mass"]);
            assert!(
                close(row.mass, json_mass, 1e-6),
                "{sex} {name} mass {} vs {json_mass}",
                row.mass
            );
            assert!(close(row.com, f(&r["com"]), 1e-6), "{sex} {name} com");
            for k in 0..3 {
                assert!(
                    close(row.r_gyr[k], f(&r["r_gyr"][k]), 1e-6),
                    "{sex} {name} r_gyr[{k}]"
                );
            }
        }
    }
}

#[test]
fn feet_stand_on_the_floor_at_rest() {
    for h in [1.6, 1.75, 1.9] {
        let b = Body::new(h, 70.0);
        let rest = b.rest_positions();
        let g = forward_kinematics(&b, &Pose::rest(b.offsets[0]));
        for (i, (ankle, toe)) in [(Joint::LAnkle, Joint::LFoot), (Joint::RAnkle, Joint::RFoot)]
            .into_iter()
            .enumerate()
        {
            let a = rest[ankle.index()];
            assert!(
                close(a.y, b.ankle_height(), 1e-6) && a.y > 0.06 && a.y < 0.13,
                "ankle at {}",
                a.y
            );
            assert!(rest[toe.index()].y > 0.0 && rest[toe.index()].y < 0.04);
            let c = b.foot_contact_points()[i];
            for p in [c.heel, c.toe] {
                assert!(close(
                    (g.positions[ankle.index()] + p).y,
                    b.sole_height(),
                    1e-5
                ));
            }
            assert!(c.heel.z < 0.0 && c.toe.z > rest[toe.index()].z - a.z);
        }
        // Head joint below the vertex, above the shoulders.
        assert!(rest[Joint::Head.index()].y < h && rest[Joint::Head.index()].y > 0.85 * h);
        assert!(close(b.leg_length(), rest[Joint::LHip.index()].y, 1e-5));
    }
}

#[test]
fn measurements_override_lengths_and_keep_feet_on_the_floor() {
    let m = Measurements {
        height: 1.7,
        mass: 65.0,
        sex: Sex::Female,
        thigh: Some(0.45),
        shank: Some(0.40),
        forearm: Some(0.25),
        ..Default::default()
    };
    let b = Body::from_measurements(&m).unwrap();
    assert!(close(b.offsets[Joint::LKnee.index()].length(), 0.45, 1e-5));
    assert!(close(b.offsets[Joint::RAnkle.index()].length(), 0.40, 1e-5));
    assert!(close(b.offsets[Joint::LWrist.index()].length(), 0.25, 1e-5));
    assert!(close(
        b.offsets[Joint::LHand.index()].length(),
        0.25 * HAND_FOREARM_RATIO,
        1e-5
    ));
    assert!(close(
        b.rest_positions()[Joint::LAnkle.index()].y,
        1.7 * PROPORTIONS.ankle_height,
        1e-5
    ));
    assert_eq!(b.sex, Sex::Female);
    assert!(Body::from_measurements(&Measurements {
        height: -1.0,
        mass: 60.0,
        ..Default::default()
    })
    .is_err());
    assert!(Body::from_measurements(&Measurements {
        height: 1.7,
        mass: 60.0,
        thigh: Some(f32::NAN),
        ..Default::default()
    })
    .is_err());
    let e = Body::from_measurements(&Measurements {
        height: 1.0,
        mass: 60.0,
        thigh: Some(0.6),
        shank: Some(0.6),
        ..Default::default()
    });
    assert!(matches!(e, Err(BodyError::Inconsistent { .. })), "{e:?}");
}

#[test]
fn new_matches_from_measurements_and_scales() {
    let a = Body::new(1.75, 70.0);
    let b = Body::from_measurements(&Measurements {
        height: 1.75,
        mass: 70.0,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(a, b);
    let c = Body::new(3.5, 70.0);
    assert!(close(
        c.offsets[4].length(),
        2.0 * a.offsets[4].length(),
        1e-5
    ));
    // Garbage in, a usable body out (Body::new never panics).
    let d = Body::new(f32::NAN, -3.0);
    assert!(d.height > 0.0 && d.mass > 0.0);
}
