//! USB HID devices: 64-byte reports that carry the COBS byte stream (SPEC: `n (1..=63) | n bytes |
//! zero padding`), unwrapped with [`simucap_wire::hid::unwrap`] and concatenated.
//!
//! [`HidSource`] works over any [`ReportReader`]: a real device through `hidapi` (its pure-Rust Linux
//! backend, `linux-native-basic-udev`, which needs neither libudev-dev nor libusb), or recorded
//! reports ([`RecordedReports`]) for tests and for machines without HID devices.
//!
//! A report ID, when the device's descriptor uses numbered reports, precedes the 64 bytes; hidapi
//! then returns 65 bytes and the first is stripped here.
use std::collections::VecDeque;
use std::time::Duration;

use simucap_wire::HID_REPORT_LEN;

use crate::{Chunk, Clock, Error, Poll, Source};

/// Reads one input report at a time.
pub trait ReportReader {
    /// Waits up to `timeout` for a report and copies it into `buf`: `Ok(Some(len))`, `Ok(None)` on
    /// timeout, `Err` when the device is gone. `buf` holds at least 65 bytes.
    fn read_report(&mut self, buf: &mut [u8], timeout: Duration) -> Result<Option<usize>, Error>;
    /// `true` once no report will ever come again (recorded reports exhausted).
    fn ended(&self) -> bool {
        false
    }
}

/// Reports given in advance (recorded), returned in order.
#[derive(Debug, Default, Clone)]
pub struct RecordedReports {
    reports: VecDeque<Vec<u8>>,
}

impl RecordedReports {
    /// Reports to replay, each as the device delivered it (with or without a report ID).
    pub fn new(reports: impl IntoIterator<Item = Vec<u8>>) -> Self {
        RecordedReports {
            reports: reports.into_iter().collect(),
        }
    }
}

impl ReportReader for RecordedReports {
    fn read_report(&mut self, buf: &mut [u8], _timeout: Duration) -> Result<Option<usize>, Error> {
        let Some(r) = self.reports.pop_front() else {
            return Ok(None);
        };
        let n = r.len().min(buf.len());
        buf[..n].copy_from_slice(&r[..n]);
        Ok(Some(n))
    }
    fn ended(&self) -> bool {
        self.reports.is_empty()
    }
}

/// Counters of a [`HidSource`].
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct HidStats {
    /// Reports read.
    pub reports: u64,
    /// Reports whose length byte was 0 or too large (skipped).
    pub bad_reports: u64,
}

/// A HID device as a byte-stream [`Source`].
#[derive(Debug)]
pub struct HidSource<R> {
    reader: R,
    buf: [u8; HID_REPORT_LEN + 1],
    stats: HidStats,
}

impl<R: ReportReader> HidSource<R> {
    /// Reads reports from `reader`.
    pub fn new(reader: R) -> Self {
        HidSource {
            reader,
            buf: [0; HID_REPORT_LEN + 1],
            stats: HidStats::default(),
        }
    }
    /// Counters.
    pub fn stats(&self) -> &HidStats {
        &self.stats
    }
}

impl<R: ReportReader> Source for HidSource<R> {
    fn poll(&mut self, clock: &dyn Clock, timeout: Duration) -> Result<Poll, Error> {
        let Some(n) = self.reader.read_report(&mut self.buf, timeout)? else {
            return Ok(if self.reader.ended() {
                Poll::End
            } else {
                Poll::Idle
            });
        };
        self.stats.reports += 1;
        let report = self.buf.get(..n).unwrap_or(&[]);
        // 65 bytes: a report ID came first.
        let report = if n == HID_REPORT_LEN + 1 {
            report.get(1..).unwrap_or(&[])
        } else {
            report
        };
        match simucap_wire::hid::unwrap(report) {
            Ok(bytes) => Ok(Poll::Data(Chunk {
                t_us: clock.now_us(),
                bytes: bytes.to_vec(),
            })),
            Err(_) => {
                self.stats.bad_reports += 1;
                Ok(Poll::Idle)
            }
        }
    }
}

/// A HID device found on this machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HidInfo {
    /// USB vendor id.
    pub vid: u16,
    /// USB product id.
    pub pid: u16,
    /// Manufacturer, product and serial strings, as far as known.
    pub description: String,
}

fn hid_err(what: &str, e: hidapi::HidError) -> Error {
    Error::Device(format!("{what}: {e}"))
}

/// Lists HID devices.
pub fn list_devices() -> Result<Vec<HidInfo>, Error> {
    let api = hidapi::HidApi::new().map_err(|e| hid_err("cannot list HID devices", e))?;
    Ok(api
        .device_list()
        .map(|d| HidInfo {
            vid: d.vendor_id(),
            pid: d.product_id(),
            description: [
                d.manufacturer_string(),
                d.product_string(),
                d.serial_number(),
            ]
            .into_iter()
            .flatten()
            .collect::<Vec<_>>()
            .join(" "),
        })
        .collect())
}

/// An open hidapi device.
pub struct HidDevice {
    device: hidapi::HidDevice,
    /// Manufacturer / product / serial, for the recording header.
    pub description: String,
}

impl std::fmt::Debug for HidDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HidDevice")
            .field("description", &self.description)
            .finish()
    }
}

impl HidDevice {
    /// Opens the first device with this vendor and product id.
    pub fn open(vid: u16, pid: u16) -> Result<Self, Error> {
        let api = hidapi::HidApi::new().map_err(|e| hid_err("cannot start hidapi", e))?;
        let device = api
            .open(vid, pid)
            .map_err(|e| hid_err(&format!("cannot open HID device {vid:04x}:{pid:04x}"), e))?;
        let s = |r: hidapi::HidResult<Option<String>>| r.ok().flatten();
        let description = [
            s(device.get_manufacturer_string()),
            s(device.get_product_string()),
            s(device.get_serial_number_string()),
        ]
        .into_iter()
        .flatten()
        .collect::<Vec<_>>()
        .join(" ");
        Ok(HidDevice {
            device,
            description,
        })
    }
}

impl ReportReader for HidDevice {
    fn read_report(&mut self, buf: &mut [u8], timeout: Duration) -> Result<Option<usize>, Error> {
        let ms = timeout.as_millis().min(i32::MAX as u128) as i32;
        match self.device.read_timeout(buf, ms) {
            Ok(0) => Ok(None),
            Ok(n) => Ok(Some(n)),
            Err(e) => Err(hid_err("HID read failed", e)),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod tests {
    use super::*;
    use crate::monitor::Monitor;
    use crate::sim::{DemoModel, SimDevice};
    use crate::ManualClock;

    fn reports(with_id: bool) -> (Vec<Vec<u8>>, u64) {
        let mut dev = SimDevice::new(DemoModel::default(), 100).unwrap();
        dev.power_on(0);
        let mut stream = Vec::new();
        dev.poll(1_000_000, |f| stream.extend_from_slice(f))
            .unwrap();
        let mut out = Vec::new();
        simucap_wire::hid::wrap(&stream, |r| {
            let mut v = Vec::new();
            if with_id {
                v.push(0x01);
            }
            v.extend_from_slice(r);
            out.push(v);
        });
        (out, dev.stats().samples)
    }

    fn decode(reports: Vec<Vec<u8>>) -> (crate::Summary, HidStats) {
        let mut src = HidSource::new(RecordedReports::new(reports));
        let clock = ManualClock::default();
        let mut m = Monitor::new(None);
        loop {
            match src.poll(&clock, Duration::ZERO).unwrap() {
                Poll::Data(c) => {
                    m.push(&c);
                }
                Poll::Idle => {}
                Poll::End => break,
            }
        }
        (m.summary(), *src.stats())
    }

    #[test]
    fn recorded_reports_decode_to_the_same_frames() {
        for with_id in [false, true] {
            let (r, samples) = reports(with_id);
            assert!(r.len() > 100);
            let (s, hs) = decode(r);
            assert_eq!(s.frames, samples);
            assert_eq!(s.stream.errors(), 0);
            assert_eq!(s.hello_frames, 1);
            assert_eq!(hs.bad_reports, 0);
        }
    }

    #[test]
    fn a_bad_report_costs_at_most_the_frames_it_carried() {
        let (mut r, samples) = reports(false);
        r[10][0] = 0; // length byte 0: invalid report, skipped
        let (s, hs) = decode(r);
        assert_eq!(hs.bad_reports, 1);
        assert!(
            s.frames >= samples - 2 && s.frames < samples,
            "{} of {samples}",
            s.frames
        );
    }
}
