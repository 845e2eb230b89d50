//! Criterion micro-benchmarks of the dynamics algorithms on simucap's default body (1.75 m, 70 kg),
//! at one random configuration (seeded). Compare with Pinocchio on the same model with
//! `benches/dynamics_vs_pinocchio.sh` (runs this, then `benches/reference/pinocchio_bench.py`).
#![allow(clippy::unwrap_used)] // tests may unwrap (developers' guide)
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use simucap_body::Body;
use simucap_dynamics::{
    aba, crba, forward_kinematics, forward_kinematics_v, frame_classical_acceleration,
    frame_jacobian, nonlinear_effects, point_jacobian, rnea, Data, Joint, Model, NB, NQ, NV,
};

/// SplitMix64 (Steele et al. 2014): a seeded, dependency-free generator for reproducible draws.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

fn draw(rng: &mut Rng) -> ([f64; NQ], [f64; NV], [f64; NV]) {
    let mut q = [0.0; NQ];
    for b in 0..NB {
        let i = simucap_dynamics::idx_q(b) + if b == 0 { 3 } else { 0 };
        let mut n = 0.0;
        for k in 0..4 {
            q[i + k] = rng.next();
            n += q[i + k] * q[i + k];
        }
        for k in 0..4 {
            q[i + k] /= n.sqrt();
        }
    }
    q[1] = 1.0;
    let mut v = [0.0; NV];
    let mut a = [0.0; NV];
    for k in 0..NV {
        v[k] = rng.next() * 2.0;
        a[k] = rng.next() * 5.0;
    }
    (q, v, a)
}

fn bench(c: &mut Criterion) {
    let model = Model::from_body(&Body::default());
    let mut data = Data::new(&model);
    let (q, v, a) = draw(&mut Rng(7));
    let tau = *rnea(&model, &mut data, &q, &v, &a);
    let mut g = c.benchmark_group("dynamics");
    g.bench_function("rnea", |b| {
        b.iter(|| {
            rnea(
                &model,
                &mut data,
                black_box(&q),
                black_box(&v),
                black_box(&a),
            )[0]
        })
    });
    g.bench_function("nle", |b| {
        b.iter(|| nonlinear_effects(&model, &mut data, black_box(&q), black_box(&v))[0])
    });
    g.bench_function("crba", |b| {
        b.iter(|| crba(&model, &mut data, black_box(&q))[0][0])
    });
    g.bench_function("aba", |b| {
        b.iter(|| {
            aba(
                &model,
                &mut data,
                black_box(&q),
                black_box(&v),
                black_box(&tau),
            )[0]
        })
    });
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut data, black_box(&q));
            data.o_mi[NB - 1].trans.x
        })
    });
    let mut j6 = [[0.0; NV]; 6];
    forward_kinematics(&model, &mut data, &q);
    g.bench_function("frame_jacobian_foot", |b| {
        b.iter(|| {
            frame_jacobian(
                &model,
                &data,
                Joint::LFoot,
                black_box(glam::DVec3::new(0.0, -0.05, 0.05)),
                &mut j6,
            );
            j6[0][0]
        })
    });
    // Four contact points per foot, the physics optimiser's case (FIELD.md: PIP's 0.2 m square).
    let mut j3 = [[0.0; NV]; 3];
    g.bench_function("point_jacobians_8_contacts", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for foot in [Joint::LFoot, Joint::RFoot] {
                for (x, z) in [(-0.1, -0.1), (-0.1, 0.1), (0.1, -0.1), (0.1, 0.1)] {
                    point_jacobian(
                        &model,
                        &data,
                        foot,
                        black_box(glam::DVec3::new(x, -0.05, z)),
                        &mut j3,
                    );
                    s += j3[1][0];
                }
            }
            s
        })
    });
    g.bench_function("fk_v_and_jdot_v_foot", |b| {
        b.iter(|| {
            forward_kinematics_v(&model, &mut data, black_box(&q), black_box(&v));
            frame_classical_acceleration(&data, Joint::LFoot, glam::DVec3::ZERO)
                .lin
                .y
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
