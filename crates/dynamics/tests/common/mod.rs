//! Shared test helpers: a seeded generator and random configurations.
#![allow(dead_code)]
use simucap_dynamics::{idx_q, NB, NQ, NV};

/// SplitMix64 (Steele, Lea and Flood 2014): seeded, reproducible, dependency-free.
pub struct Rng(pub u64);

impl Rng {
    pub fn u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    pub fn sym(&mut self) -> f64 {
        (self.u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    /// A random unit quaternion (x, y, z, w), uniform on S³ (rejection from the 4-cube).
    pub fn quat(&mut self) -> [f64; 4] {
        loop {
            let c = [self.sym(), self.sym(), self.sym(), self.sym()];
            let n2: f64 = c.iter().map(|x| x * x).sum();
            if n2 > 1e-6 && n2 <= 1.0 {
                let n = n2.sqrt();
                return c.map(|x| x / n);
            }
        }
    }

    /// A random configuration: root within a few metres, every rotation uniform.
    pub fn q(&mut self) -> [f64; NQ] {
        let mut q = [0.0; NQ];
        q[0] = 2.0 * self.sym();
        q[1] = 1.0 + 0.5 * self.sym();
        q[2] = 2.0 * self.sym();
        for b in 0..NB {
            let i = idx_q(b) + if b == 0 { 3 } else { 0 };
            q[i..i + 4].copy_from_slice(&self.quat());
        }
        q
    }

    /// A random tangent vector with entries in [-scale, scale].
    pub fn v(&mut self, scale: f64) -> [f64; NV] {
        let mut v = [0.0; NV];
        for x in v.iter_mut() {
            *x = scale * self.sym();
        }
        v
    }
}

/// ‖x − r‖∞ / ‖r‖∞ (‖r‖∞ floored at `floor` so that an all-zero reference compares absolutely).
pub fn rel_err(x: &[f64], r: &[f64], floor: f64) -> f64 {
    assert_eq!(x.len(), r.len());
    let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(floor);
    x.iter()
        .zip(r)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        / scale
}
