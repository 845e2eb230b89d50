//! Serial ports (UART, USB CDC-ACM, pseudo-terminals) as [`Source`] and [`Sink`].
//!
//! Port *enumeration* uses the `serialport` crate (built without libudev: it scans
//! `/sys/class/tty`). Opening and reading a port is done here, on the file descriptor, with `nix`'s
//! safe termios and poll wrappers, for one reason: `serialport`'s `read` turns every `POLLHUP` into an
//! error, even when `POLLIN` is set with bytes still queued, and a hang-up cannot be told from other
//! failures. Here queued bytes are read first and a hang-up (the device side of a pty closed, a USB
//! device unplugged) becomes [`Poll::End`], so a reader ends with its summary instead of an error.
//!
//! The port is put in raw mode (`cfmakeraw`: no echo, no line editing, no CR/LF translation, 8N1) with
//! `CLOCAL | CREAD` (ignore modem lines) at the requested baud rate. On a USB CDC device or a pty the
//! baud rate is ignored by the other side; it matters for real UARTs.
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::fd::{AsFd, BorrowedFd};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use nix::poll::{PollFd, PollFlags, PollTimeout};
use nix::sys::termios::{self, BaudRate, ControlFlags, SetArg};

use crate::{Chunk, Clock, Error, Poll, Sink, Source};

/// A serial port found on this machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortInfo {
    /// Device path, e.g. `/dev/ttyACM0`.
    pub path: String,
    /// Kind and, for USB, vendor / product ids and strings.
    pub description: String,
}

/// Lists serial ports (USB, PCI, Bluetooth; pseudo-terminals are not listed).
pub fn list_ports() -> Result<Vec<PortInfo>, Error> {
    // serialport panics if /sys/class/tty is missing (some containers): check first.
    if !Path::new("/sys/class/tty").is_dir() {
        return Ok(Vec::new());
    }
    let ports = serialport::available_ports()
        .map_err(|e| Error::Device(format!("cannot list serial ports: {e}")))?;
    Ok(ports
        .into_iter()
        .map(|p| {
            let description = match p.port_type {
                serialport::SerialPortType::UsbPort(u) => format!(
                    "USB {:04x}:{:04x}{}{}{}",
                    u.vid,
                    u.pid,
                    u.manufacturer.map(|m| format!(" {m}")).unwrap_or_default(),
                    u.product.map(|m| format!(" {m}")).unwrap_or_default(),
                    u.serial_number
                        .map(|m| format!(" serial {m}"))
                        .unwrap_or_default(),
                ),
                serialport::SerialPortType::PciPort => "PCI".to_string(),
                serialport::SerialPortType::BluetoothPort => "Bluetooth".to_string(),
                serialport::SerialPortType::Unknown => "unknown".to_string(),
            };
            PortInfo {
                path: p.port_name,
                description,
            }
        })
        .collect())
}

/// The termios constant for a baud rate (the standard rates only).
fn baud_rate(baud: u32) -> Result<BaudRate, Error> {
    Ok(match baud {
        1200 => BaudRate::B1200,
        2400 => BaudRate::B2400,
        4800 => BaudRate::B4800,
        9600 => BaudRate::B9600,
        19200 => BaudRate::B19200,
        38400 => BaudRate::B38400,
        57600 => BaudRate::B57600,
        115200 => BaudRate::B115200,
        230400 => BaudRate::B230400,
        #[cfg(target_os = "linux")]
        460800 => BaudRate::B460800,
        #[cfg(target_os = "linux")]
        500000 => BaudRate::B500000,
        #[cfg(target_os = "linux")]
        921600 => BaudRate::B921600,
        #[cfg(target_os = "linux")]
        1000000 => BaudRate::B1000000,
        #[cfg(target_os = "linux")]
        1500000 => BaudRate::B1500000,
        #[cfg(target_os = "linux")]
        2000000 => BaudRate::B2000000,
        #[cfg(target_os = "linux")]
        3000000 => BaudRate::B3000000,
        #[cfg(target_os = "linux")]
        4000000 => BaudRate::B4000000,
        _ => {
            return Err(Error::InvalidArgument(format!(
                "unsupported baud rate {baud}"
            )))
        }
    })
}

/// Puts a terminal into raw binary mode at `baud` (see the module docs).
pub(crate) fn make_raw(fd: BorrowedFd<'_>, baud: Option<u32>, what: &str) -> Result<(), Error> {
    let errno =
        |e: nix::errno::Errno| Error::io(format!("cannot configure {what}"), io::Error::from(e));
    let mut t = termios::tcgetattr(fd).map_err(|e| {
        if e == nix::errno::Errno::ENOTTY {
            Error::Device(format!("{what} is not a serial port or terminal"))
        } else {
            errno(e)
        }
    })?;
    termios::cfmakeraw(&mut t);
    t.control_flags |= ControlFlags::CLOCAL | ControlFlags::CREAD;
    if let Some(b) = baud {
        termios::cfsetspeed(&mut t, baud_rate(b)?).map_err(errno)?;
    }
    termios::tcsetattr(fd, SetArg::TCSANOW, &t).map_err(errno)
}

/// Waits up to `timeout` for `events` on `fd`; returns the events that happened (empty on timeout).
pub(crate) fn wait(
    fd: BorrowedFd<'_>,
    events: PollFlags,
    timeout: Duration,
) -> io::Result<PollFlags> {
    let ms = timeout.as_millis().min(i32::MAX as u128) as i32;
    let t = PollTimeout::try_from(ms).unwrap_or(PollTimeout::MAX);
    let mut fds = [PollFd::new(fd, events)];
    loop {
        match nix::poll::poll(&mut fds, t) {
            Ok(_) => return Ok(fds[0].revents().unwrap_or(PollFlags::empty())),
            Err(nix::errno::Errno::EINTR) => continue,
            Err(e) => return Err(e.into()),
        }
    }
}

/// What a non-blocking read found.
pub(crate) enum ReadOutcome {
    Data(usize),
    Nothing,
    HungUp,
}

/// Waits up to `timeout` and reads what is there; a hang-up is reported only once the queued bytes
/// have been read.
pub(crate) fn read_fd<F: AsFd + Read>(
    f: &mut F,
    buf: &mut [u8],
    timeout: Duration,
) -> io::Result<ReadOutcome> {
    let ev = wait(f.as_fd(), PollFlags::POLLIN, timeout)?;
    if ev.contains(PollFlags::POLLIN) {
        return match f.read(buf) {
            Ok(0) => Ok(ReadOutcome::HungUp),
            Ok(n) => Ok(ReadOutcome::Data(n)),
            Err(e)
                if e.kind() == io::ErrorKind::WouldBlock
                    || e.kind() == io::ErrorKind::Interrupted =>
            {
                Ok(ReadOutcome::Nothing)
            }
            // EIO: the other side of a pty closed.
            Err(e) if e.raw_os_error() == Some(nix::libc::EIO) => Ok(ReadOutcome::HungUp),
            Err(e) => Err(e),
        };
    }
    if ev.intersects(PollFlags::POLLHUP | PollFlags::POLLERR | PollFlags::POLLNVAL) {
        return Ok(ReadOutcome::HungUp);
    }
    Ok(ReadOutcome::Nothing)
}

/// Writes all of `bytes` to a non-blocking descriptor, waiting for room at most `timeout` in total.
pub(crate) fn write_fd<F: AsFd + Write>(
    f: &mut F,
    mut bytes: &[u8],
    timeout: Duration,
) -> io::Result<()> {
    let deadline = Instant::now() + timeout;
    while !bytes.is_empty() {
        match f.write(bytes) {
            Ok(0) => {
                return Err(io::Error::new(
                    io::ErrorKind::WriteZero,
                    "port accepts no more bytes",
                ))
            }
            Ok(n) => bytes = bytes.get(n..).unwrap_or(&[]),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return Err(io::Error::new(
                        io::ErrorKind::TimedOut,
                        "write timed out (nobody is reading)",
                    ));
                }
                wait(f.as_fd(), PollFlags::POLLOUT, left)?;
            }
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// How long a write may wait for room before it fails.
const WRITE_TIMEOUT: Duration = Duration::from_secs(2);

/// An open serial port.
#[derive(Debug)]
pub struct SerialPort {
    file: File,
    path: PathBuf,
    buf: Vec<u8>,
}

impl SerialPort {
    /// Opens `path` read-write in raw mode at `baud` (`None`: leave the speed as it is).
    pub fn open(path: &Path, baud: Option<u32>) -> Result<Self, Error> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(nix::libc::O_NOCTTY | nix::libc::O_NONBLOCK)
            .open(path)
            .map_err(|e| Error::io(format!("cannot open serial port {}", path.display()), e))?;
        make_raw(file.as_fd(), baud, &path.display().to_string())?;
        Ok(SerialPort {
            file,
            path: path.to_path_buf(),
            buf: vec![0; 4096],
        })
    }

    /// The port's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Reads what arrived within `timeout` without a clock: `Ok(Some(bytes))`, `Ok(None)` on timeout,
    /// `Err` with kind `BrokenPipe` once the other side hung up.
    pub fn read_raw(&mut self, timeout: Duration) -> Result<Option<&[u8]>, Error> {
        let what = || format!("cannot read {}", self.path.display());
        match read_fd(&mut self.file, &mut self.buf, timeout).map_err(|e| Error::io(what(), e))? {
            ReadOutcome::Data(n) => Ok(self.buf.get(..n)),
            ReadOutcome::Nothing => Ok(None),
            ReadOutcome::HungUp => Err(Error::io(
                what(),
                io::Error::from(io::ErrorKind::BrokenPipe),
            )),
        }
    }
}

impl Source for SerialPort {
    fn poll(&mut self, clock: &dyn Clock, timeout: Duration) -> Result<Poll, Error> {
        let outcome = read_fd(&mut self.file, &mut self.buf, timeout)
            .map_err(|e| Error::io(format!("cannot read {}", self.path.display()), e))?;
        Ok(match outcome {
            ReadOutcome::Data(n) => Poll::Data(Chunk {
                t_us: clock.now_us(),
                bytes: self.buf.get(..n).unwrap_or(&[]).to_vec(),
            }),
            ReadOutcome::Nothing => Poll::Idle,
            ReadOutcome::HungUp => Poll::End,
        })
    }
}

impl Sink for SerialPort {
    fn send(&mut self, bytes: &[u8], _now_us: u64) -> Result<(), Error> {
        write_fd(&mut self.file, bytes, WRITE_TIMEOUT)
            .map_err(|e| Error::io(format!("cannot write {}", self.path.display()), e))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod tests {
    use super::*;

    #[test]
    fn opening_a_missing_port_is_a_clear_error() {
        let e =
            SerialPort::open(Path::new("/dev/does-not-exist-simucap"), Some(115200)).unwrap_err();
        assert!(e.to_string().contains("/dev/does-not-exist-simucap"), "{e}");
    }

    #[test]
    fn a_regular_file_is_not_a_serial_port() {
        let dir = std::env::temp_dir().join(format!("simucap-serial-test-{}", std::process::id()));
        std::fs::write(&dir, b"x").unwrap();
        let e = SerialPort::open(&dir, None).unwrap_err();
        std::fs::remove_file(&dir).unwrap();
        assert!(e.to_string().contains("not a serial port"), "{e}");
    }

    #[test]
    fn bad_baud_rate() {
        assert!(baud_rate(12345).is_err());
        assert!(baud_rate(115200).is_ok());
    }

    #[test]
    fn listing_ports_does_not_fail() {
        list_ports().unwrap();
    }
}
