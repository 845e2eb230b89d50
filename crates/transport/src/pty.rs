//! A pseudo-terminal whose master side we hold: a virtual serial device that any program can open by
//! the slave's path (what `simucap simulate --pty` offers).
//!
//! Linux discards what the master writes while nobody has the slave open, and signals that state as
//! `POLLHUP` on the master. [`PtyDevice::connected`] reads it, so a simulated device can "power on"
//! when a host opens the port (as a USB CDC device is enumerated when plugged in) and not stream into
//! the void. To get into that state the slave is opened once, set to raw mode, and closed.
use std::fs::OpenOptions;
use std::os::fd::AsFd;
use std::os::unix::fs::OpenOptionsExt;
use std::time::Duration;

use nix::fcntl::OFlag;
use nix::poll::PollFlags;
use nix::pty::PtyMaster;

use crate::serial::{make_raw, read_fd, wait, write_fd, ReadOutcome};
use crate::{Chunk, Clock, Error, Poll, Sink, Source};

/// How long a write may wait for room before it fails.
const WRITE_TIMEOUT: Duration = Duration::from_secs(2);

/// The master side of a new pseudo-terminal.
#[derive(Debug)]
pub struct PtyDevice {
    master: PtyMaster,
    path: String,
    buf: Vec<u8>,
}

impl PtyDevice {
    /// Creates a pseudo-terminal in raw mode; [`PtyDevice::path`] is the device a host opens.
    pub fn new() -> Result<Self, Error> {
        let err = |what: &str, e: nix::errno::Errno| {
            Error::io(format!("cannot create a pty ({what})"), e.into())
        };
        let master = nix::pty::posix_openpt(OFlag::O_RDWR | OFlag::O_NOCTTY | OFlag::O_NONBLOCK)
            .map_err(|e| err("posix_openpt", e))?;
        nix::pty::grantpt(&master).map_err(|e| err("grantpt", e))?;
        nix::pty::unlockpt(&master).map_err(|e| err("unlockpt", e))?;
        let path = nix::pty::ptsname_r(&master).map_err(|e| err("ptsname", e))?;
        {
            let slave = OpenOptions::new()
                .read(true)
                .write(true)
                .custom_flags(nix::libc::O_NOCTTY | nix::libc::O_NONBLOCK)
                .open(&path)
                .map_err(|e| Error::io(format!("cannot open pty slave {path}"), e))?;
            make_raw(slave.as_fd(), None, &path)?;
        }
        Ok(PtyDevice {
            master,
            path,
            buf: vec![0; 4096],
        })
    }

    /// The slave's path, e.g. `/dev/pts/7`.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Whether a host has the slave open now.
    pub fn connected(&self) -> Result<bool, Error> {
        let ev = wait(self.master.as_fd(), PollFlags::POLLOUT, Duration::ZERO)
            .map_err(|e| Error::io("cannot poll the pty", e))?;
        Ok(!ev.contains(PollFlags::POLLHUP))
    }

    /// Reads host → device bytes that arrived within `timeout`; `None` if none (or nobody connected).
    pub fn read_raw(&mut self, timeout: Duration) -> Result<Option<&[u8]>, Error> {
        match read_fd(&mut self.master, &mut self.buf, timeout)
            .map_err(|e| Error::io("cannot read the pty", e))?
        {
            ReadOutcome::Data(n) => Ok(self.buf.get(..n)),
            ReadOutcome::Nothing | ReadOutcome::HungUp => Ok(None),
        }
    }
}

impl Source for PtyDevice {
    fn poll(&mut self, clock: &dyn Clock, timeout: Duration) -> Result<Poll, Error> {
        match read_fd(&mut self.master, &mut self.buf, timeout)
            .map_err(|e| Error::io("cannot read the pty", e))?
        {
            ReadOutcome::Data(n) => Ok(Poll::Data(Chunk {
                t_us: clock.now_us(),
                bytes: self.buf.get(..n).unwrap_or(&[]).to_vec(),
            })),
            // No host connected: not the end, a host may open the slave later.
            ReadOutcome::Nothing | ReadOutcome::HungUp => {
                if !self.connected()? {
                    std::thread::sleep(timeout.min(Duration::from_millis(10)));
                }
                Ok(Poll::Idle)
            }
        }
    }
}

impl Sink for PtyDevice {
    fn send(&mut self, bytes: &[u8], _now_us: u64) -> Result<(), Error> {
        match write_fd(&mut self.master, bytes, WRITE_TIMEOUT) {
            Ok(()) => Ok(()),
            // Nobody connected: the bytes are lost, as on a cable that is not plugged in.
            Err(e) if e.raw_os_error() == Some(nix::libc::EIO) => Ok(()),
            Err(e) => Err(Error::io(format!("cannot write to {}", self.path), e)),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod tests {
    use super::*;
    use crate::serial::SerialPort;
    use crate::ManualClock;

    fn read_all(port: &mut SerialPort, want: usize) -> Vec<u8> {
        let clock = ManualClock::default();
        let mut got = Vec::new();
        for _ in 0..100 {
            if got.len() >= want {
                break;
            }
            if let Poll::Data(c) = port.poll(&clock, Duration::from_millis(20)).unwrap() {
                got.extend_from_slice(&c.bytes);
            }
        }
        got
    }

    #[test]
    fn bytes_cross_the_pty_both_ways_and_connection_is_seen() {
        let mut dev = PtyDevice::new().unwrap();
        assert!(!dev.connected().unwrap());
        let mut port = SerialPort::open(std::path::Path::new(dev.path()), Some(115200)).unwrap();
        assert!(dev.connected().unwrap());
        let data: Vec<u8> = (0..=255u8).cycle().take(3000).collect();
        dev.send(&data, 0).unwrap();
        assert_eq!(
            read_all(&mut port, data.len()),
            data,
            "raw mode: every byte value passes unchanged"
        );
        port.send(&[1, 2, 3, 0], 0).unwrap();
        let mut back = Vec::new();
        for _ in 0..50 {
            if let Some(b) = dev.read_raw(Duration::from_millis(20)).unwrap() {
                back.extend_from_slice(b);
            }
            if back.len() >= 4 {
                break;
            }
        }
        assert_eq!(back, vec![1, 2, 3, 0]);
        drop(port);
        assert!(!dev.connected().unwrap());
    }

    #[test]
    fn the_reader_sees_the_hang_up_when_the_device_goes_away() {
        let dev = PtyDevice::new().unwrap();
        let mut port = SerialPort::open(std::path::Path::new(dev.path()), None).unwrap();
        let clock = ManualClock::default();
        assert_eq!(
            port.poll(&clock, Duration::from_millis(10)).unwrap(),
            Poll::Idle
        );
        // Linux flushes the slave's input queue when the master closes: only the hang-up is certain.
        drop(dev);
        assert_eq!(
            port.poll(&clock, Duration::from_millis(200)).unwrap(),
            Poll::End
        );
    }
}
