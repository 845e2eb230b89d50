//! `simucap simulate`: a simulated device streaming real protocol bytes to a serial port, a pty it
//! creates, or a UDP address, paced in real time.
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Duration;

use anyhow::{Context, Result};
use serde_json::json;
use simucap_transport::sim::{SimDevice, MAX_SIM_RATE_HZ};
use simucap_transport::{Clock, DemoModel, Error, FaultySink, Sink};

use crate::util::{self, FaultArgs, SystemClock};

/// Stream a simulated six-sensor device (Hello, then Samples at the rate, Status once a second; it
/// answers Ping / Start / Stop / Set rate / Get info on the back channel).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  simucap simulate --pty --rate 200                 # prints the pty path, then streams
  simucap simulate --serial /tmp/ttyA --seconds 10 --drop 0.1 --seed 7
  simucap simulate --udp 127.0.0.1:9000 --rate 60

With --pty the first line on stdout is the device path (e.g. /dev/pts/7); the device powers on
(sends Hello) when a host opens it, as a USB device does when plugged in, and waits again when
the host closes it. Fault flags act on whole frames (see `simucap_transport::fault`).")]
pub struct Args {
    #[command(flatten)]
    pub target: Target,
    /// Samples per second.
    #[arg(long, value_name = "HZ", default_value_t = 100, value_parser = clap::value_parser!(u16).range(1..=MAX_SIM_RATE_HZ as i64))]
    pub rate: u16,
    /// Stream for S seconds of device time (default: until Ctrl-C).
    #[arg(long, value_name = "S", value_parser = util::positive)]
    pub seconds: Option<f64>,
    /// Baud rate for --serial.
    #[arg(long, value_name = "B", default_value_t = 115_200)]
    pub baud: u32,
    /// Device id reported in the Hello (hex).
    #[arg(long, value_name = "HEX", value_parser = parse_hex_u64)]
    pub device_id: Option<u64>,
    /// Print the final counters as one JSON line on stdout (after the pty path, if any).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub faults: FaultArgs,
    /// What the sensors measure: `performer` = the built-in procedural performer through the IMU
    /// synthesiser (see `crate::sim_performer`); `generator` = the deterministic spinning-sensor
    /// model (`simucap_transport::DemoModel`).
    #[arg(long, value_enum, default_value_t = SimSource::Performer)]
    pub source: SimSource,
    /// Script seed of the performer (`--source performer`).
    #[arg(long, value_name = "SEED", default_value_t = 1)]
    pub performer_seed: u64,
    /// Add the default IMU noise model with this seed (`--source performer`; default: clean).
    #[arg(long, value_name = "SEED")]
    pub imu_noise: Option<u64>,
}

/// Sensor model of `simucap simulate`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimSource {
    Performer,
    Generator,
}

fn parse_hex_u64(s: &str) -> std::result::Result<u64, String> {
    u64::from_str_radix(s.trim_start_matches("0x"), 16)
        .map_err(|_| format!("'{s}' is not a hex number"))
}

/// Where the simulated device writes.
#[derive(clap::Args, Debug, Clone)]
#[group(required = true, multiple = false)]
pub struct Target {
    /// Write to this serial port or pty (e.g. one end of a socat pair).
    #[arg(long, value_name = "PATH")]
    pub serial: Option<PathBuf>,
    /// Create a pseudo-terminal and print its path as the first line of stdout.
    #[arg(long)]
    pub pty: bool,
    /// Send datagrams to HOST:PORT.
    #[arg(long, value_name = "HOST:PORT")]
    pub udp: Option<String>,
}

/// The link the device writes to, with its back channel.
enum Link {
    #[cfg(unix)]
    Serial(simucap_transport::serial::SerialPort),
    #[cfg(unix)]
    Pty(simucap_transport::pty::PtyDevice),
    Udp(simucap_transport::udp::UdpLink),
}

impl Link {
    /// Host → device bytes, waiting at most `timeout`.
    fn read_commands(&mut self, timeout: Duration) -> Result<Option<Vec<u8>>, Error> {
        match self {
            #[cfg(unix)]
            Link::Serial(p) => match p.read_raw(timeout) {
                Ok(b) => Ok(b.map(<[u8]>::to_vec)),
                // The host side of a pty pair went away: nothing to read, keep streaming.
                Err(Error::Io { error, .. }) if error.kind() == std::io::ErrorKind::BrokenPipe => {
                    std::thread::sleep(timeout);
                    Ok(None)
                }
                Err(e) => Err(e),
            },
            #[cfg(unix)]
            Link::Pty(p) => Ok(p.read_raw(timeout)?.map(<[u8]>::to_vec)),
            Link::Udp(u) => Ok(u.recv_raw(timeout)?.map(<[u8]>::to_vec)),
        }
    }

    fn connected(&self) -> Result<bool, Error> {
        match self {
            #[cfg(unix)]
            Link::Pty(p) => p.connected(),
            _ => Ok(true),
        }
    }
}

impl Sink for Link {
    fn send(&mut self, bytes: &[u8], now_us: u64) -> Result<(), Error> {
        match self {
            #[cfg(unix)]
            Link::Serial(p) => p.send(bytes, now_us),
            #[cfg(unix)]
            Link::Pty(p) => p.send(bytes, now_us),
            Link::Udp(u) => u.send(bytes, now_us),
        }
    }
}

fn open_link(t: &Target, baud: u32) -> Result<Link> {
    if let Some(path) = &t.serial {
        #[cfg(unix)]
        return Ok(Link::Serial(simucap_transport::serial::SerialPort::open(
            path,
            Some(baud),
        )?));
        #[cfg(not(unix))]
        anyhow::bail!(
            "serial ports are only supported on Unix in this build ({})",
            path.display()
        );
    }
    if t.pty {
        #[cfg(unix)]
        {
            let pty = simucap_transport::pty::PtyDevice::new()?;
            let mut out = std::io::stdout().lock();
            writeln!(out, "{}", pty.path()).context("cannot write to stdout")?;
            out.flush().context("cannot write to stdout")?;
            return Ok(Link::Pty(pty));
        }
        #[cfg(not(unix))]
        anyhow::bail!("--pty needs a Unix system");
    }
    if let Some(addr) = &t.udp {
        return Ok(Link::Udp(simucap_transport::udp::UdpLink::connect(addr)?));
    }
    anyhow::bail!("no target given (use --serial, --pty or --udp)")
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let faults = args.faults.config();
    let link = open_link(&args.target, args.baud)?;
    let mut sink = FaultySink::new(link, faults)?;
    let model: Box<dyn simucap_transport::SensorModel> = match args.source {
        SimSource::Generator => Box::new(
            args.device_id
                .map_or_else(DemoModel::default, DemoModel::new),
        ),
        SimSource::Performer => Box::new(crate::sim_performer::PerformerModel::new(
            &simucap_body::Body::default(),
            args.performer_seed,
            args.imu_noise,
            args.device_id.unwrap_or(0x5349_4d55_5045_5246), // "SIMUPERF"
        )),
    };
    let mut dev = SimDevice::new(model, args.rate)?;
    let clock = SystemClock::new();
    let stop = util::stop_flag();
    let budget_us = args.seconds.map(util::seconds_to_us).transpose()?;
    let mut streamed_us = 0u64; // device time streamed in earlier connections (pty)
    let mut frames: Vec<Vec<u8>> = Vec::new();
    let mut sessions = 0u32;
    let mut announced = false;

    'outer: while !stop.load(Ordering::SeqCst) {
        // A pty device waits for a host to open it.
        if !sink.inner().connected()? {
            if sessions == 0 && !announced {
                announced = true;
                eprintln!("simulate: waiting for a host to open the pty");
            }
            std::thread::sleep(Duration::from_millis(5));
            continue;
        }
        sessions += 1;
        let on = clock.now_us();
        dev.power_on(on);
        // Frames are due strictly before `end`.
        let end = budget_us.map(|b| on + b.saturating_sub(streamed_us));
        loop {
            if stop.load(Ordering::SeqCst) {
                break 'outer;
            }
            let now = clock.now_us();
            let t = match end {
                Some(e) if now >= e => e.saturating_sub(1),
                _ => now,
            };
            dev.poll(t, |f| frames.push(f.to_vec()))?;
            for f in frames.drain(..) {
                sink.send(&f, now)?;
            }
            sink.tick(now)?;
            if matches!(end, Some(e) if now >= e) {
                break 'outer;
            }
            if !sink.inner().connected()? {
                streamed_us += now - on;
                eprintln!("simulate: host closed the pty; waiting for it to reopen");
                continue 'outer;
            }
            // Sleep until the next frame (or held-back fault frame) is due, listening for commands.
            let mut due = dev.next_due_us();
            if let Some(r) = sink.next_release_us() {
                due = due.min(r);
            }
            if let Some(e) = end {
                due = due.min(e);
            }
            let wait = due.saturating_sub(clock.now_us()).min(20_000);
            if let Some(cmd) = sink.inner_mut().read_commands(Duration::ZERO)? {
                let now = clock.now_us();
                dev.receive(&cmd, now, |f| frames.push(f.to_vec()))?;
                for f in frames.drain(..) {
                    sink.send(&f, now)?;
                }
                continue;
            }
            clock.sleep_until(clock.now_us() + wait);
        }
    }
    sink.finish()?;
    let s = *dev.stats();
    let f = *sink.stats();
    if args.json {
        let v = json!({
            "type": "simulate",
            "rate_hz": dev.rate_hz(),
            "frames": s.frames,
            "samples": s.samples,
            "statuses": s.statuses,
            "hellos": s.hellos,
            "commands": s.commands,
            "skipped_samples": s.skipped_samples,
            "faults": util::fault_json(&f),
        });
        println!("{v}");
    } else {
        eprintln!(
            "simulate: sent {} frames ({} samples at {} Hz, {} status); faults: {} dropped, {} corrupted, {} duplicated, {} reordered, {} delayed",
            s.frames, s.samples, dev.rate_hz(), s.statuses, f.dropped, f.corrupted, f.duplicated, f.reordered, f.delayed
        );
    }
    Ok(())
}
