//! Streaming decoder for COBS byte streams (SPEC §5.1, §8, §10), in the style of postcard's
//! `CobsAccumulator`: [`StreamDecoder::feed`] consumes bytes up to the next event and says what
//! happened; [`StreamDecoder::push`] runs it over a whole chunk.
//!
//! Fixed memory (one encoded-frame buffer of [`MAX_ENCODED_LEN`] bytes and one reusable
//! [`Message`]), no allocation, no panics on any input, any chunking. After an error it discards
//! until the next 0x00 and resynchronises there.

use crate::frame::{FramePacket, HEADER_LEN};
use crate::{cobs, msg_type, Error, Message, MAX_ENCODED_LEN, MAX_FRAME_LEN};

/// How a frame's sequence number relates to the previous one (SPEC §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SeqOrder {
    /// First frame since `new`/`reset`, or a Hello (which restarts accounting, SPEC §8).
    First,
    /// `seq == last + 1`.
    InOrder,
    /// `lost` frames are missing before this one (1..=32767).
    Gap {
        /// Frames lost.
        lost: u16,
    },
    /// Late or reordered (older than expected, not a duplicate); `last` is unchanged.
    Reordered,
}

/// What the decoder found.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Event<'a> {
    /// A frame with a valid CRC, version and payload (unknown types included, as
    /// `Message::Unknown`).
    Frame {
        /// Header sequence number.
        seq: u16,
        /// The message (borrowed from the decoder until the next call).
        message: &'a Message,
        /// Decoded frame length (header + payload + CRC); payload length = raw_len - 8.
        raw_len: usize,
        /// Sequence accounting for this frame.
        order: SeqOrder,
    },
    /// A frame whose seq equals the previous one: dropped (SPEC §8).
    Duplicate {
        /// Its sequence number.
        seq: u16,
    },
    /// A bad frame, skipped (the decoder resynchronises at the next 0x00).
    Error(Error),
}

/// Counters since `new`/`reset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StreamStats {
    /// Bytes fed.
    pub bytes: u64,
    /// Frames delivered as [`Event::Frame`] (including unknown types).
    pub frames: u64,
    /// Frames with a bad CRC.
    pub crc_errors: u64,
    /// Frames with malformed COBS.
    pub cobs_errors: u64,
    /// Frames longer than the maximum.
    pub oversize: u64,
    /// Frames shorter than header + CRC.
    pub short_frames: u64,
    /// Known types with a payload shorter than their fixed part.
    pub truncated: u64,
    /// Frames with a field out of range.
    pub invalid: u64,
    /// Frames with a version byte other than 1.
    pub unsupported_version: u64,
    /// Frames of an unknown type (also counted in `frames`).
    pub unknown_types: u64,
    /// Frames lost according to sequence gaps (sum of `lost`).
    pub lost: u64,
    /// Number of gaps.
    pub gap_events: u64,
    /// Duplicate frames dropped.
    pub duplicates: u64,
    /// Late / reordered frames (delivered).
    pub reordered: u64,
    /// Empty frames (back-to-back 0x00), ignored.
    pub empty_frames: u64,
}

impl StreamStats {
    /// Total of all error counters (frames skipped as bad).
    pub fn errors(&self) -> u64 {
        self.crc_errors
            + self.cobs_errors
            + self.oversize
            + self.short_frames
            + self.truncated
            + self.invalid
            + self.unsupported_version
    }

    fn count(&mut self, e: Error) {
        match e {
            Error::Crc => self.crc_errors += 1,
            Error::Cobs => self.cobs_errors += 1,
            Error::Oversize => self.oversize += 1,
            Error::ShortFrame => self.short_frames += 1,
            Error::Truncated => self.truncated += 1,
            Error::UnsupportedVersion => self.unsupported_version += 1,
            _ => self.invalid += 1,
        }
    }
}

/// What one [`StreamDecoder::push`] call did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PushSummary {
    /// Frames delivered.
    pub frames: usize,
    /// Bad frames skipped.
    pub errors: usize,
    /// Duplicates dropped.
    pub duplicates: usize,
}

/// The streaming decoder. About 1.7 KiB; keep one per byte stream.
#[derive(Debug, Clone)]
pub struct StreamDecoder {
    buf: [u8; MAX_ENCODED_LEN],
    len: usize,
    discarding: bool,
    message: Message,
    last_seq: Option<u16>,
    stats: StreamStats,
}

impl Default for StreamDecoder {
    fn default() -> Self {
        Self::new()
    }
}

/// Bytes of encoded frame the buffer holds (the delimiter is not stored).
const CAP: usize = MAX_ENCODED_LEN - 1;

impl StreamDecoder {
    /// A decoder at the start of a stream.
    pub fn new() -> Self {
        Self {
            buf: [0; MAX_ENCODED_LEN],
            len: 0,
            discarding: false,
            message: Message::Unknown { msg_type: 0 },
            last_seq: None,
            stats: StreamStats::default(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> &StreamStats {
        &self.stats
    }

    /// Forget partial data, sequence state and counters.
    pub fn reset(&mut self) {
        self.len = 0;
        self.discarding = false;
        self.last_seq = None;
        self.stats = StreamStats::default();
    }

    /// Forget only the sequence state (the next frame is `SeqOrder::First`), e.g. on reconnect.
    pub fn reset_seq(&mut self) {
        self.last_seq = None;
    }

    /// Feed bytes, feeding on until something happens: returns the event (if any) and the bytes
    /// not consumed yet. `(None, [])` means all bytes were consumed and a frame is in progress.
    pub fn feed<'c>(&mut self, chunk: &'c [u8]) -> (Option<Event<'_>>, &'c [u8]) {
        let Some(pos) = chunk.iter().position(|&b| b == 0) else {
            self.stats.bytes += chunk.len() as u64;
            let overflow = self.accumulate(chunk);
            return (overflow.map(Event::Error), &[]);
        };
        let (data, rest) = chunk.split_at(pos);
        let rest = rest.get(1..).unwrap_or(&[]);
        self.stats.bytes += pos as u64 + 1;
        // Delimiter reached: finish the frame in progress.
        if self.discarding {
            self.discarding = false;
            self.len = 0;
            return (None, rest);
        }
        let decoded = if self.len == 0 {
            if data.is_empty() {
                self.stats.empty_frames += 1;
                return (None, rest);
            }
            if data.len() > CAP {
                Err(Error::Oversize)
            } else {
                // Fast path: the whole frame is in this chunk; decode straight from it.
                cobs::decode(data, &mut self.buf).map_err(|_| Error::Cobs)
            }
        } else {
            let r = self.accumulate(data);
            let n = self.len;
            self.len = 0;
            self.discarding = false;
            match r {
                // Overflow on the last piece of the frame: report it; the delimiter ends it.
                Some(e) => return (Some(Event::Error(e)), rest),
                None => cobs::decode_in_place(self.buf.get_mut(..n).unwrap_or(&mut []))
                    .map_err(|_| Error::Cobs),
            }
        };
        let ev = match decoded {
            Ok(n) => self.process(n),
            Err(e) => {
                self.stats.count(e);
                Event::Error(e)
            }
        };
        (Some(ev), rest)
    }

    /// Feed a whole chunk; `on_event` is called for every frame, duplicate and error in it.
    pub fn push(&mut self, chunk: &[u8], mut on_event: impl FnMut(Event<'_>)) -> PushSummary {
        let mut summary = PushSummary::default();
        let mut rest = chunk;
        while !rest.is_empty() {
            let (ev, r) = self.feed(rest);
            rest = r;
            if let Some(ev) = ev {
                match ev {
                    Event::Frame { .. } => summary.frames += 1,
                    Event::Duplicate { .. } => summary.duplicates += 1,
                    Event::Error(_) => summary.errors += 1,
                }
                on_event(ev);
            }
        }
        summary
    }

    /// Append encoded bytes; on overflow count and return `Oversize` once and start discarding.
    fn accumulate(&mut self, data: &[u8]) -> Option<Error> {
        if self.discarding {
            return None;
        }
        let end = self.len + data.len();
        match self.buf.get_mut(self.len..end) {
            Some(dst) if end <= CAP => {
                dst.copy_from_slice(data);
                self.len = end;
                None
            }
            _ => {
                self.len = 0;
                self.discarding = true;
                self.stats.count(Error::Oversize);
                Some(Error::Oversize)
            }
        }
    }

    /// Check and parse the decoded frame in `buf[..n]` (SPEC §4.5, §8).
    fn process(&mut self, n: usize) -> Event<'_> {
        let raw = self.buf.get(..n).unwrap_or(&[]);
        if n > MAX_FRAME_LEN {
            self.stats.count(Error::Oversize);
            return Event::Error(Error::Oversize);
        }
        let p = FramePacket::new_unchecked(raw);
        if let Err(e) = p.check_len().and_then(|_| p.check_crc_and_version()) {
            self.stats.count(e);
            return Event::Error(e);
        }
        let seq = p.seq();
        let t = p.msg_type();
        // Sequence accounting (SPEC §8) for every frame with a good CRC and version.
        let order = match self.last_seq {
            _ if t == msg_type::HELLO => SeqOrder::First,
            None => SeqOrder::First,
            Some(last) => {
                let d = seq.wrapping_sub(last.wrapping_add(1));
                if d == 0 {
                    SeqOrder::InOrder
                } else if d < 0x8000 {
                    SeqOrder::Gap { lost: d }
                } else if seq == last {
                    self.stats.duplicates += 1;
                    return Event::Duplicate { seq };
                } else {
                    SeqOrder::Reordered
                }
            }
        };
        match order {
            SeqOrder::Reordered => self.stats.reordered += 1,
            SeqOrder::Gap { lost } => {
                self.stats.gap_events += 1;
                self.stats.lost += lost as u64;
                self.last_seq = Some(seq);
            }
            _ => self.last_seq = Some(seq),
        }
        if let Err(e) = self.message.parse_into(t, p.payload()) {
            self.stats.count(e);
            return Event::Error(e);
        }
        if !msg_type::is_known(t) {
            self.stats.unknown_types += 1;
        }
        self.stats.frames += 1;
        Event::Frame {
            seq,
            message: &self.message,
            raw_len: n,
            order,
        }
    }
}

/// Payload length of a frame of decoded length `raw_len`.
pub const fn payload_len(raw_len: usize) -> usize {
    raw_len.saturating_sub(HEADER_LEN + crate::frame::CRC_LEN)
}
