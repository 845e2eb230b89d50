//! The crate's one error type (thiserror; every variant names the file or tensor it is about).
use std::path::PathBuf;

/// What the install hint says, in one place (the library-not-found message and the docs use it).
pub const INSTALL_HINT: &str = "install the ONNX Runtime Python wheel into the project's venv: \
`python3 -m venv .venv && .venv/bin/pip install onnxruntime==1.31.1` (it ships \
onnxruntime/capi/libonnxruntime.so.1.31.1), or set ORT_DYLIB_PATH to a libonnxruntime.so >= 1.31";

/// Everything that can go wrong while finding ONNX Runtime, loading models or running them.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NetsError {
    /// No ONNX Runtime library was found by any step of the search order.
    #[error("ONNX Runtime library not found; searched: {searched}. To fix: {hint}")]
    LibraryNotFound {
        /// Every place looked at, in order.
        searched: String,
        /// [`INSTALL_HINT`].
        hint: &'static str,
    },
    /// A library path was named explicitly (option or `ORT_DYLIB_PATH`) but no file is there.
    #[error("ONNX Runtime library {path} (from {source_name}) does not exist. To fix: {hint}")]
    LibraryMissing {
        path: PathBuf,
        source_name: &'static str,
        hint: &'static str,
    },
    /// The file exists but could not be loaded (not a library, wrong version, ...).
    #[error("could not load ONNX Runtime from {path}: {message}")]
    LibraryLoad { path: PathBuf, message: String },
    /// A manifest could not be read or does not follow the schema.
    #[error("manifest {path}: {message}")]
    Manifest { path: PathBuf, message: String },
    /// A model file named by the manifest (or the caller) does not exist.
    #[error("model file {path} is missing; expected an ONNX model with {expected}")]
    ModelMissing { path: PathBuf, expected: String },
    /// A model file exists but is not a loadable ONNX model (or its checksum differs).
    #[error("model file {path} is corrupt: {message}; expected an ONNX model with {expected}")]
    ModelCorrupt {
        path: PathBuf,
        message: String,
        expected: String,
    },
    /// A model file loads but its inputs / outputs differ from what the manifest says.
    #[error("model file {path} does not match its manifest: {problem}; expected {expected}")]
    ModelMismatch {
        path: PathBuf,
        problem: String,
        expected: String,
    },
    /// The caller passed a tensor of the wrong length.
    #[error("{net}: input `{input}` has {got} values, expected {expected}")]
    InputLength {
        net: String,
        input: String,
        got: usize,
        expected: usize,
    },
    /// The caller passed the wrong number of input tensors.
    #[error("{net}: got {got} input tensors, expected {expected} ({names})")]
    InputCount {
        net: String,
        got: usize,
        expected: usize,
        names: String,
    },
    /// ONNX Runtime reported an error at run time.
    #[error("{context}: ONNX Runtime error: {message}")]
    Runtime { context: String, message: String },
}

impl NetsError {
    pub(crate) fn runtime(context: impl Into<String>, e: impl std::fmt::Display) -> Self {
        NetsError::Runtime {
            context: context.into(),
            message: e.to_string(),
        }
    }
}
