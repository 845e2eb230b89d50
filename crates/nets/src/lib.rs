//! simucap's network runner: ONNX models exported by `models/training` run through ONNX Runtime.
//!
//! - [`runtime`] finds `libonnxruntime.so` (explicit path, `ORT_DYLIB_PATH`, the project's `.venv`,
//!   `python3`'s onnxruntime package — see [`library`]) and initialises ONNX Runtime once per
//!   process; a missing library is one clear error saying what to install, never a panic.
//! - [`ModelSet::load`] loads every model of a configuration at start.
//! - [`Manifest`] reads `manifest.json` (format `simucap-models`, version 1) and [`Model::load`]
//!   checks every model file against it (names, float32, shapes, sha256) before anything runs.
//! - [`RecurrentNet`] runs a single-step recurrent graph `x.., h, c -> y.., h_out, c_out` with its
//!   state kept across frames in double-buffered, preallocated tensors, and its learnable
//!   initialisation (an init graph run once); [`TsnRunner`] runs the TSN one frame at a time with
//!   a ring-buffer key/value cache of the last W - 1 frames; [`FeedForwardNet`] runs a stateless per-frame net
//!   (manifest kind `mlp`, e.g. the GFE).
//!
//! Why `ort` with `load-dynamic`: ort's default features download a prebuilt library at build time,
//! which fails offline; the PyPI wheel's library is the one the training code tests against, so
//! Rust and Python run the same ONNX Runtime build (STACK.md).
//!
//! Layer 0: depends on nothing of ours. No per-frame allocation in our code after construction
//! (see [`recurrent`] for what `ort` itself still allocates).
#![deny(unsafe_code)]

mod error;
pub mod feedforward;
pub mod library;
pub mod manifest;
mod model;
pub mod recurrent;
mod set;
pub mod tsn;

pub use error::{NetsError, INSTALL_HINT};
pub use feedforward::FeedForwardNet;
pub use library::{runtime, runtime_with, FoundLibrary, LibrarySearch, LibrarySource, Runtime};
pub use manifest::{CacheSpec, Dim, Manifest, ModelSpec, NetEntry, TensorSpec, TsnEntry};
pub use model::{Model, Output, SessionOptions};
pub use recurrent::RecurrentNet;
pub use set::{ModelSet, Net};
pub use tsn::TsnRunner;
