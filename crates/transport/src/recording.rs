//! Recordings: an append-only file of every frame received, with host timestamps
//! (format: `firmware-protocol/RECORDING.md`).
//!
//! What is stored is what the link delivered, not what the decoder made of it: each record holds the
//! bytes between two 0x00 delimiters, still COBS-encoded, whether or not they decode. Replaying a
//! recording through the stream decoder therefore reproduces the live session exactly, CRC errors,
//! gaps and duplicates included, and the file does not depend on the decoder's version.
//!
//! Robustness: the header and every record carry a CRC-32C, and each record is written with one
//! `write` call as soon as its delimiter arrives, so a writer that is killed leaves at most one torn
//! record at the end. The reader returns every complete record and reports the torn tail
//! ([`TornTail`]) instead of failing. A damaged record *followed by more data* is not a torn write
//! and is reported as an error ([`RecordingError::CorruptRecord`]).
use std::io::{self, BufRead, Read, Write};

use crate::Chunk;

/// The first eight bytes of every recording.
pub const MAGIC: [u8; 8] = *b"SIMUCREC";
/// The version of this file format (not of the wire protocol).
pub const FORMAT_VERSION: u16 = 1;
/// Fixed part of the header: magic, format version, protocol version, flags, start time, info length.
pub const HEADER_FIXED_LEN: usize = 22;
/// Longest device-info text, bytes.
pub const MAX_INFO_LEN: usize = 4096;
/// Fixed part of a record: time (8), length (2), kind (1); the CRC (4) follows the data.
pub const RECORD_FIXED_LEN: usize = 11;
/// Longest record payload; a longer run of bytes without a delimiter is split into several records.
pub const MAX_RECORD_LEN: usize = 4096;

const CRC32C: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISCSI);

/// Record kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum RecordKind {
    /// Bytes that were followed by a 0x00 delimiter on the link (a frame; the delimiter is not stored).
    Frame = 0,
    /// Bytes not (yet) followed by a delimiter: the stream ended, or a run longer than
    /// [`MAX_RECORD_LEN`] was split.
    Partial = 1,
}

/// The recording's header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingHeader {
    /// Format version ([`FORMAT_VERSION`] when written by this crate).
    pub format_version: u16,
    /// The wire protocol's major version the recorder expected.
    pub protocol_version: u8,
    /// Host wall-clock time when recording started: microseconds since the Unix epoch (0 = unknown).
    pub host_start_unix_us: u64,
    /// What is known about the device and link, as UTF-8 `key=value` lines (e.g. `source=serial`,
    /// `path=/dev/ttyACM0`, `baud=115200`, `usb=1209:0001`, `product=...`). May be empty.
    pub device_info: String,
}

impl RecordingHeader {
    /// A header for a new recording.
    pub fn new(host_start_unix_us: u64, device_info: impl Into<String>) -> Self {
        RecordingHeader {
            format_version: FORMAT_VERSION,
            protocol_version: simucap_wire::PROTOCOL_VERSION,
            host_start_unix_us,
            device_info: device_info.into(),
        }
    }

    /// The header's bytes (see RECORDING.md §2).
    pub fn to_bytes(&self) -> Result<Vec<u8>, RecordingError> {
        let info = self.device_info.as_bytes();
        if info.len() > MAX_INFO_LEN {
            return Err(RecordingError::InfoTooLong(info.len()));
        }
        let mut b = Vec::with_capacity(HEADER_FIXED_LEN + info.len() + 4);
        b.extend_from_slice(&MAGIC);
        b.extend_from_slice(&self.format_version.to_le_bytes());
        b.push(self.protocol_version);
        b.push(0); // flags, reserved
        b.extend_from_slice(&self.host_start_unix_us.to_le_bytes());
        b.extend_from_slice(&(info.len() as u16).to_le_bytes());
        b.extend_from_slice(info);
        let crc = CRC32C.checksum(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        Ok(b)
    }
}

/// One record: bytes received and when.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Record {
    /// Host time of arrival, microseconds since the recording started.
    pub t_us: u64,
    /// Frame or partial.
    pub kind: RecordKind,
    /// The bytes as received (COBS-encoded, without the delimiter).
    pub bytes: Vec<u8>,
}

impl Record {
    /// The bytes to feed a stream decoder: the stored bytes plus the delimiter for a frame.
    pub fn stream_bytes(&self) -> Vec<u8> {
        let mut v = self.bytes.clone();
        if self.kind == RecordKind::Frame {
            v.push(0);
        }
        v
    }

    /// The record's bytes in the file (RECORDING.md §3).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(RECORD_FIXED_LEN + self.bytes.len() + 4);
        b.extend_from_slice(&self.t_us.to_le_bytes());
        b.extend_from_slice(&(self.bytes.len() as u16).to_le_bytes());
        b.push(self.kind as u8);
        b.extend_from_slice(&self.bytes);
        let crc = CRC32C.checksum(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }
}

/// A torn last record: where it starts and how many bytes of it are there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TornTail {
    /// File offset of the torn record.
    pub offset: u64,
    /// Bytes present from that offset to the end of the file.
    pub len: u64,
}

/// Errors reading or writing a recording.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordingError {
    /// An I/O error.
    #[error("{0}")]
    Io(#[from] io::Error),
    /// The file does not start with [`MAGIC`].
    #[error("not a simucap recording (bad magic)")]
    BadMagic,
    /// A format version this reader does not know.
    #[error(
        "unsupported recording format version {0} (this build reads version {FORMAT_VERSION})"
    )]
    UnsupportedVersion(u16),
    /// The file ends inside the header.
    #[error("recording header is incomplete ({0} bytes)")]
    TornHeader(usize),
    /// The header's CRC does not match.
    #[error("recording header is damaged (CRC mismatch)")]
    HeaderCrc,
    /// The device info is longer than [`MAX_INFO_LEN`].
    #[error("device info too long ({0} bytes, at most {MAX_INFO_LEN})")]
    InfoTooLong(usize),
    /// A record that is followed by more data does not check out.
    #[error("damaged record at byte {offset} ({reason})")]
    CorruptRecord {
        /// File offset of the record.
        offset: u64,
        /// What is wrong with it.
        reason: &'static str,
    },
}

/// Appends records to a recording. Every record goes out with one `write_all` as soon as it is
/// complete, so killing the writer tears at most the last record.
#[derive(Debug)]
pub struct RecordingWriter<W: Write> {
    out: W,
    /// Bytes after the last delimiter.
    partial: Vec<u8>,
    partial_t_us: u64,
    records: u64,
    bytes_written: u64,
}

impl<W: Write> RecordingWriter<W> {
    /// Writes the header and returns the writer.
    pub fn new(mut out: W, header: &RecordingHeader) -> Result<Self, RecordingError> {
        let h = header.to_bytes()?;
        out.write_all(&h)?;
        out.flush()?;
        Ok(RecordingWriter {
            out,
            partial: Vec::new(),
            partial_t_us: 0,
            records: 0,
            bytes_written: h.len() as u64,
        })
    }

    /// Records the bytes of one received chunk (`t_us` relative to the start of the recording).
    /// The chunk is split at delimiters; empty frames (back-to-back delimiters) are not stored.
    pub fn push(&mut self, t_us: u64, bytes: &[u8]) -> Result<(), RecordingError> {
        for &b in bytes {
            if b == 0 {
                if !self.partial.is_empty() {
                    let data = std::mem::take(&mut self.partial);
                    self.write_record(&Record {
                        t_us,
                        kind: RecordKind::Frame,
                        bytes: data,
                    })?;
                }
            } else {
                if self.partial.is_empty() {
                    self.partial_t_us = t_us;
                }
                self.partial.push(b);
                if self.partial.len() == MAX_RECORD_LEN {
                    let data = std::mem::take(&mut self.partial);
                    self.write_record(&Record {
                        t_us,
                        kind: RecordKind::Partial,
                        bytes: data,
                    })?;
                }
            }
        }
        Ok(())
    }

    /// Records a [`Chunk`] whose time is on the same time line as `start_us` (the recording's start).
    pub fn push_chunk(&mut self, chunk: &Chunk, start_us: u64) -> Result<(), RecordingError> {
        self.push(chunk.t_us.saturating_sub(start_us), &chunk.bytes)
    }

    /// Appends one record.
    pub fn write_record(&mut self, record: &Record) -> Result<(), RecordingError> {
        let b = record.to_bytes();
        self.out.write_all(&b)?;
        self.records += 1;
        self.bytes_written += b.len() as u64;
        Ok(())
    }

    /// Flushes the output (a `BufWriter`'s buffer reaches the file).
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        Ok(self.out.flush()?)
    }

    /// Records written so far.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Bytes written so far (header included).
    pub fn bytes_written(&self) -> u64 {
        self.bytes_written
    }

    /// Stores bytes still waiting for a delimiter as a partial record, flushes, returns the output.
    pub fn finish(mut self) -> Result<W, RecordingError> {
        if !self.partial.is_empty() {
            let data = std::mem::take(&mut self.partial);
            let t = self.partial_t_us;
            self.write_record(&Record {
                t_us: t,
                kind: RecordKind::Partial,
                bytes: data,
            })?;
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Reads a recording record by record.
#[derive(Debug)]
pub struct RecordingReader<R: BufRead> {
    input: R,
    header: RecordingHeader,
    offset: u64,
    torn: Option<TornTail>,
    done: bool,
}

/// Reads until `buf` is full or the input ends; returns how many bytes were read.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    let mut a = [0u8; 2];
    if let Some(s) = b.get(at..at + 2) {
        a.copy_from_slice(s);
    }
    u16::from_le_bytes(a)
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut a = [0u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        a.copy_from_slice(s);
    }
    u32::from_le_bytes(a)
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    if let Some(s) = b.get(at..at + 8) {
        a.copy_from_slice(s);
    }
    u64::from_le_bytes(a)
}

impl<R: BufRead> RecordingReader<R> {
    /// Reads and checks the header.
    pub fn new(mut input: R) -> Result<Self, RecordingError> {
        let mut fixed = [0u8; HEADER_FIXED_LEN];
        let n = read_full(&mut input, &mut fixed)?;
        if n >= MAGIC.len() && fixed[..MAGIC.len()] != MAGIC {
            return Err(RecordingError::BadMagic);
        }
        if n < HEADER_FIXED_LEN {
            if fixed[..n.min(MAGIC.len())] != MAGIC[..n.min(MAGIC.len())] {
                return Err(RecordingError::BadMagic);
            }
            return Err(RecordingError::TornHeader(n));
        }
        let format_version = u16_at(&fixed, 8);
        if format_version != FORMAT_VERSION {
            return Err(RecordingError::UnsupportedVersion(format_version));
        }
        let info_len = u16_at(&fixed, 20) as usize;
        if info_len > MAX_INFO_LEN {
            return Err(RecordingError::InfoTooLong(info_len));
        }
        let mut rest = vec![0u8; info_len + 4];
        let m = read_full(&mut input, &mut rest)?;
        if m < rest.len() {
            return Err(RecordingError::TornHeader(n + m));
        }
        let mut crc = CRC32C.digest();
        crc.update(&fixed);
        crc.update(&rest[..info_len]);
        if crc.finalize() != u32_at(&rest, info_len) {
            return Err(RecordingError::HeaderCrc);
        }
        let header = RecordingHeader {
            format_version,
            protocol_version: fixed[10],
            host_start_unix_us: u64_at(&fixed, 12),
            device_info: String::from_utf8_lossy(&rest[..info_len]).into_owned(),
        };
        Ok(RecordingReader {
            input,
            header,
            offset: (HEADER_FIXED_LEN + info_len + 4) as u64,
            torn: None,
            done: false,
        })
    }

    /// The header.
    pub fn header(&self) -> &RecordingHeader {
        &self.header
    }

    /// The torn last record, once the reader has reached it (`None` if the file ended cleanly).
    pub fn torn_tail(&self) -> Option<TornTail> {
        self.torn
    }

    /// File offset of the next record.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    fn at_eof(&mut self) -> io::Result<bool> {
        Ok(self.input.fill_buf()?.is_empty())
    }

    /// The next record; `Ok(None)` at the end of the file (clean, or a torn tail: see [`Self::torn_tail`]).
    pub fn next_record(&mut self) -> Result<Option<Record>, RecordingError> {
        if self.done {
            return Ok(None);
        }
        let start = self.offset;
        let mut fixed = [0u8; RECORD_FIXED_LEN];
        let n = read_full(&mut self.input, &mut fixed)?;
        if n == 0 {
            self.done = true;
            return Ok(None);
        }
        if n < RECORD_FIXED_LEN {
            return self.torn(start, n as u64);
        }
        let len = u16_at(&fixed, 8) as usize;
        let kind = match fixed[10] {
            0 => Some(RecordKind::Frame),
            1 => Some(RecordKind::Partial),
            _ => None,
        };
        let mut rest = vec![0u8; len + 4];
        let m = read_full(&mut self.input, &mut rest)?;
        if m < rest.len() {
            return self.torn(start, (n + m) as u64);
        }
        let mut crc = CRC32C.digest();
        crc.update(&fixed);
        crc.update(&rest[..len]);
        let bad = if crc.finalize() != u32_at(&rest, len) {
            Some("CRC mismatch")
        } else if len == 0 || len > MAX_RECORD_LEN {
            Some("bad length")
        } else if kind.is_none() {
            Some("unknown record kind")
        } else {
            None
        };
        let total = (n + m) as u64;
        if let Some(reason) = bad {
            // A damaged record that ends the file is a torn write (e.g. a file system that extended
            // the file before the data reached it); one followed by more data is corruption.
            if self.at_eof()? {
                return self.torn(start, total);
            }
            self.done = true;
            return Err(RecordingError::CorruptRecord {
                offset: start,
                reason,
            });
        }
        self.offset += total;
        rest.truncate(len);
        Ok(Some(Record {
            t_us: u64_at(&fixed, 0),
            kind: kind.unwrap_or(RecordKind::Partial),
            bytes: rest,
        }))
    }

    fn torn(&mut self, offset: u64, len: u64) -> Result<Option<Record>, RecordingError> {
        self.torn = Some(TornTail { offset, len });
        self.done = true;
        Ok(None)
    }

    /// Reads every remaining record.
    pub fn read_all(&mut self) -> Result<Vec<Record>, RecordingError> {
        let mut v = Vec::new();
        while let Some(r) = self.next_record()? {
            v.push(r);
        }
        Ok(v)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod tests {
    use super::*;

    fn sample_file() -> (Vec<u8>, Vec<Record>) {
        let header = RecordingHeader::new(1_700_000_000_000_000, "source=test\nname=unit");
        let mut w = RecordingWriter::new(Vec::new(), &header).unwrap();
        // Frames split across chunks, an empty frame, and a trailing partial.
        w.push(10, &[5, 1, 2, 3, 4, 0, 3, 9]).unwrap();
        w.push(20, &[9, 0, 0, 2, 7, 0]).unwrap();
        w.push(30, &[1, 1, 1]).unwrap();
        let file = w.finish().unwrap();
        let expected = vec![
            Record {
                t_us: 10,
                kind: RecordKind::Frame,
                bytes: vec![5, 1, 2, 3, 4],
            },
            Record {
                t_us: 20,
                kind: RecordKind::Frame,
                bytes: vec![3, 9, 9],
            },
            Record {
                t_us: 20,
                kind: RecordKind::Frame,
                bytes: vec![2, 7],
            },
            Record {
                t_us: 30,
                kind: RecordKind::Partial,
                bytes: vec![1, 1, 1],
            },
        ];
        (file, expected)
    }

    #[test]
    fn round_trip() {
        let (file, expected) = sample_file();
        let mut r = RecordingReader::new(&file[..]).unwrap();
        assert_eq!(r.header().device_info, "source=test\nname=unit");
        assert_eq!(r.header().host_start_unix_us, 1_700_000_000_000_000);
        assert_eq!(r.header().protocol_version, simucap_wire::PROTOCOL_VERSION);
        assert_eq!(r.read_all().unwrap(), expected);
        assert_eq!(r.torn_tail(), None);
    }

    #[test]
    fn truncation_at_every_offset_of_the_last_record_keeps_earlier_records() {
        let (file, expected) = sample_file();
        let last_len = expected.last().unwrap().to_bytes().len();
        let last_start = file.len() - last_len;
        for cut in last_start..file.len() {
            let mut r = RecordingReader::new(&file[..cut]).unwrap();
            let got = r.read_all().unwrap();
            assert_eq!(got, expected[..expected.len() - 1], "cut at {cut}");
            if cut == last_start {
                assert_eq!(
                    r.torn_tail(),
                    None,
                    "cut at a record boundary is a clean end"
                );
            } else {
                let t = r.torn_tail().unwrap();
                assert_eq!(t.offset, last_start as u64);
                assert_eq!(t.len, (cut - last_start) as u64);
            }
        }
    }

    #[test]
    fn truncation_anywhere_never_errors_after_the_header() {
        let (file, expected) = sample_file();
        let header_len = RecordingHeader::new(0, "source=test\nname=unit")
            .to_bytes()
            .unwrap()
            .len();
        for cut in 0..file.len() {
            match RecordingReader::new(&file[..cut]) {
                Ok(mut r) => {
                    assert!(cut >= header_len);
                    let got = r.read_all().unwrap();
                    assert!(got.len() <= expected.len());
                    assert_eq!(got[..], expected[..got.len()]);
                }
                Err(e) => {
                    assert!(cut < header_len, "cut {cut}: {e}");
                    assert!(matches!(e, RecordingError::TornHeader(_)), "{e}");
                }
            }
        }
    }

    #[test]
    fn a_zeroed_tail_is_torn_and_a_damaged_middle_record_is_an_error() {
        let (mut file, expected) = sample_file();
        let last_len = expected.last().unwrap().to_bytes().len();
        let n = file.len();
        // Zeros where the last record's data should be (length field intact).
        for b in &mut file[n - last_len + RECORD_FIXED_LEN..] {
            *b = 0;
        }
        let mut r = RecordingReader::new(&file[..]).unwrap();
        assert_eq!(r.read_all().unwrap().len(), expected.len() - 1);
        assert!(r.torn_tail().is_some());

        let (mut file, _) = sample_file();
        let first = RecordingHeader::new(0, "source=test\nname=unit")
            .to_bytes()
            .unwrap()
            .len();
        file[first + RECORD_FIXED_LEN] ^= 0x40;
        let mut r = RecordingReader::new(&file[..]).unwrap();
        assert!(matches!(
            r.next_record(),
            Err(RecordingError::CorruptRecord { .. })
        ));
    }

    #[test]
    fn header_bytes_match_recording_md() {
        let h = RecordingHeader::new(1_700_000_000_000_000, "")
            .to_bytes()
            .unwrap();
        let want = [
            0x53, 0x49, 0x4D, 0x55, 0x43, 0x52, 0x45, 0x43, 0x01, 0x00, 0x01, 0x00, 0x00, 0x40,
            0x1E, 0x18, 0x24, 0x0A, 0x06, 0x00, 0x00, 0x00, 0x1F, 0xCA, 0x3C, 0xDC,
        ];
        assert_eq!(h, want);
        let r = Record {
            t_us: 1,
            kind: RecordKind::Frame,
            bytes: vec![2, 9],
        }
        .to_bytes();
        assert_eq!(r.len(), RECORD_FIXED_LEN + 2 + 4);
        assert_eq!(&r[..11], &[1, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0]);
    }

    #[test]
    fn bad_headers() {
        assert!(matches!(
            RecordingReader::new(&b"NOTAREC0123456789012345678"[..]),
            Err(RecordingError::BadMagic)
        ));
        let (mut file, _) = sample_file();
        file[12] ^= 1;
        assert!(matches!(
            RecordingReader::new(&file[..]),
            Err(RecordingError::HeaderCrc)
        ));
        let (mut file, _) = sample_file();
        file[8] = 9;
        assert!(matches!(
            RecordingReader::new(&file[..]),
            Err(RecordingError::UnsupportedVersion(9))
        ));
    }

    #[test]
    fn long_runs_without_delimiter_are_split() {
        let mut w = RecordingWriter::new(Vec::new(), &RecordingHeader::new(0, "")).unwrap();
        w.push(1, &vec![7u8; MAX_RECORD_LEN + 10]).unwrap();
        w.push(2, &[0]).unwrap();
        let file = w.finish().unwrap();
        let recs = RecordingReader::new(&file[..]).unwrap().read_all().unwrap();
        assert_eq!(recs.len(), 2);
        assert_eq!(recs[0].kind, RecordKind::Partial);
        assert_eq!(recs[0].bytes.len(), MAX_RECORD_LEN);
        assert_eq!(recs[1].kind, RecordKind::Frame);
        assert_eq!(recs[1].bytes.len(), 10);
        let stream: Vec<u8> = recs.iter().flat_map(|r| r.stream_bytes()).collect();
        assert_eq!(stream.len(), MAX_RECORD_LEN + 11);
    }
}
