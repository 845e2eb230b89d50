//! IMU synthesis for simucap: clean readings from motion, a seeded noise model fitted to a real
//! sensor (BROAD), and foot-contact labels.
//!
//! ```text
//! synthesize(body, poses, fps)          => Vec<ImuFrame>   clean: ori, free_acc, raw_acc, gyro (Sensor order)
//! StreamingSynth::push(pose)            => Option<ImuFrame> same frames, n frames late (live simulated device)
//! NoiseModel::default().apply(f, fps, seed) => Vec<ImuFrame> as a real device would report them
//! contact_labels(body, poses, fps)      => Vec<[bool; 2]>  [left, right] foot contact
//! validate::*                           BROAD validation (alignment, Wahba fit, metrics)
//! ```
//!
//! ```
//! use simucap_body::{Body, Pose, Vec3};
//! use simucap_imusim::{contact_labels, synthesize, NoiseModel, StreamingSynth};
//!
//! let body = Body::default();
//! let poses: Vec<Pose> = (0..120).map(|k| Pose::rest(Vec3::new(0.0, 1.0, 0.01 * k as f32))).collect();
//! let clean = synthesize(&body, &poses, 60.0);
//! let noisy = NoiseModel::default().apply(&clean, 60.0, 42);
//! let contacts = contact_labels(&body, &poses, 60.0);
//! assert_eq!((clean.len(), noisy.len(), contacts.len()), (120, 120, 120));
//! // At rest the accelerometer reads +9.81 m/s² along the sensor's up axis.
//! assert!((clean[60].raw_acc[0].y - 9.81).abs() < 1e-3);
//!
//! // Streaming: frame t is emitted when pose t + 4 arrives.
//! let mut s = StreamingSynth::new(body.clone(), 60.0);
//! let mut out: Vec<_> = poses.iter().filter_map(|p| s.push(p)).collect();
//! out.extend(s.finish());
//! assert_eq!(out, clean);
//! ```
//!
//! See `synth` for the maths (TransPose appendix C second difference), `noise` for the error model,
//! `contact` for the contact rule, and the README for the measured gap to a real sensor.
#![forbid(unsafe_code)]

pub mod contact;
pub mod noise;
pub mod synth;

pub use contact::{contact_labels, contact_labels_with, ContactConfig, Floor};
pub use noise::{NoiseModel, NoiseState};
pub use synth::{
    synthesize, synthesize_with, ImuFrame, StreamingSynth, SynthConfig, GRAVITY, N_AT_60HZ, UP,
};
pub mod validate;
