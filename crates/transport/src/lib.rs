//! Sources and sinks of simucap protocol bytes.
//!
//! Every way bytes reach the host — a serial port (UART, USB CDC), a USB HID device, UDP datagrams, a
//! pseudo-terminal, the replay of a recording, a simulated device — is a [`Source`]: it yields
//! [`Chunk`]s of raw bytes, each stamped with the host time at which it was received. Every way bytes
//! leave the host is a [`Sink`]. Decoding is not done here: chunks go into
//! [`simucap_wire::StreamDecoder`] unchanged (see [`monitor::Monitor`]), so framing lives in one place.
//!
//! The design follows smoltcp's `phy` module: each transport is a small adapter with the same
//! interface, and behaviours that are not transports (fault injection, [`fault::FaultySink`],
//! [`fault::FaultySource`]) are middleware that wrap any adapter.
//!
//! Time is always an argument. Nothing in this crate reads the clock: a [`Clock`] is passed to
//! [`Source::poll`] (the CLI passes the system clock, tests pass a manual one), and sinks are given
//! `now_us` explicitly. Host timestamps are microseconds on whatever monotonic time line the caller's
//! clock defines (the CLI uses "microseconds since the command started").
#![cfg_attr(docsrs, feature(doc_cfg))]

use std::time::Duration;

pub mod fault;
#[cfg(feature = "hid")]
pub mod hid;
pub mod monitor;
#[cfg(unix)]
pub mod pty;
pub mod recording;
pub mod replay;
#[cfg(unix)]
pub mod serial;
pub mod sim;
pub mod udp;

pub use fault::{FaultConfig, FaultInjector, FaultStats, FaultySink, FaultySource};
pub use monitor::{Monitor, Summary};
pub use recording::{RecordingHeader, RecordingReader, RecordingWriter, TornTail};
pub use replay::ReplaySource;
pub use sim::{DemoModel, SensorModel, SimDevice};

/// A source of host time in microseconds (monotonic). The transport never reads the clock itself.
pub trait Clock {
    /// The current host time in microseconds.
    fn now_us(&self) -> u64;
}

/// A clock that only moves when told to: for tests and for simulations that run faster than real time.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct ManualClock {
    /// The time [`Clock::now_us`] returns.
    pub now_us: u64,
}

impl Clock for ManualClock {
    fn now_us(&self) -> u64 {
        self.now_us
    }
}

/// Raw bytes as received, with the host time of their arrival.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunk {
    /// Host time of arrival, microseconds (the caller's [`Clock`]).
    pub t_us: u64,
    /// The bytes, exactly as the link delivered them (COBS-encoded frames, possibly split anywhere).
    pub bytes: Vec<u8>,
}

/// What one [`Source::poll`] produced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Poll {
    /// Bytes arrived.
    Data(Chunk),
    /// Nothing arrived within the timeout (the source is still open).
    Idle,
    /// The source has ended: end of a recording, the device hung up, the port closed.
    End,
}

/// Anything that yields protocol bytes to the host.
pub trait Source {
    /// Waits at most `timeout` for bytes. Chunks are stamped with `clock.now_us()` taken when the
    /// bytes were read (sources with their own time line, such as a replay, use recorded times).
    fn poll(&mut self, clock: &dyn Clock, timeout: Duration) -> Result<Poll, Error>;
}

/// Anything that carries protocol bytes away from the host (to a device, a port, a socket, a file).
pub trait Sink {
    /// Sends `bytes` (whole frames for packet links such as UDP: one call = one datagram).
    fn send(&mut self, bytes: &[u8], now_us: u64) -> Result<(), Error>;
    /// Gives the sink a chance to release bytes it held back (fault-injection delays). Call it
    /// regularly, e.g. once per loop iteration; the default does nothing.
    fn tick(&mut self, now_us: u64) -> Result<(), Error> {
        let _ = now_us;
        Ok(())
    }
    /// Sends everything still held back and flushes the underlying link.
    fn finish(&mut self) -> Result<(), Error> {
        Ok(())
    }
}

impl<S: Source + ?Sized> Source for Box<S> {
    fn poll(&mut self, clock: &dyn Clock, timeout: Duration) -> Result<Poll, Error> {
        (**self).poll(clock, timeout)
    }
}

impl<S: Sink + ?Sized> Sink for Box<S> {
    fn send(&mut self, bytes: &[u8], now_us: u64) -> Result<(), Error> {
        (**self).send(bytes, now_us)
    }
    fn tick(&mut self, now_us: u64) -> Result<(), Error> {
        (**self).tick(now_us)
    }
    fn finish(&mut self) -> Result<(), Error> {
        (**self).finish()
    }
}

/// A sink that keeps everything it is sent (tests, loopbacks).
#[derive(Debug, Default, Clone)]
pub struct VecSink {
    /// Every `send` call, in order, with its `now_us`.
    pub sent: Vec<Chunk>,
}

impl Sink for VecSink {
    fn send(&mut self, bytes: &[u8], now_us: u64) -> Result<(), Error> {
        self.sent.push(Chunk {
            t_us: now_us,
            bytes: bytes.to_vec(),
        });
        Ok(())
    }
}

/// Errors of the transport layer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An operating-system error, with what we were doing.
    #[error("{context}: {error}")]
    Io {
        /// What failed, e.g. "cannot open /dev/ttyUSB0".
        context: String,
        /// The underlying error (part of the message, so deliberately not also a `source()`).
        error: std::io::Error,
    },
    /// A recording file is not valid.
    #[error("recording: {0}")]
    Recording(#[from] recording::RecordingError),
    /// A wire-protocol error while encoding (decoding errors are counted, not raised).
    #[error("wire: {0}")]
    Wire(simucap_wire::Error),
    /// An argument is out of range (a probability outside 0..=1, an unsupported baud rate, ...).
    #[error("{0}")]
    InvalidArgument(String),
    /// A device could not be found or opened.
    #[error("{0}")]
    Device(String),
}

impl Error {
    /// Wraps an I/O error with context.
    pub fn io(context: impl Into<String>, source: std::io::Error) -> Self {
        Error::Io {
            context: context.into(),
            error: source,
        }
    }
}

impl From<simucap_wire::Error> for Error {
    fn from(e: simucap_wire::Error) -> Self {
        Error::Wire(e)
    }
}
