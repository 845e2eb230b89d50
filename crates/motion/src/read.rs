//! Reading a file into text, gunzipping transparently when it starts with the gzip magic bytes
//! `1f 8b` (RFC 1952 §2.3.1), whatever its name.
use crate::ImportError;
use flate2::read::MultiGzDecoder;
use std::io::Read;
use std::path::Path;

/// True when `bytes` start with the gzip magic number.
pub fn is_gzip(bytes: &[u8]) -> bool {
    bytes.len() >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b
}

/// The bytes of `path`, decompressed if gzip.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, ImportError> {
    let io = |source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let raw = std::fs::read(path).map_err(io)?;
    if is_gzip(&raw) {
        let mut out = Vec::with_capacity(raw.len() * 4);
        MultiGzDecoder::new(raw.as_slice())
            .read_to_end(&mut out)
            .map_err(io)?;
        Ok(out)
    } else {
        Ok(raw)
    }
}

/// The text of `path` (UTF-8; decompressed if gzip).
pub fn read_text(path: &Path) -> Result<String, ImportError> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| ImportError::invalid(path, format!("not UTF-8 text: {e}")))
}
