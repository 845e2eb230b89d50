//! `simucap live`: headless (or `--view`) live capture through the per-frame pipeline.
//!
//! Threads: the *capture* thread owns the source, the wire decoder, the recording, calibration and
//! the pipeline ([`super::capture::Engine`]); it never waits for output. Poses go to the *output*
//! thread (JSON lines) through a bounded queue that drops the oldest pose when full (counted and
//! reported as `output dropped`), and, with `--view`, to the viewer through its own drop-oldest
//! display queue. The raw recording (`--record`) is written on the capture thread, chunk by chunk
//! as received, so nothing is lost from it because output or display is slow.
//!
//! Latency is host latency: from the arrival of the bytes that completed a frame (the source's
//! timestamp) to the pose being ready, on one monotonic clock; it includes decoding, mapping,
//! resampling, calibration and `Pipeline::step`.
use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use anyhow::{bail, Context, Result};
use simucap_transport::recording::{RecordingHeader, RecordingWriter};
use simucap_transport::{Clock, Poll, Source};

use super::capture::{self, Engine, OutFrame, PipelineArgs, SimLink, TakeCollector};
use crate::util::{self, End, SourceArgs, SystemClock};

/// Live capture: device (or the built-in simulated performer) → calibration → pipeline → poses.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  simucap live --sim --seconds 10 --out poses.jsonl
  simucap live --serial /dev/ttyACM0 --calibration me.json --config full
  simucap live --udp 0.0.0.0:9000 --record session.simucap --view

Without --calibration the first second of standing still in --calibration-pose calibrates (the
built-in performer starts in a T-pose). Output: one JSON object per line and pose (stdout, or
--out FILE), in order:
  frame (index since calibration), time_us (µs, monotonic take time line), root [x,y,z] (m, y up),
  local [[x,y,z,w] x 24] (local joint rotations, joint -> parent, the root's global; Hamilton,
  x y z w order; simucap_body::Joint order), joints [[x,y,z] x 24] (global joint positions, m),
  contact [left,right] (foot contact probability), contact_force [[x,y,z],[x,y,z]] (N, world),
  present [6 booleans] (sensors present, simucap_body::Sensor order), latency_us (host latency:
  bytes arrived -> pose ready), timings_ns {normalise, nets, physics, tsn, total} (pipeline stages).
Once a second stderr shows the pose rate, latency p50/p99, wire errors and the pipeline's health.
With --view the poses go to the viewer (and to --out if given, not to stdout).")]
pub struct Args {
    #[command(flatten)]
    pub source: LiveSource,
    /// Baud rate for --serial (ignored by USB CDC devices and ptys).
    #[arg(long, value_name = "B", default_value_t = 115_200)]
    pub baud: u32,
    /// --sim: samples per second of the simulated device.
    #[arg(long, value_name = "HZ", default_value_t = 60, value_parser = clap::value_parser!(u16).range(1..=2000))]
    pub sim_rate: u16,
    /// --sim: script seed of the built-in performer.
    #[arg(long, value_name = "SEED", default_value_t = 1)]
    pub performer_seed: u64,
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// Write the poses (JSON lines) to FILE instead of stdout.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Stop after S seconds (default: until Ctrl-C or the source ends).
    #[arg(long, value_name = "S", value_parser = util::positive)]
    pub seconds: Option<f64>,
    /// Also write the raw stream, losslessly, to a recording (firmware-protocol/RECORDING.md).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Show the live viewer (needs a display).
    #[arg(long)]
    pub view: bool,
}

/// Where `live` reads from.
#[derive(clap::Args, Debug, Clone)]
#[group(required = true, multiple = false)]
pub struct LiveSource {
    /// Serial port or pty path (e.g. /dev/ttyACM0).
    #[arg(long, value_name = "PATH")]
    pub serial: Option<PathBuf>,
    /// UDP address to listen on (e.g. 0.0.0.0:9000).
    #[arg(long, value_name = "ADDR")]
    pub udp: Option<String>,
    /// USB HID device, vendor:product in hex (e.g. 1209:0001).
    #[arg(long, value_name = "VID:PID", value_parser = util::vid_pid)]
    pub hid: Option<(u16, u16)>,
    /// The built-in simulated performer, in process, over the real wire protocol.
    #[arg(long)]
    pub sim: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let s = &args.source;
    let source = if s.sim {
        SourceSpec::Sim {
            seed: args.performer_seed,
            rate_hz: args.sim_rate,
        }
    } else {
        SourceSpec::Device {
            args: SourceArgs {
                serial: s.serial.clone(),
                udp: s.udp.clone(),
                hid: s.hid,
            },
            baud: args.baud,
        }
    };
    let json = match (&args.out, args.view) {
        (Some(p), _) => JsonOut::File(p.clone()),
        (None, false) => JsonOut::Stdout,
        (None, true) => JsonOut::None,
    };
    let opts = SessionOpts {
        label: "live",
        source,
        pipeline: args.pipeline,
        seconds: args.seconds,
        record: args.record,
        json,
        collect_take: false,
        view: args.view,
    };
    run_session(opts).map(|_| ())
}

/// Where bytes come from.
#[derive(Debug, Clone)]
pub enum SourceSpec {
    /// A serial port, UDP socket or HID device.
    Device { args: SourceArgs, baud: u32 },
    /// The built-in performer in process ([`SimLink`]).
    Sim { seed: u64, rate_hz: u16 },
    /// A recording, paced by its timestamps at `speed` (0: as fast as possible).
    Replay { path: PathBuf, speed: f64 },
}

/// Where the JSON lines go.
#[derive(Debug, Clone)]
pub enum JsonOut {
    None,
    Stdout,
    File(PathBuf),
}

/// What a session does.
#[derive(Debug, Clone)]
pub struct SessionOpts {
    /// Prefix of the status lines (`live`, `demo`, ...).
    pub label: &'static str,
    pub source: SourceSpec,
    pub pipeline: PipelineArgs,
    pub seconds: Option<f64>,
    pub record: Option<PathBuf>,
    pub json: JsonOut,
    /// Keep every pose for a take (`demo` writes it).
    pub collect_take: bool,
    pub view: bool,
}

/// What a session ended with.
pub struct SessionEnd {
    pub end: End,
    /// The take, when collected (`None` if no pose was produced).
    pub take: Option<simucap_export::Take>,
    pub poses: u64,
    /// Latency over the whole session: (p50, p99, max), µs.
    pub latency_us: (u64, u64, u64),
    /// Poses per second over the session (first to last pose).
    pub rate_hz: f64,
}

/// Bounded queue with drop-oldest and a blocking pop (the JSON writer's input).
pub struct OutQueue<T> {
    state: Mutex<(VecDeque<T>, bool, u64)>,
    cv: Condvar,
    cap: usize,
}

impl<T> OutQueue<T> {
    /// At most `cap` items (at least 1).
    pub fn new(cap: usize) -> OutQueue<T> {
        OutQueue {
            state: Mutex::new((VecDeque::new(), false, 0)),
            cv: Condvar::new(),
            cap: cap.max(1),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, (VecDeque<T>, bool, u64)> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Queues `item`; when full the oldest item is dropped (counted). Never waits for the consumer.
    pub fn push(&self, item: T) {
        let evicted = {
            let mut s = self.lock();
            let e = if s.0.len() >= self.cap {
                s.2 += 1;
                s.0.pop_front()
            } else {
                None
            };
            s.0.push_back(item);
            e
        };
        drop(evicted);
        self.cv.notify_one();
    }

    /// No more items will come.
    pub fn close(&self) {
        self.lock().1 = true;
        self.cv.notify_all();
    }

    /// The oldest item, waiting up to `timeout`; `Err(())` once closed and empty.
    #[allow(clippy::result_unit_err)]
    pub fn pop(&self, timeout: Duration) -> std::result::Result<Option<T>, ()> {
        let mut s = self.lock();
        if s.0.is_empty() && !s.1 {
            s = match self.cv.wait_timeout(s, timeout) {
                Ok((g, _)) => g,
                Err(p) => p.into_inner().0,
            };
        }
        match s.0.pop_front() {
            Some(x) => Ok(Some(x)),
            None if s.1 => Err(()),
            None => Ok(None),
        }
    }

    /// Items dropped because the consumer was slow.
    pub fn dropped(&self) -> u64 {
        self.lock().2
    }

    /// Whether nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.lock().0.is_empty()
    }
}

/// Latency histogram: 5 µs bins up to 100 ms, fixed memory (percentiles over any session length).
pub struct LatencyHist {
    bins: Vec<u32>,
    count: u64,
    max: u64,
}

const BIN_US: u64 = 5;
const BINS: usize = 20_000;

impl Default for LatencyHist {
    fn default() -> Self {
        LatencyHist {
            bins: vec![0; BINS + 1],
            count: 0,
            max: 0,
        }
    }
}

impl LatencyHist {
    /// Adds one latency, µs.
    pub fn add(&mut self, us: u64) {
        let b = ((us / BIN_US) as usize).min(BINS);
        if let Some(x) = self.bins.get_mut(b) {
            *x = x.saturating_add(1);
        }
        self.count += 1;
        self.max = self.max.max(us);
    }

    /// Values added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The `q` quantile (0..=1), µs (upper edge of its bin; the maximum for the overflow bin).
    pub fn quantile(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= rank {
                return if i == BINS {
                    self.max
                } else {
                    ((i as u64 + 1) * BIN_US).min(self.max)
                };
            }
        }
        self.max
    }

    /// Empties it.
    pub fn clear(&mut self) {
        self.bins.iter_mut().for_each(|b| *b = 0);
        self.count = 0;
        self.max = 0;
    }
}

/// Percentile of a small sample (sorted in place), µs.
fn pct(v: &mut [u64], q: f64) -> u64 {
    if v.is_empty() {
        return 0;
    }
    v.sort_unstable();
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v.get(i).copied().unwrap_or(0)
}

fn ms(us: u64) -> f64 {
    us as f64 / 1000.0
}

/// Everything the capture thread needs besides the engine.
struct Capture {
    label: &'static str,
    source: Box<dyn Source>,
    pace: Option<f64>,
    clock: SystemClock,
    engine: Engine,
    recorder: Option<(PathBuf, RecordingWriter<BufWriter<File>>)>,
    out: Option<Arc<OutQueue<OutFrame>>>,
    view: Option<super::view::LiveFeed>,
    take: Option<TakeCollector>,
    deadline_us: Option<u64>,
    quit: Arc<AtomicBool>,
}

/// What the capture thread hands back.
struct CaptureEnd {
    end: End,
    take: Option<TakeCollector>,
    poses: u64,
    hist: LatencyHist,
    first_last_pose_us: Option<(u64, u64)>,
    body: simucap_body::Body,
    records: Option<(PathBuf, u64)>,
}

/// Opens the source named by `spec` (in the capture thread: sources need not be `Send`).
fn open(spec: &SourceSpec) -> Result<(Box<dyn Source>, String, Option<f64>)> {
    Ok(match spec {
        SourceSpec::Device { args, baud } => {
            let (src, info) = util::open_source(args, *baud)?;
            (src, info, None)
        }
        SourceSpec::Sim { seed, rate_hz } => {
            let link = SimLink::new(&simucap_body::Body::default(), *seed, *rate_hz)?;
            let info = link.info(*seed);
            (Box::new(link), info, None)
        }
        SourceSpec::Replay { path, speed } => {
            let src = simucap_transport::ReplaySource::open(path)?;
            let info = src.header().device_info.clone();
            (Box::new(src), info, Some(*speed))
        }
    })
}

/// Runs a capture session (see the module docs): returns once the source ends, `seconds` pass,
/// Ctrl-C, or the viewer closes.
pub fn run_session(opts: SessionOpts) -> Result<SessionEnd> {
    if opts.view {
        super::view::check_display()?;
    }
    let clock = SystemClock::new();
    let quit = Arc::new(AtomicBool::new(false));
    let out_queue = match opts.json {
        JsonOut::None => None,
        _ => Some(Arc::new(OutQueue::<OutFrame>::new(4096))),
    };
    let (feed, view_end) = if opts.view {
        let (f, v) = super::view::live_channels(&opts)?;
        (Some(f), Some(v))
    } else {
        (None, None)
    };
    let json_target: Option<Box<dyn Write + Send>> = match &opts.json {
        JsonOut::None => None,
        JsonOut::Stdout => Some(Box::new(std::io::stdout())),
        JsonOut::File(p) => {
            util::ensure_parent(p)?;
            Some(Box::new(
                File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
            ))
        }
    };

    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<String>>();
    let spec = opts.source.clone();
    let pipe = opts.pipeline.clone();
    let record = opts.record.clone();
    let label = opts.label;
    let q = out_queue.clone();
    let quit_c = quit.clone();
    let seconds = opts.seconds;
    let collect = opts.collect_take;
    let capture = std::thread::Builder::new()
        .name("capture".into())
        .spawn(move || -> Result<CaptureEnd> {
            let setup = (|| -> Result<Capture> {
                let engine = pipe.engine()?;
                let fps = engine.fps();
                let (source, info, pace) = open(&spec)?;
                let recorder = match &record {
                    Some(path) => {
                        util::ensure_parent(path)?;
                        let file = File::create(path)
                            .with_context(|| format!("cannot create {}", path.display()))?;
                        let header = RecordingHeader::new(util::unix_now_us(), info.clone());
                        let w = RecordingWriter::new(BufWriter::new(file), &header)
                            .with_context(|| format!("cannot write {}", path.display()))?;
                        Some((path.clone(), w))
                    }
                    None => None,
                };
                let _ = ready_tx.send(Ok(info.clone()));
                Ok(Capture {
                    label,
                    source,
                    pace,
                    clock,
                    engine,
                    recorder,
                    out: q,
                    view: feed.map(|mut f| {
                        f.set_info(&info);
                        f
                    }),
                    take: collect.then(|| TakeCollector::new(fps)),
                    deadline_us: None,
                    quit: quit_c,
                })
            })();
            let mut cap = match setup {
                Ok(c) => c,
                Err(e) => {
                    let msg = format!("{e:#}");
                    let _ = ready_tx.send(Err(e));
                    bail!("{msg}");
                }
            };
            if let Some(s) = seconds {
                cap.deadline_us = Some(cap.clock.now_us() + util::seconds_to_us(s)?);
            }
            let r = capture_loop(&mut cap);
            if let Some(q) = &cap.out {
                q.close();
            }
            r
        })
        .context("cannot start the capture thread")?;

    // Wait until the source and the pipeline are open (or failed).
    let info = match ready_rx.recv() {
        Ok(Ok(info)) => info,
        Ok(Err(e)) => {
            let _ = capture.join();
            return Err(e);
        }
        Err(_) => {
            return match capture.join() {
                Ok(Err(e)) => Err(e),
                _ => bail!("the capture thread stopped before it started"),
            }
        }
    };
    eprintln!(
        "{}: reading {}; {} pipeline from {}{}",
        opts.label,
        info.replace('\n', " "),
        opts.pipeline.config,
        opts.pipeline.models_dir().display(),
        match &opts.pipeline.calibration {
            Some(p) => format!(", calibration {}", p.display()),
            None => format!(
                ", calibrating automatically: stand still in {} for {} s",
                opts.pipeline
                    .calibration_pose
                    .pose()
                    .name()
                    .replace('_', "-"),
                capture::AUTO_CALIBRATION_SECONDS
            ),
        }
    );

    // Output: JSON lines on a writer (its own thread when the viewer needs the main thread).
    let writer = match (json_target, out_queue.clone()) {
        (Some(target), Some(q)) => {
            let quit_w = quit.clone();
            let run = move || write_json(target, &q, &quit_w);
            if view_end.is_some() {
                Some(Writer::Thread(
                    std::thread::Builder::new()
                        .name("json-out".into())
                        .spawn(run)
                        .context("cannot start the output thread")?,
                ))
            } else {
                Some(Writer::Inline(Box::new(run)))
            }
        }
        _ => None,
    };
    let mut out_result: Result<()> = Ok(());
    match (view_end, writer) {
        (Some(v), w) => {
            let r = super::view::run_viewer(v, quit.clone());
            quit.store(true, Ordering::SeqCst);
            if let Some(Writer::Thread(t)) = w {
                out_result = t
                    .join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("the output thread panicked")));
            }
            r?;
        }
        (None, Some(Writer::Inline(run))) => out_result = run(),
        (None, Some(Writer::Thread(t))) => {
            out_result = t
                .join()
                .unwrap_or_else(|_| Err(anyhow::anyhow!("the output thread panicked")))
        }
        (None, None) => {}
    }
    if out_result.is_err() {
        quit.store(true, Ordering::SeqCst);
    }
    let end = capture
        .join()
        .map_err(|_| anyhow::anyhow!("the capture thread panicked"))??;
    out_result?;

    let dropped = out_queue.as_ref().map_or(0, |q| q.dropped());
    let (p50, p99, max) = (
        end.hist.quantile(0.5),
        end.hist.quantile(0.99),
        end.hist.max,
    );
    let rate_hz = match end.first_last_pose_us {
        Some((a, b)) if b > a && end.poses > 1 => (end.poses - 1) as f64 / ((b - a) as f64 * 1e-6),
        _ => 0.0,
    };
    eprintln!(
        "{}: ended ({}): {} poses at {:.1}/s, latency p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; output dropped {}{}",
        opts.label,
        end.end.as_str().replace('_', " "),
        end.poses,
        rate_hz,
        ms(p50),
        ms(p99),
        ms(max),
        dropped,
        match &end.records {
            Some((p, n)) => format!("; recorded {n} records to {}", p.display()),
            None => String::new(),
        }
    );
    let take = match end.take {
        Some(t) if !t.is_empty() => Some(t.into_take(end.body)),
        _ => None,
    };
    Ok(SessionEnd {
        end: end.end,
        take,
        poses: end.poses,
        latency_us: (p50, p99, max),
        rate_hz,
    })
}

enum Writer {
    Inline(Box<dyn FnOnce() -> Result<()>>),
    Thread(std::thread::JoinHandle<Result<()>>),
}

/// The output loop: JSON lines until the queue closes. A closed stdout (`| head`) ends the session
/// quietly.
fn write_json(
    target: Box<dyn Write + Send>,
    q: &OutQueue<OutFrame>,
    quit: &AtomicBool,
) -> Result<()> {
    let mut w = BufWriter::with_capacity(1 << 16, target);
    let mut line = String::with_capacity(4096);
    let r = (|| -> std::io::Result<()> {
        loop {
            match q.pop(Duration::from_millis(100)) {
                Ok(Some(f)) => {
                    line.clear();
                    capture::pose_json(&mut line, &f);
                    line.push('\n');
                    w.write_all(line.as_bytes())?;
                    if q.is_empty() {
                        w.flush()?;
                    }
                }
                Ok(None) => w.flush()?,
                Err(()) => return w.flush(),
            }
        }
    })();
    match r {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            quit.store(true, Ordering::SeqCst);
            Ok(())
        }
        Err(e) => {
            quit.store(true, Ordering::SeqCst);
            Err(anyhow::Error::from(e).context("cannot write the poses"))
        }
    }
}

/// The capture loop (capture thread).
fn capture_loop(cap: &mut Capture) -> Result<CaptureEnd> {
    let stop = util::stop_flag();
    let mut next_stats = cap.clock.now_us() + 1_000_000;
    let started = cap.clock.now_us();
    let mut hist = LatencyHist::default();
    let mut window: Vec<u64> = Vec::with_capacity(4096);
    let mut window_total: Vec<u64> = Vec::with_capacity(4096);
    let mut window_poses = 0u64;
    let mut window_start = started;
    let mut first_last: Option<(u64, u64)> = None;
    let mut last_health = simucap_pipeline::Health::default();
    let mut pace_origin: Option<(u64, u64)> = None;
    let mut announced_cal = false;
    let end = loop {
        if stop.load(Ordering::SeqCst) || cap.quit.load(Ordering::SeqCst) {
            break End::Interrupted;
        }
        let now = cap.clock.now_us();
        if matches!(cap.deadline_us, Some(d) if now >= d) {
            break End::Seconds;
        }
        if now >= next_stats {
            next_stats = now + 1_000_000;
            let span = now.saturating_sub(window_start).max(1);
            let line = status_line(
                cap,
                (now - started) as f64 * 1e-6,
                window_poses as f64 / (span as f64 * 1e-6),
                pct(&mut window, 0.5),
                pct(&mut window, 0.99),
                pct(&mut window_total, 0.5),
                &last_health,
            );
            eprintln!("{line}");
            if let Some(v) = &cap.view {
                v.status(&cap.engine, &line);
            }
            window.clear();
            window_total.clear();
            window_poses = 0;
            window_start = now;
        }
        if let Some(v) = &mut cap.view {
            if !v.connected() {
                break End::Interrupted;
            }
            v.commands(&mut cap.engine, &cap.clock, &mut cap.recorder)?;
        }
        let mut timeout = Duration::from_micros(
            100_000u64
                .min(next_stats.saturating_sub(now))
                .min(cap.deadline_us.map_or(u64::MAX, |d| d.saturating_sub(now))),
        );
        if timeout.is_zero() {
            timeout = Duration::from_micros(100);
        }
        let chunk = match cap.source.poll(&cap.clock, timeout) {
            Ok(Poll::Data(c)) => c,
            Ok(Poll::Idle) => continue,
            Ok(Poll::End) => break End::EndOfStream,
            Err(e) => return Err(anyhow::Error::from(e).context("the source failed")),
        };
        // Replay: pace by the recorded times, and measure latency from when the bytes are due.
        let chunk = match cap.pace {
            Some(speed) if speed > 0.0 => {
                let (wall0, rec0) = *pace_origin.get_or_insert((cap.clock.now_us(), chunk.t_us));
                let due = wall0 + (chunk.t_us.saturating_sub(rec0) as f64 / speed) as u64;
                while cap.clock.now_us() < due
                    && !stop.load(Ordering::SeqCst)
                    && !cap.quit.load(Ordering::SeqCst)
                {
                    cap.clock.sleep_until(due.min(cap.clock.now_us() + 50_000));
                }
                simucap_transport::Chunk {
                    t_us: cap.clock.now_us(),
                    bytes: chunk.bytes,
                }
            }
            Some(_) => simucap_transport::Chunk {
                t_us: cap.clock.now_us(),
                bytes: chunk.bytes,
            },
            None => chunk,
        };
        if let Some((path, w)) = &mut cap.recorder {
            w.push_chunk(&chunk, 0)
                .and_then(|_| w.flush())
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        let clock = cap.clock;
        let out = &cap.out;
        let view = &cap.view;
        let take = &mut cap.take;
        let hist_ref = &mut hist;
        let window_ref = &mut window;
        let window_total_ref = &mut window_total;
        let poses_ref = &mut window_poses;
        let fl = &mut first_last;
        let health = &mut last_health;
        cap.engine
            .push_chunk(&chunk, |f| {
                let now = clock.now_us();
                let lat = now.saturating_sub(f.arrival_us);
                hist_ref.add(lat);
                window_ref.push(lat);
                window_total_ref.push(f.pose.timings.total_ns / 1000);
                *poses_ref += 1;
                *health = f.pose.health;
                let (a, _) = fl.get_or_insert((now, now));
                *fl = Some((*a, now));
                if let Some(t) = take.as_mut() {
                    t.push(f.pose.time_us, capture::body_pose(&f.pose));
                }
                if out.is_some() || view.is_some() {
                    let mut f = f.clone();
                    f.latency_us = lat;
                    if let Some(v) = view {
                        v.pose(&f);
                    }
                    if let Some(q) = out {
                        q.push(f);
                    }
                }
            })
            .context("the pipeline failed")?;
        if let Some(v) = &mut cap.view {
            v.raw(&cap.engine, chunk.t_us);
        }
        if !announced_cal {
            if let Some(at) = cap.engine.counters().calibrated_at_us {
                announced_cal = true;
                if let Some(c) = cap.engine.calibration() {
                    eprintln!(
                        "{}: calibrated at {:.2} s ({}, heading {:.1}°)",
                        cap.label,
                        at.saturating_sub(started) as f64 * 1e-6,
                        c.pose.name().replace('_', "-"),
                        c.heading_yaw.to_degrees()
                    );
                }
            }
        }
    };
    let records = match cap.recorder.take() {
        Some((path, w)) => {
            let n = w.records();
            w.finish()
                .with_context(|| format!("cannot write {}", path.display()))?;
            Some((path, n))
        }
        None => None,
    };
    Ok(CaptureEnd {
        end,
        take: cap.take.take(),
        poses: cap.engine.counters().poses,
        hist,
        first_last_pose_us: first_last,
        body: cap.engine.body().clone(),
        records,
    })
}

/// The once-a-second status line.
fn status_line(
    cap: &Capture,
    t_s: f64,
    rate: f64,
    p50_us: u64,
    p99_us: u64,
    pipe_p50_us: u64,
    h: &simucap_pipeline::Health,
) -> String {
    let e = &cap.engine;
    let w = e.wire_stats();
    let c = e.counters();
    let wire = format!(
        "wire {} crc, {} lost, {} dup{}",
        w.crc_errors,
        w.lost,
        w.duplicates,
        if c.gaps + c.restarts + c.late > 0 {
            format!(
                ", {} gaps, {} restarts, {} late",
                c.gaps, c.restarts, c.late
            )
        } else {
            String::new()
        }
    );
    if c.samples == 0 {
        return format!("{}: {t_s:6.1} s  waiting for samples  ({wire})", cap.label);
    }
    if let Some((n, need, worst)) = e.calibration_progress() {
        let moving = match worst {
            Some((s, r)) if n < need => format!(", {} moving ({r:.1}x the limit)", s.name()),
            _ => String::new(),
        };
        return format!(
            "{}: {t_s:6.1} s  calibrating: stand still ({n}/{need} frames{moving})  ({wire})",
            cap.label
        );
    }
    let dropped = cap.out.as_ref().map_or(0, |q| q.dropped());
    format!(
        "{}: {t_s:6.1} s  {rate:6.1} poses/s  latency p50 {:.3} ms p99 {:.3} ms (pipeline p50 {:.3} ms)  {wire}  health: {} held, {} missing now, {} time gaps, {} physics fallbacks, {} guards{}{}",
        cap.label,
        ms(p50_us),
        ms(p99_us),
        ms(pipe_p50_us),
        h.held_sensor_samples,
        h.sensors_missing_now,
        h.time_gaps,
        h.physics_fallbacks,
        h.non_finite_guards,
        if dropped > 0 { format!("  output dropped {dropped}") } else { String::new() },
        if e.assumed_order() { "  (no Hello: sensors read in pelvis, lleg, rleg, head, lforearm, rforearm order)" } else { "" },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_quantiles() {
        let mut h = LatencyHist::default();
        for us in 1..=1000u64 {
            h.add(us);
        }
        assert_eq!(h.count(), 1000);
        assert!(h.quantile(0.5).abs_diff(500) <= BIN_US);
        assert!(h.quantile(0.99).abs_diff(990) <= BIN_US);
        assert_eq!(h.quantile(1.0), 1000);
        h.add(10_000_000); // beyond the last bin: the maximum
        assert_eq!(h.quantile(1.0), 10_000_000);
        h.clear();
        assert_eq!(h.quantile(0.5), 0);
    }

    #[test]
    fn out_queue_drops_oldest_and_closes() {
        let q = OutQueue::new(3);
        for i in 0..5 {
            q.push(i);
        }
        assert_eq!(q.dropped(), 2);
        q.close();
        let mut got = Vec::new();
        while let Ok(x) = q.pop(Duration::from_millis(1)) {
            got.extend(x);
        }
        assert_eq!(got, vec![2, 3, 4]);
    }
}
