//! Segment masses, centres of mass and inertias from de Leva P. (1996), "Adjustments to
//! Zatsiorsky-Seluyanov's segment inertia parameters", J. Biomech. 29(9):1223-1230, Table 4 (male).
//!
//! PROVISIONAL mapping of de Leva's segments onto our 24 joint frames; refined with the body-model
//! work (sex-specific tables, trunk split over the spine joints).
use crate::{Segment, NUM_JOINTS, PARENTS};
use glam::Vec3;

/// (mass fraction, CoM fraction from proximal end, radii of gyration [sagittal, transverse, longitudinal]).
struct DeLeva {
    mass: f32,
    com: f32,
    r_gyr: [f32; 3],
}

const HEAD: DeLeva = DeLeva { mass: 0.0694, com: 0.5002, r_gyr: [0.303, 0.315, 0.261] };
const TRUNK: DeLeva = DeLeva { mass: 0.4346, com: 0.5138, r_gyr: [0.328, 0.306, 0.169] };
const UPPER_ARM: DeLeva = DeLeva { mass: 0.0271, com: 0.5772, r_gyr: [0.285, 0.269, 0.158] };
const FOREARM: DeLeva = DeLeva { mass: 0.0162, com: 0.4574, r_gyr: [0.276, 0.265, 0.121] };
const HAND: DeLeva = DeLeva { mass: 0.0061, com: 0.7900, r_gyr: [0.628, 0.513, 0.401] };
const THIGH: DeLeva = DeLeva { mass: 0.1416, com: 0.4095, r_gyr: [0.329, 0.329, 0.149] };
const SHANK: DeLeva = DeLeva { mass: 0.0433, com: 0.4459, r_gyr: [0.255, 0.249, 0.103] };
const FOOT: DeLeva = DeLeva { mass: 0.0137, com: 0.4415, r_gyr: [0.257, 0.245, 0.124] };

/// Segment of joint `j`: the rigid body between joint `j` and its (first) child, with the
/// proportion of de Leva's segment it carries.
pub(crate) fn segments(offsets: &[Vec3; NUM_JOINTS], body_mass: f32) -> [Segment; NUM_JOINTS] {
    // Child used as the distal end of each joint's segment (None: a leaf or a tiny segment).
    let mut child = [None::<usize>; NUM_JOINTS];
    for j in (1..NUM_JOINTS).rev() {
        if let Some(p) = PARENTS[j] {
            child[p] = Some(j);
        }
    }
    // pelvis → spine1 child is overridden below (the spine carries the trunk).
    let table: [(Option<&DeLeva>, f32); NUM_JOINTS] = [
        (Some(&TRUNK), 0.25), // pelvis
        (Some(&THIGH), 1.0),  // L_hip (thigh)
        (Some(&THIGH), 1.0),
        (Some(&TRUNK), 0.20), // spine1
        (Some(&SHANK), 1.0),  // L_knee (shank)
        (Some(&SHANK), 1.0),
        (Some(&TRUNK), 0.20), // spine2
        (Some(&FOOT), 1.0),   // L_ankle (foot)
        (Some(&FOOT), 1.0),
        (Some(&TRUNK), 0.25), // spine3
        (None, 0.0),          // L_foot (toes: part of the foot)
        (None, 0.0),
        (Some(&TRUNK), 0.0), // neck (massless placeholder filled below)
        (Some(&TRUNK), 0.05), // L_collar
        (Some(&TRUNK), 0.05),
        (Some(&HEAD), 1.0),
        (Some(&UPPER_ARM), 1.0),
        (Some(&UPPER_ARM), 1.0),
        (Some(&FOREARM), 1.0),
        (Some(&FOREARM), 1.0),
        (Some(&HAND), 1.0),
        (Some(&HAND), 1.0),
        (None, 0.0),
        (None, 0.0),
    ];
    let mut out = [Segment { mass: 0.0, com: Vec3::ZERO, inertia: Vec3::ZERO }; NUM_JOINTS];
    for j in 0..NUM_JOINTS {
        let (Some(d), share) = table[j] else {
            // Small leaf: 1 g point-like mass keeps the mass matrix positive definite.
            out[j] = Segment { mass: 0.001, com: Vec3::ZERO, inertia: Vec3::splat(1e-6) };
            continue;
        };
        let axis = match child[j] {
            Some(c) if j != 0 => offsets[c],
            _ => offsets[3] * 2.0, // pelvis: upwards along the spine
        };
        let axis = if j == 15 { Vec3::new(0.0, 0.22, 0.0) * (offsets[3].length() / 0.10) } else { axis };
        let len = axis.length().max(1e-3);
        let mass = (d.mass * share).max(0.002) * body_mass;
        let com = axis * d.com;
        // Longitudinal radius about the segment axis, the two others transverse.
        let r_long = d.r_gyr[2] * len;
        let r_tr = 0.5 * (d.r_gyr[0] + d.r_gyr[1]) * len;
        let dir = axis / len;
        // Principal moments in the joint frame, approximating the segment axis by the dominant
        // world axis of the rest pose.
        let a = dir.abs();
        let mut inertia = Vec3::splat(mass * r_tr * r_tr);
        let k = if a.x >= a.y && a.x >= a.z { 0 } else if a.y >= a.z { 1 } else { 2 };
        inertia[k] = mass * r_long * r_long;
        out[j] = Segment { mass, com, inertia };
    }
    out[12] = Segment { mass: 0.01 * body_mass, com: offsets[15] * 0.5, inertia: Vec3::splat(1e-4) };
    out
}
