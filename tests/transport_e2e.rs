//! End-to-end tests of the `simucap` binary: simulated device → (pty | socat pair | UDP) → sniff /
//! record → replay. Tests that need socat skip with a message when it is not installed
//! (`apt-get install -y socat`).
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_simucap");

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("simucap-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Kills the child when dropped (a failing test leaves no process behind).
struct Guard(Child);
impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Waits for a child with a timeout; returns (status ok, stdout, stderr).
fn finish(mut g: Guard, timeout: Duration) -> (bool, String, String) {
    let start = Instant::now();
    loop {
        if let Some(status) = g.0.try_wait().unwrap() {
            let mut out = String::new();
            let mut err = String::new();
            if let Some(mut s) = g.0.stdout.take() {
                s.read_to_string(&mut out).unwrap();
            }
            if let Some(mut s) = g.0.stderr.take() {
                s.read_to_string(&mut err).unwrap();
            }
            return (status.success(), out, err);
        }
        assert!(
            start.elapsed() < timeout,
            "process did not finish within {timeout:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Ends a running sniff or record with SIGINT (what Ctrl-C sends) once the link has drained, and collects it.
fn interrupt(g: Guard) -> (bool, String, String) {
    std::thread::sleep(Duration::from_millis(1000));
    // The shell's built-in kill: no procps needed.
    let st = Command::new("sh")
        .arg("-c")
        .arg(format!("kill -INT {}", g.0.id()))
        .status()
        .unwrap();
    assert!(st.success());
    finish(g, Duration::from_secs(10))
}

fn last_json(stdout: &str) -> Value {
    let line = stdout
        .lines()
        .rfind(|l| l.starts_with('{'))
        .expect("no JSON line");
    serde_json::from_str(line).unwrap()
}

fn summary(stdout: &str) -> Value {
    let v = last_json(stdout);
    assert_eq!(v["type"], "summary", "{v}");
    v
}

fn u(v: &Value, k: &str) -> u64 {
    v[k].as_u64()
        .unwrap_or_else(|| panic!("{k} missing in {v}"))
}

/// A socat pty pair; returns the two link paths.
fn socat_pair(dir: &Path) -> Option<(Guard, PathBuf, PathBuf)> {
    if Command::new("socat")
        .arg("-V")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_err()
    {
        eprintln!("SKIP: socat is not installed (apt-get install -y socat)");
        return None;
    }
    let a = dir.join("A");
    let b = dir.join("B");
    let child = Command::new("socat")
        .arg("-d")
        .arg("-d")
        .arg(format!("pty,raw,echo=0,link={}", a.display()))
        .arg(format!("pty,raw,echo=0,link={}", b.display()))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let g = Guard(child);
    let start = Instant::now();
    while !(a.exists() && b.exists()) {
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "socat did not create the ptys"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    Some((g, a, b))
}

/// Starts `sniff` on `path` and waits until it has the port open.
fn start_sniff(path: &Path, extra: &[&str]) -> Guard {
    let mut child = Command::new(BIN)
        .args(["sniff", "--serial"])
        .arg(path)
        .args(extra)
        .arg("--json")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // sniff prints "sniff: reading ..." on stderr once the port is open.
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    assert!(line.starts_with("sniff: reading"), "{line}");
    // Keep draining stderr so the child never blocks on it.
    std::thread::spawn(move || {
        let mut sink = String::new();
        let _ = err.read_to_string(&mut sink);
    });
    Guard(child)
}

fn simulate_json(target: &[&str], extra: &[&str]) -> Value {
    let out = Command::new(BIN)
        .arg("simulate")
        .args(target)
        .args(extra)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    last_json(&String::from_utf8_lossy(&out.stdout))
}

#[test]
fn clean_socat_link_delivers_every_frame() {
    let dir = tmp_dir("clean");
    let Some((_socat, a, b)) = socat_pair(&dir) else {
        return;
    };
    let sniff = start_sniff(&b, &["--seconds", "20"]);
    let sim = simulate_json(
        &["--serial", a.to_str().unwrap()],
        &["--rate", "200", "--seconds", "3"],
    );
    assert_eq!(u(&sim, "samples"), 600);
    let (ok, out, _) = interrupt(sniff);
    assert!(ok);
    let s = summary(&out);
    eprintln!("clean: {s}");
    assert_eq!(s["end"], "interrupted", "Ctrl-C ends sniff with a summary");
    assert_eq!(u(&s, "frames"), 600);
    assert_eq!(u(&s, "frames_total"), u(&sim, "frames"));
    assert_eq!(u(&s, "crc_errors"), 0);
    assert_eq!(u(&s, "errors"), 0);
    assert_eq!(u(&s, "gaps"), 0);
    assert_eq!(s["device"]["sample_rate_hz"], 200);
    assert_eq!(s["device"]["sensor_count"], 6);
    let rate = s["rate_hz"].as_f64().unwrap();
    assert!((rate - 200.0).abs() < 4.0, "rate {rate}");
}

#[test]
fn dropped_frames_show_up_as_gaps() {
    let dir = tmp_dir("drop");
    let Some((_socat, a, b)) = socat_pair(&dir) else {
        return;
    };
    let sniff = start_sniff(&b, &["--seconds", "20"]);
    let sim = simulate_json(
        &["--serial", a.to_str().unwrap()],
        &[
            "--rate",
            "200",
            "--seconds",
            "4",
            "--drop",
            "0.1",
            "--seed",
            "11",
        ],
    );
    let (ok, out, _) = interrupt(sniff);
    assert!(ok);
    let s = summary(&out);
    eprintln!("drop: {s}\nsim: {sim}");
    let sent = u(&sim, "frames") as f64; // frames the device produced (before the fault injector)
    let dropped = u(&sim["faults"], "dropped") as f64;
    let gaps = u(&s, "gaps") as f64;
    // The injector's drop count is Binomial(n, 0.1): within 5 standard deviations of n p.
    let (p, sd) = (0.1, (sent * 0.1 * 0.9).sqrt());
    assert!(
        (dropped - sent * p).abs() < 5.0 * sd,
        "dropped {dropped} of {sent}"
    );
    // Every drop but one at the very start or end is seen as a lost sequence number.
    assert!(
        gaps <= dropped && gaps >= dropped - 3.0,
        "gaps {gaps}, dropped {dropped}"
    );
    assert!((gaps - sent * p).abs() < 5.0 * sd + 3.0);
    assert_eq!(u(&s, "frames_total") as f64, sent - dropped);
    assert_eq!(u(&s, "crc_errors"), 0);
}

#[test]
fn corrupted_frames_show_up_as_crc_errors() {
    let dir = tmp_dir("corrupt");
    let Some((_socat, a, b)) = socat_pair(&dir) else {
        return;
    };
    let sniff = start_sniff(&b, &["--seconds", "20"]);
    let sim = simulate_json(
        &["--serial", a.to_str().unwrap()],
        &[
            "--rate",
            "100",
            "--seconds",
            "3",
            "--corrupt",
            "0.05",
            "--seed",
            "5",
        ],
    );
    let (ok, out, _) = interrupt(sniff);
    assert!(ok);
    let s = summary(&out);
    eprintln!("corrupt: {s}\nsim: {sim}");
    let corrupted = u(&sim["faults"], "corrupted");
    assert!(corrupted > 0);
    assert!(u(&s, "crc_errors") > 0);
    // A flipped bit is always detected: as a CRC error, or as a COBS / length error when it hit a
    // COBS code byte. Nothing corrupted is delivered as a good frame.
    assert!(
        u(&s, "errors") >= corrupted - 1 && u(&s, "errors") <= corrupted,
        "{s}"
    );
    assert_eq!(u(&s, "frames_total") + u(&s, "errors"), u(&sim, "frames"));
}

#[test]
fn pty_simulator_and_sniff_frames_600() {
    let mut sim = Command::new(BIN)
        .args(["simulate", "--pty", "--rate", "200", "--seconds", "15"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(sim.stdout.take().unwrap());
    let _sim = Guard(sim);
    let mut path = String::new();
    lines.read_line(&mut path).unwrap();
    let path = path.trim();
    assert!(
        path.starts_with("/dev/"),
        "first line is the pty path: {path:?}"
    );
    let out = Command::new(BIN)
        .args(["sniff", "--serial", path, "--frames", "600", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = summary(&String::from_utf8_lossy(&out.stdout));
    eprintln!("pty: {s}");
    assert_eq!(s["end"], "frames");
    assert_eq!(u(&s, "frames"), 600);
    assert_eq!(u(&s, "crc_errors"), 0);
    assert_eq!(u(&s, "errors"), 0);
    assert_eq!(u(&s, "gaps"), 0);
    // The device powers on when the pty is opened, so its Hello is the first thing sniff sees.
    assert_eq!(u(&s, "hello_frames"), 1);
    assert_eq!(s["device"]["sample_rate_hz"], 200);
    let rate = s["rate_hz"].as_f64().unwrap();
    assert!(
        (rate - 200.0).abs() <= 4.0,
        "rate {rate} not within 2% of 200 Hz"
    );
}

#[test]
fn udp_record_then_replay_gives_the_same_counts() {
    let dir = tmp_dir("udp");
    let file = dir.join("s.simucap");
    // Pick a free port by binding 0, then release it for the recorder.
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let mut rec = Command::new(BIN)
        .args([
            "record",
            "--udp",
            &addr,
            "--seconds",
            "30",
            "--json",
            "--out",
        ])
        .arg(&file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(rec.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    assert!(line.starts_with("record: writing"), "{line}");
    let rec = Guard(rec);
    let sim = simulate_json(
        &["--udp", &addr],
        &[
            "--rate",
            "100",
            "--seconds",
            "1.5",
            "--duplicate",
            "0.05",
            "--seed",
            "3",
        ],
    );
    let (ok, out, _) = interrupt(rec);
    assert!(ok);
    let live = summary(&out);
    assert_eq!(u(&live, "frames"), 150);
    assert_eq!(u(&live, "duplicates"), u(&sim["faults"], "duplicated"));
    let out = Command::new(BIN)
        .args(["replay", "--speed", "0", "--json"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success());
    let rep = summary(&String::from_utf8_lossy(&out.stdout));
    eprintln!("record: {live}\nreplay: {rep}");
    for k in [
        "frames",
        "frames_total",
        "crc_errors",
        "gaps",
        "duplicates",
        "reordered",
        "bytes",
    ] {
        assert_eq!(rep[k], live[k], "{k}");
    }
    assert!((rep["rate_hz"].as_f64().unwrap() - live["rate_hz"].as_f64().unwrap()).abs() < 1e-6);
    assert_eq!(rep["torn_tail"], Value::Null);

    // Kill-safety: cut the file inside its last record; replay still works and reports the tail.
    let bytes = std::fs::read(&file).unwrap();
    let cut = dir.join("cut.simucap");
    std::fs::write(&cut, &bytes[..bytes.len() - 3]).unwrap();
    let out = Command::new(BIN)
        .args(["replay", "--speed", "0", "--json"])
        .arg(&cut)
        .output()
        .unwrap();
    assert!(out.status.success());
    let torn = summary(&String::from_utf8_lossy(&out.stdout));
    assert!(torn["torn_tail"].is_object(), "{torn}");
    assert_eq!(u(&torn, "records"), u(&rep, "records") - 1);
}

#[test]
fn errors_are_one_line_and_non_zero() {
    for args in [
        &["sniff", "--serial", "/dev/does-not-exist"][..],
        &["sniff", "--replay", "/nonexistent/file.simucap"],
        &["simulate", "--pty", "--rate", "abc"],
        &["simulate", "--udp", "127.0.0.1:9", "--drop", "2"],
        &["sniff", "--hid", "zz:12"],
        &["replay", "Cargo.toml"],
        &["sniff"],
    ] {
        let out = Command::new(BIN).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error"), "{args:?}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("backtrace"),
            "{err}"
        );
    }
    for cmd in ["devices", "simulate", "sniff", "record", "replay"] {
        let out = Command::new(BIN).args([cmd, "--help"]).output().unwrap();
        assert!(out.status.success());
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Example"),
            "{cmd} --help has an example"
        );
    }
}

#[test]
fn a_recorder_killed_mid_stream_leaves_a_readable_file() {
    let dir = tmp_dir("kill");
    let file = dir.join("k.simucap");
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let mut rec = Command::new(BIN)
        .args(["record", "--udp", &addr, "--out"])
        .arg(&file)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(rec.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    let mut rec = Guard(rec);
    let mut sim = Guard(
        Command::new(BIN)
            .args([
                "simulate",
                "--udp",
                &addr,
                "--rate",
                "200",
                "--seconds",
                "5",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(1200));
    rec.0.kill().unwrap(); // SIGKILL: no chance to flush or finish
    rec.0.wait().unwrap();
    let _ = sim.0.kill();
    let out = Command::new(BIN)
        .args(["replay", "--speed", "0", "--json"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = summary(&String::from_utf8_lossy(&out.stdout));
    eprintln!("killed recorder: {s}");
    assert!(u(&s, "frames") > 100, "{s}");
    assert_eq!(u(&s, "errors"), 0);
    assert_eq!(u(&s, "gaps"), 0);
}
