//! Short-loop timing of the dynamics algorithms, the scheme `benches/reference/pinocchio_bench.*`
//! use for Pinocchio: REPEAT loops of NUMBER calls at one seeded random configuration, median of
//! the per-call loop means. Loops are short (tens of µs) so that on a busy machine most of them
//! run without being preempted, and the median ignores those that were.
//! `cargo run --release -p simucap-dynamics --example timing [REPEAT] [NUMBER]`; prints
//! `name median_us` lines.
use glam::DVec3;
use simucap_body::Body;
use simucap_dynamics::*;
use std::hint::black_box;
use std::time::Instant;

/// SplitMix64 (Steele et al. 2014), in [-1, 1).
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

fn median_us(repeat: usize, number: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..repeat)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..number {
                f();
            }
            t0.elapsed().as_secs_f64() * 1e6 / number as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() {
    let mut args = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse::<usize>().ok());
    let repeat = args.next().unwrap_or(2001).max(1);
    let number = args.next().unwrap_or(50).max(1);
    let model = Model::from_body(&Body::default());
    let mut data = Data::new(&model);
    let mut rng = Rng(7);
    let mut q = [0.0; NQ];
    for x in q.iter_mut() {
        *x = rng.next();
    }
    normalize(&mut q);
    q[1] = 1.0;
    let (mut v, mut a) = ([0.0; NV], [0.0; NV]);
    for k in 0..NV {
        v[k] = 2.0 * rng.next();
        a[k] = 5.0 * rng.next();
    }
    let tau = *rnea(&model, &mut data, &q, &v, &a);
    let foot = DVec3::new(0.0, -0.05, 0.05);
    let mut jac = [[0.0; NV]; 6];
    let rows: [(&str, f64); 7] = [
        (
            "rnea",
            median_us(repeat, number, || {
                black_box(rnea(&model, &mut data, black_box(&q), &v, &a));
            }),
        ),
        (
            "nle",
            median_us(repeat, number, || {
                black_box(nonlinear_effects(&model, &mut data, black_box(&q), &v));
            }),
        ),
        (
            "crba",
            median_us(repeat, number, || {
                black_box(crba(&model, &mut data, black_box(&q)));
            }),
        ),
        (
            "aba",
            median_us(repeat, number, || {
                black_box(aba(&model, &mut data, black_box(&q), &v, &tau));
            }),
        ),
        (
            "forward_kinematics",
            median_us(repeat, number, || {
                forward_kinematics(&model, &mut data, black_box(&q));
                black_box(&data.o_mi);
            }),
        ),
        (
            "fk_frame_jacobian_foot",
            median_us(repeat, number, || {
                forward_kinematics(&model, &mut data, black_box(&q));
                frame_jacobian(&model, &data, Joint::LFoot, black_box(foot), &mut jac);
                black_box(&jac);
            }),
        ),
        ("frame_jacobian_foot", {
            forward_kinematics(&model, &mut data, &q);
            median_us(repeat, number, || {
                frame_jacobian(&model, &data, Joint::LFoot, black_box(foot), &mut jac);
                black_box(&jac);
            })
        }),
    ];
    for (name, us) in rows {
        println!("{name} {us:.4}");
    }
}
