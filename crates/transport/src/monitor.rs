//! Stream statistics for `sniff` and `replay`: the wire crate's [`StreamDecoder`] plus what a person
//! watching a link wants to know (rates, device info, per-sensor validity).
//!
//! Rates are measured on the *host* time line (chunk timestamps), so they show what actually arrived
//! and when: `rate_hz = (n - 1) / (t_last - t_first)` over the Sample frames received. The device's
//! own rate, from the Samples' device timestamps, is reported beside it (`device_rate_hz`); the two
//! differ when frames are lost or the host and device clocks drift.
use simucap_wire::{
    Event, HelloRepr, Message, StatusRepr, StreamDecoder, StreamStats, MAX_SENSORS,
};

use crate::Chunk;

/// What a [`Monitor`] knows about the device (from its last Hello).
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceInfo {
    /// The Hello itself.
    pub hello: HelloRepr,
}

impl DeviceInfo {
    /// The device name (invalid UTF-8 replaced).
    pub fn name(&self) -> String {
        String::from_utf8_lossy(self.hello.name_bytes()).into_owned()
    }
}

/// A snapshot of everything counted so far.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Sample frames received (this is what `--frames N` counts).
    pub frames: u64,
    /// All valid frames received (Hello, Sample, Status, Ack, Pong, unknown types).
    pub frames_total: u64,
    /// Hello frames.
    pub hello_frames: u64,
    /// Status frames.
    pub status_frames: u64,
    /// The decoder's counters (CRC, COBS and other errors, gaps, duplicates, reordered, bytes).
    pub stream: StreamStats,
    /// Sample rate on the host time line, Hz (0 with fewer than two samples).
    pub rate_hz: f64,
    /// Sample rate on the device time line, Hz (0 with fewer than two samples).
    pub device_rate_hz: f64,
    /// Per sensor (in the device's order): rate of samples in which the sensor had any valid field, Hz.
    pub per_sensor_hz: Vec<f64>,
    /// Host time from the first to the last byte received, seconds.
    pub duration_s: f64,
    /// The device, once a Hello has been seen.
    pub device: Option<DeviceInfo>,
    /// The last Status received.
    pub last_status: Option<StatusRepr>,
}

/// Decodes a stream and keeps statistics; see the module docs.
#[derive(Debug, Clone)]
pub struct Monitor {
    decoder: StreamDecoder,
    sample_limit: Option<u64>,
    samples: u64,
    frames_total: u64,
    hellos: u64,
    statuses: u64,
    first_byte_us: Option<u64>,
    last_byte_us: u64,
    first_sample: Option<(u64, u64)>,
    last_sample: (u64, u64),
    sensor_count: usize,
    valid_per_sensor: [u64; MAX_SENSORS],
    device: Option<DeviceInfo>,
    last_status: Option<StatusRepr>,
}

impl Default for Monitor {
    fn default() -> Self {
        Self::new(None)
    }
}

impl Monitor {
    /// A monitor that stops taking bytes after `sample_limit` Sample frames (if given).
    pub fn new(sample_limit: Option<u64>) -> Self {
        Monitor {
            decoder: StreamDecoder::new(),
            sample_limit,
            samples: 0,
            frames_total: 0,
            hellos: 0,
            statuses: 0,
            first_byte_us: None,
            last_byte_us: 0,
            first_sample: None,
            last_sample: (0, 0),
            sensor_count: 0,
            valid_per_sensor: [0; MAX_SENSORS],
            device: None,
            last_status: None,
        }
    }

    /// True once the sample limit is reached; further bytes are ignored.
    pub fn done(&self) -> bool {
        matches!(self.sample_limit, Some(n) if self.samples >= n)
    }

    /// Feeds one chunk. Stops exactly at the frame that reaches the sample limit (the rest of the
    /// chunk is not decoded). Returns [`Monitor::done`].
    pub fn push(&mut self, chunk: &Chunk) -> bool {
        self.push_bytes(chunk.t_us, &chunk.bytes)
    }

    /// Feeds bytes received at host time `t_us`.
    pub fn push_bytes(&mut self, t_us: u64, bytes: &[u8]) -> bool {
        if self.done() || bytes.is_empty() {
            return self.done();
        }
        self.first_byte_us.get_or_insert(t_us);
        self.last_byte_us = t_us;
        let mut rest = bytes;
        while !rest.is_empty() && !self.done() {
            let (ev, r) = self.decoder.feed(rest);
            rest = r;
            let Some(Event::Frame { message, .. }) = ev else {
                continue;
            };
            self.frames_total += 1;
            match message {
                Message::Sample(s) => {
                    self.samples += 1;
                    self.first_sample.get_or_insert((t_us, s.timestamp_us));
                    self.last_sample = (t_us, s.timestamp_us);
                    self.sensor_count = self.sensor_count.max(s.sensor_count as usize);
                    for (count, sensor) in self.valid_per_sensor.iter_mut().zip(s.sensors()) {
                        if sensor.valid != 0 && !sensor.error {
                            *count += 1;
                        }
                    }
                }
                Message::Hello(h) => {
                    self.hellos += 1;
                    self.device = Some(DeviceInfo { hello: *h });
                }
                Message::Status(st) => {
                    self.statuses += 1;
                    self.last_status = Some(*st);
                }
                _ => {}
            }
        }
        self.done()
    }

    /// The decoder's counters.
    pub fn stream_stats(&self) -> &StreamStats {
        self.decoder.stats()
    }

    /// Sample frames so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Everything counted so far.
    pub fn summary(&self) -> Summary {
        let rate = |span_us: u64| {
            if self.samples >= 2 && span_us > 0 {
                (self.samples - 1) as f64 / (span_us as f64 * 1e-6)
            } else {
                0.0
            }
        };
        let (host_span, dev_span) = match self.first_sample {
            Some((h0, d0)) => (
                self.last_sample.0.saturating_sub(h0),
                self.last_sample.1.saturating_sub(d0),
            ),
            None => (0, 0),
        };
        let rate_hz = rate(host_span);
        let per_sensor_hz = self
            .valid_per_sensor
            .iter()
            .take(self.sensor_count)
            .map(|&n| {
                if self.samples > 0 {
                    rate_hz * n as f64 / self.samples as f64
                } else {
                    0.0
                }
            })
            .collect();
        Summary {
            frames: self.samples,
            frames_total: self.frames_total,
            hello_frames: self.hellos,
            status_frames: self.statuses,
            stream: *self.decoder.stats(),
            rate_hz,
            device_rate_hz: rate(dev_span),
            per_sensor_hz,
            duration_s: self
                .first_byte_us
                .map_or(0.0, |t0| self.last_byte_us.saturating_sub(t0) as f64 * 1e-6),
            device: self.device.clone(),
            last_status: self.last_status,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod tests {
    use super::*;
    use crate::sim::{DemoModel, SimDevice};

    fn stream(rate: u16, seconds: u64) -> Vec<(u64, Vec<u8>)> {
        let mut dev = SimDevice::new(DemoModel::default(), rate).unwrap();
        dev.power_on(0);
        let mut out = Vec::new();
        let mut t = 0;
        while t < seconds * 1_000_000 {
            dev.poll(t, |f| out.push((t, f.to_vec()))).unwrap();
            t += 1000;
        }
        out
    }

    #[test]
    fn counts_rates_and_device_info() {
        let mut m = Monitor::new(None);
        for (t, f) in stream(120, 3) {
            m.push_bytes(t, &f);
        }
        let s = m.summary();
        assert_eq!(s.frames, 360);
        assert_eq!(s.status_frames, 3);
        assert_eq!(s.hello_frames, 1);
        assert_eq!(s.frames_total, 364);
        assert_eq!(s.stream.errors(), 0);
        assert_eq!(s.stream.lost, 0);
        // Host and device time lines agree up to the 1 ms poll step.
        assert!((s.rate_hz - 120.0).abs() < 0.2, "{}", s.rate_hz);
        assert!(
            (s.device_rate_hz - 120.0).abs() < 0.2,
            "{}",
            s.device_rate_hz
        );
        assert_eq!(s.per_sensor_hz.len(), 6);
        let dev = s.device.unwrap();
        assert_eq!(dev.name(), "simucap demo device");
        assert_eq!(dev.hello.sample_rate_hz, 120);
    }

    #[test]
    fn stops_exactly_at_the_limit_even_inside_a_chunk() {
        let all: Vec<u8> = stream(100, 2).into_iter().flat_map(|(_, f)| f).collect();
        let mut m = Monitor::new(Some(57));
        assert!(m.push_bytes(5, &all));
        assert_eq!(m.summary().frames, 57);
        assert!(m.push_bytes(6, &all));
        assert_eq!(m.summary().frames, 57);
    }
}
