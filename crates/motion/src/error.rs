//! Errors of the importers and the retargeter: every one names the file and, for parse errors,
//! the line (1-based).
use std::path::PathBuf;

/// Why a clip could not be imported or retargeted.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImportError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}: {msg}")]
    Parse {
        path: PathBuf,
        line: usize,
        msg: String,
    },
    #[error("{path}: {msg}")]
    Invalid { path: PathBuf, msg: String },
    #[error("{path}: unsupported format ({msg})")]
    Unsupported { path: PathBuf, msg: String },
    #[error("{path}: cannot retarget: {msg}")]
    Retarget { path: PathBuf, msg: String },
}

impl ImportError {
    pub(crate) fn parse(path: &std::path::Path, line: usize, msg: impl Into<String>) -> Self {
        ImportError::Parse {
            path: path.to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
    pub(crate) fn invalid(path: &std::path::Path, msg: impl Into<String>) -> Self {
        ImportError::Invalid {
            path: path.to_path_buf(),
            msg: msg.into(),
        }
    }
}
