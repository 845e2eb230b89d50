//! simucap's body model (core crate: no IO, UI or network dependencies).
//!
//! # Conventions (named once here; every other crate uses them)
//!
//! - World frame: **y-up, right-handed, metres** (the glTF convention). In the rest pose the body
//!   faces **+z**, its left side is **+x**.
//! - Rotations are unit quaternions ([`glam::Quat`], Hamilton product, active). A joint's *local*
//!   rotation maps vectors from the joint's frame into its parent's frame; a *global* rotation maps
//!   them into the world frame. In the rest (T-)pose every local rotation is the identity, so every
//!   joint frame is aligned with the world.
//! - Joints use SMPL's 24-joint topology and names ([`Joint`]), with our own offsets (SMPL itself is
//!   not redistributable).
//! - Sensor order: [`Sensor`] — the paper's order `[pelvis, left lower leg, right lower leg, head,
//!   left forearm, right forearm]`. Other orders (TransPose/PIP, device body sites) are converted at
//!   the edges.
#![forbid(unsafe_code)]

pub use glam::{Quat, Vec3};

mod build;
pub mod horn;
mod inertia;
mod skeleton;
pub use build::{
    default_sensor_sites, BodyError, FootContacts, Measurements, Proportions, FOOT_LENGTH_RATIO,
    HAND_FOREARM_RATIO, HEEL_FRACTION, PROPORTIONS,
};
pub use horn::horn_rotation;
pub use inertia::{
    DeLevaSegment, DeLevaTable, Sex, DE_LEVA_FEMALE, DE_LEVA_MALE, LEAF_MASS, LEAF_RADIUS,
};
pub use skeleton::*;
