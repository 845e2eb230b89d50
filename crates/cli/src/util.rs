//! Helpers shared by the streaming commands: the clock (the one place that reads it), Ctrl-C, the
//! fault-injection and source flags, and summary printing.
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use simucap_transport::monitor::Summary;
use simucap_transport::{Clock, FaultConfig, FaultStats, Source};

/// Host time for the transport: microseconds since the command started (monotonic).
#[derive(Debug, Clone, Copy)]
pub struct SystemClock {
    start: Instant,
}

impl SystemClock {
    /// A clock whose zero is now.
    pub fn new() -> Self {
        SystemClock {
            start: Instant::now(),
        }
    }
    /// Sleeps until this clock reads `t_us` (returns at once if it is past).
    pub fn sleep_until(&self, t_us: u64) {
        let now = self.now_us();
        if t_us > now {
            std::thread::sleep(Duration::from_micros(t_us - now));
        }
    }
}

impl Default for SystemClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for SystemClock {
    fn now_us(&self) -> u64 {
        self.start.elapsed().as_micros().min(u64::MAX as u128) as u64
    }
}

/// Wall-clock time, microseconds since the Unix epoch (0 if the clock is before 1970).
pub fn unix_now_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// A flag set by Ctrl-C (SIGINT/SIGTERM). A second Ctrl-C exits at once.
pub fn stop_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // If a handler cannot be installed, Ctrl-C simply kills the process (no summary).
        let _ = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
        flag
    })
    .clone()
}

/// Parses a probability in 0..=1.
pub fn probability(s: &str) -> std::result::Result<f64, String> {
    let p: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if (0.0..=1.0).contains(&p) {
        Ok(p)
    } else {
        Err(format!("{p} is not a probability (0 to 1)"))
    }
}

/// Parses a positive, finite number.
pub fn positive(s: &str) -> std::result::Result<f64, String> {
    let x: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("{s} must be a positive number"))
    }
}

/// Parses a non-negative, finite number.
pub fn non_negative(s: &str) -> std::result::Result<f64, String> {
    let x: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(format!("{s} must be zero or a positive number"))
    }
}

/// Parses `VID:PID` in hex (e.g. `1209:0001`).
pub fn vid_pid(s: &str) -> std::result::Result<(u16, u16), String> {
    let (v, p) = s
        .split_once(':')
        .ok_or_else(|| format!("'{s}' is not VID:PID (hex, e.g. 1209:0001)"))?;
    let h = |x: &str| {
        u16::from_str_radix(x.trim_start_matches("0x"), 16)
            .map_err(|_| format!("'{x}' is not a hex id"))
    };
    Ok((h(v)?, h(p)?))
}

/// Fault-injection flags (each a probability per frame; see `simucap_transport::fault`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct FaultArgs {
    /// Drop each frame with probability P.
    #[arg(long, value_name = "P", value_parser = probability, default_value_t = 0.0, help_heading = "Fault injection")]
    pub drop: f64,
    /// Flip one bit of each frame with probability P.
    #[arg(long, value_name = "P", value_parser = probability, default_value_t = 0.0, help_heading = "Fault injection")]
    pub corrupt: f64,
    /// Send each frame twice with probability P.
    #[arg(long, value_name = "P", value_parser = probability, default_value_t = 0.0, help_heading = "Fault injection")]
    pub duplicate: f64,
    /// Swap each frame with the next one with probability P.
    #[arg(long, value_name = "P", value_parser = probability, default_value_t = 0.0, help_heading = "Fault injection")]
    pub reorder: f64,
    /// Delay frames by this many milliseconds (all frames, or with probability --delay).
    #[arg(long = "delay-ms", value_name = "MS", value_parser = non_negative, default_value_t = 0.0, help_heading = "Fault injection")]
    pub delay_ms: f64,
    /// Probability that a frame is delayed by --delay-ms (default 1 when --delay-ms is given).
    #[arg(long, value_name = "P", value_parser = probability, help_heading = "Fault injection")]
    pub delay: Option<f64>,
    /// Seed of the fault generator (same seed, same faults).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1,
        help_heading = "Fault injection"
    )]
    pub seed: u64,
}

impl FaultArgs {
    /// The transport's configuration.
    pub fn config(&self) -> FaultConfig {
        FaultConfig {
            drop: self.drop,
            corrupt: self.corrupt,
            duplicate: self.duplicate,
            reorder: self.reorder,
            delay: if self.delay_ms > 0.0 {
                self.delay.unwrap_or(1.0)
            } else {
                0.0
            },
            delay_us: (self.delay_ms * 1000.0).round() as u64,
            seed: self.seed,
        }
    }
}

/// The JSON form of fault counters.
pub fn fault_json(s: &FaultStats) -> Value {
    json!({
        "frames_in": s.frames_in,
        "frames_out": s.frames_out,
        "dropped": s.dropped,
        "corrupted": s.corrupted,
        "duplicated": s.duplicated,
        "reordered": s.reordered,
        "delayed": s.delayed,
    })
}

/// Where bytes come from (sniff, record).
#[derive(clap::Args, Debug, Clone)]
#[group(required = true, multiple = false)]
pub struct SourceArgs {
    /// Serial port or pty path (e.g. /dev/ttyACM0).
    #[arg(long, value_name = "PATH")]
    pub serial: Option<PathBuf>,
    /// UDP address to listen on (e.g. 0.0.0.0:9000).
    #[arg(long, value_name = "ADDR")]
    pub udp: Option<String>,
    /// USB HID device, vendor:product in hex (e.g. 1209:0001).
    #[arg(long, value_name = "VID:PID", value_parser = vid_pid)]
    pub hid: Option<(u16, u16)>,
}

/// Opens the source named by the flags; returns it with a `key=value` description for recordings.
pub fn open_source(args: &SourceArgs, baud: u32) -> Result<(Box<dyn Source>, String)> {
    if let Some(path) = &args.serial {
        #[cfg(unix)]
        {
            let port = simucap_transport::serial::SerialPort::open(path, Some(baud))?;
            return Ok((
                Box::new(port),
                format!("source=serial\npath={}\nbaud={baud}", path.display()),
            ));
        }
        #[cfg(not(unix))]
        bail!(
            "serial ports are only supported on Unix in this build ({})",
            path.display()
        );
    }
    if let Some(addr) = &args.udp {
        let link = simucap_transport::udp::UdpLink::bind(addr)?;
        return Ok((Box::new(link), format!("source=udp\naddr={addr}")));
    }
    if let Some((vid, pid)) = args.hid {
        return open_hid(vid, pid);
    }
    bail!("no source given (use --serial, --udp or --hid)")
}

fn open_hid(vid: u16, pid: u16) -> Result<(Box<dyn Source>, String)> {
    let dev = simucap_transport::hid::HidDevice::open(vid, pid)?;
    let info = format!(
        "source=hid\nusb={vid:04x}:{pid:04x}\ndescription={}",
        dev.description
    );
    Ok((Box::new(simucap_transport::hid::HidSource::new(dev)), info))
}

fn site_name(s: simucap_wire::BodySite) -> &'static str {
    use simucap_wire::BodySite::*;
    match s {
        Other => "other",
        Pelvis => "pelvis",
        Head => "head",
        LeftForearm => "left_forearm",
        RightForearm => "right_forearm",
        LeftLowerLeg => "left_lower_leg",
        RightLowerLeg => "right_lower_leg",
    }
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// The JSON object of a summary (`kind` = "progress" or "summary").
pub fn summary_json(kind: &str, s: &Summary) -> Value {
    let st = &s.stream;
    let device = s.device.as_ref().map(|d| {
        let h = &d.hello;
        json!({
            "name": d.name(),
            "device_id": format!("{:016x}", h.device_id),
            "firmware": format!("{}.{}.{}", h.fw_major, h.fw_minor, h.fw_patch),
            "protocol": format!("{}.{}", h.proto_major, h.proto_minor),
            "sample_rate_hz": h.sample_rate_hz,
            "sensor_count": h.sensor_count,
            "sites": h.sites().iter().map(|&x| site_name(x)).collect::<Vec<_>>(),
            "capabilities": h.capabilities,
            "world_frame": format!("{:?}", h.world_frame).to_lowercase(),
        })
    });
    let status = s.last_status.as_ref().map(|st| {
        json!({
            "battery_pct": st.battery_pct,
            "battery_mv": st.battery_mv,
            "temperature_c": st.temperature_cdeg as f64 / 100.0,
            "dropped_samples": st.dropped_samples,
            "sensor_errors": st.sensor_errors.iter().take(st.sensor_count as usize).collect::<Vec<_>>(),
        })
    });
    json!({
        "type": kind,
        "frames": s.frames,
        "frames_total": s.frames_total,
        "hello_frames": s.hello_frames,
        "status_frames": s.status_frames,
        "crc_errors": st.crc_errors,
        "cobs_errors": st.cobs_errors,
        "errors": st.errors(),
        "gaps": st.lost,
        "gap_events": st.gap_events,
        "duplicates": st.duplicates,
        "reordered": st.reordered,
        "unknown_types": st.unknown_types,
        "bytes": st.bytes,
        "rate_hz": round3(s.rate_hz),
        "device_rate_hz": round3(s.device_rate_hz),
        "per_sensor_hz": s.per_sensor_hz.iter().map(|&x| round3(x)).collect::<Vec<_>>(),
        "duration_s": round3(s.duration_s),
        "device": device,
        "status": status,
    })
}

/// One human-readable progress line.
pub fn progress_line(s: &Summary) -> String {
    let st = &s.stream;
    format!(
        "{:7.1}s  frames {:>7}  {:7.2} Hz  crc {:>4}  errors {:>4}  gaps {:>4}  dup {:>3}  reord {:>3}",
        s.duration_s,
        s.frames,
        s.rate_hz,
        st.crc_errors,
        st.errors(),
        st.lost,
        st.duplicates,
        st.reordered
    )
}

/// The human-readable final summary (several lines).
pub fn summary_text(s: &Summary) -> String {
    let st = &s.stream;
    let mut out = String::new();
    let device = match &s.device {
        Some(d) => format!(
            "{} (id {:016x}, firmware {}.{}.{}, {} sensors, {} Hz)",
            d.name(),
            d.hello.device_id,
            d.hello.fw_major,
            d.hello.fw_minor,
            d.hello.fw_patch,
            d.hello.sensor_count,
            d.hello.sample_rate_hz
        ),
        None => "unknown (no Hello received)".to_string(),
    };
    out.push_str(&format!("device:      {device}\n"));
    out.push_str(&format!(
        "frames:      {} samples, {} total ({} hello, {} status), {} bytes in {:.2} s\n",
        s.frames, s.frames_total, s.hello_frames, s.status_frames, st.bytes, s.duration_s
    ));
    out.push_str(&format!(
        "rate:        {:.2} Hz (device clock {:.2} Hz)\n",
        s.rate_hz, s.device_rate_hz
    ));
    if !s.per_sensor_hz.is_empty() {
        let v: Vec<String> = s.per_sensor_hz.iter().map(|x| format!("{x:.1}")).collect();
        out.push_str(&format!("per sensor:  {} Hz\n", v.join(" ")));
    }
    out.push_str(&format!(
        "errors:      {} crc, {} cobs, {} other\n",
        st.crc_errors,
        st.cobs_errors,
        st.errors() - st.crc_errors - st.cobs_errors
    ));
    out.push_str(&format!(
        "sequence:    {} lost in {} gaps, {} duplicates, {} reordered",
        st.lost, st.gap_events, st.duplicates, st.reordered
    ));
    if let Some(status) = &s.last_status {
        out.push_str(&format!(
            "\nstatus:      battery {}%, {} samples dropped by the device",
            status.battery_pct, status.dropped_samples
        ));
    }
    out
}

/// Converts seconds to microseconds, checking the range.
pub fn seconds_to_us(s: f64) -> Result<u64> {
    let us = s * 1e6;
    if !(0.0..1.8e19).contains(&us) {
        bail!("{s} seconds is out of range");
    }
    Ok(us as u64)
}

/// Creates the parent directory of an output file if needed, with a clear error.
pub fn ensure_parent(path: &std::path::Path) -> Result<()> {
    if let Some(parent) = path.parent() {
        if !parent.as_os_str().is_empty() && !parent.exists() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create {}", parent.display()))?;
        }
    }
    Ok(())
}

/// Why a monitoring loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// `--frames N` Sample frames were received.
    Frames,
    /// `--seconds S` passed.
    Seconds,
    /// The source ended (end of a recording, the device hung up).
    EndOfStream,
    /// Ctrl-C.
    Interrupted,
}

impl End {
    /// The word used in JSON summaries.
    pub fn as_str(self) -> &'static str {
        match self {
            End::Frames => "frames",
            End::Seconds => "seconds",
            End::EndOfStream => "end_of_stream",
            End::Interrupted => "interrupted",
        }
    }
}

/// Options of [`run_monitor`].
#[derive(Debug, Clone, Copy, Default)]
pub struct MonitorOpts {
    /// Stop after this many Sample frames.
    pub frames: Option<u64>,
    /// Stop after this many seconds.
    pub seconds: Option<f64>,
    /// One JSON object per line instead of text.
    pub json: bool,
    /// Pace chunks by their timestamps at this speed (replay); `None` or 0: as fast as they come.
    pub speed: Option<f64>,
}

/// Reads `source` into a [`simucap_transport::Monitor`], printing progress once a second, until a
/// stop condition. `on_chunk` sees every chunk first (record writes it). Returns the monitor and why
/// it stopped; the caller prints the final summary.
pub fn run_monitor(
    source: &mut dyn Source,
    clock: &SystemClock,
    opts: MonitorOpts,
    mut on_chunk: impl FnMut(&simucap_transport::Chunk) -> Result<()>,
) -> (simucap_transport::Monitor, End, Result<()>) {
    let mut monitor = simucap_transport::Monitor::new(opts.frames);
    let stop = stop_flag();
    let deadline = match opts.seconds.map(seconds_to_us) {
        Some(Ok(us)) => Some(us),
        Some(Err(e)) => return (monitor, End::Interrupted, Err(e)),
        None => None,
    };
    let mut next_progress = 1_000_000u64;
    // Replay pacing: (wall time of the first chunk, its recorded time).
    let mut pace_origin: Option<(u64, u64)> = None;
    let result = loop {
        if stop.load(Ordering::SeqCst) {
            break Ok(End::Interrupted);
        }
        let now = clock.now_us();
        if matches!(deadline, Some(d) if now >= d) {
            break Ok(End::Seconds);
        }
        if now >= next_progress {
            next_progress = now - now % 1_000_000 + 1_000_000;
            let s = monitor.summary();
            if opts.json {
                println!("{}", summary_json("progress", &s));
            } else {
                eprintln!("{}", progress_line(&s));
            }
        }
        let timeout = Duration::from_micros(
            100_000u64
                .min(next_progress.saturating_sub(now))
                .min(deadline.map_or(u64::MAX, |d| d - now)),
        );
        let chunk = match source.poll(clock, timeout) {
            Ok(simucap_transport::Poll::Data(c)) => c,
            Ok(simucap_transport::Poll::Idle) => continue,
            Ok(simucap_transport::Poll::End) => break Ok(End::EndOfStream),
            Err(e) => break Err(anyhow::Error::from(e)),
        };
        if let Some(speed) = opts.speed.filter(|&s| s > 0.0) {
            let (wall0, rec0) = *pace_origin.get_or_insert((clock.now_us(), chunk.t_us));
            let due = wall0 + (chunk.t_us.saturating_sub(rec0) as f64 / speed) as u64;
            // Sleep in short steps so Ctrl-C stays responsive.
            while clock.now_us() < due && !stop.load(Ordering::SeqCst) {
                clock.sleep_until(due.min(clock.now_us() + 100_000));
            }
        }
        if let Err(e) = on_chunk(&chunk) {
            break Err(e);
        }
        if monitor.push(&chunk) {
            break Ok(End::Frames);
        }
    };
    match result {
        Ok(end) => (monitor, end, Ok(())),
        Err(e) => (monitor, End::EndOfStream, Err(e)),
    }
}

/// Prints the final summary (JSON line on stdout, or text on stdout).
pub fn print_summary(s: &Summary, end: End, json: bool, extra: &[(&str, Value)]) {
    if json {
        let mut v = summary_json("summary", s);
        v["end"] = json!(end.as_str());
        for (k, x) in extra {
            v[*k] = x.clone();
        }
        println!("{v}");
    } else {
        println!("{}", summary_text(s));
        for (k, x) in extra {
            match x {
                Value::Null => {}
                Value::String(text) => {
                    println!("{:<12} {}", format!("{k}:"), text.replace('\n', " "))
                }
                _ => println!("{:<12} {x}", format!("{k}:")),
            }
        }
        println!("ended:       {}", end.as_str().replace('_', " "));
    }
}

/// The `torn_tail` entry of a replay summary (reported, not an error: see RECORDING.md).
pub fn torn_extra(torn: Option<simucap_transport::TornTail>) -> Vec<(&'static str, Value)> {
    match torn {
        Some(t) => {
            eprintln!(
                "note: the recording ends with a torn record ({} bytes at offset {}), ignored",
                t.len, t.offset
            );
            vec![("torn_tail", json!({"offset": t.offset, "len": t.len}))]
        }
        None => vec![("torn_tail", Value::Null)],
    }
}
