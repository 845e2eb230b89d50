//! Rolling latency statistics for the pipeline panel: per stage, the last value, the median and
//! the 99th percentile over the last [`LatencyWindow::CAPACITY`] frames, and the pose rate from
//! the frames' host times. Measured from the frames the viewer received, nothing assumed.

use std::collections::VecDeque;

use crate::model::StageTimings;

/// Summary of one stage over the window, nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StageSummary {
    pub last_ns: u64,
    pub median_ns: u64,
    pub p99_ns: u64,
}

/// The last few hundred frames' timings and times.
#[derive(Clone, Debug, Default)]
pub struct LatencyWindow {
    timings: VecDeque<StageTimings>,
    times_us: VecDeque<u64>,
}

/// Nearest-rank percentile of a sorted slice (`q` in 0..1).
fn percentile(sorted: &[u64], q: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

impl LatencyWindow {
    /// Frames kept (4 s at 60 Hz).
    pub const CAPACITY: usize = 240;

    pub fn clear(&mut self) {
        self.timings.clear();
        self.times_us.clear();
    }

    pub fn push(&mut self, time_us: u64, t: StageTimings) {
        if self.times_us.back().is_some_and(|&last| time_us < last) {
            self.clear(); // time went back: a new take
        }
        if self.timings.len() == Self::CAPACITY {
            self.timings.pop_front();
            self.times_us.pop_front();
        }
        self.timings.push_back(t);
        self.times_us.push_back(time_us);
    }

    pub fn len(&self) -> usize {
        self.timings.len()
    }

    pub fn is_empty(&self) -> bool {
        self.timings.is_empty()
    }

    /// Per stage (in [`StageTimings::stages`] order): name and summary.
    pub fn summary(&self) -> [(&'static str, StageSummary); StageTimings::COUNT] {
        let last = self.timings.back().copied().unwrap_or_default().stages();
        let mut out = last.map(|(name, ns)| {
            (
                name,
                StageSummary {
                    last_ns: ns,
                    ..StageSummary::default()
                },
            )
        });
        let mut column = Vec::with_capacity(self.timings.len());
        for (k, slot) in out.iter_mut().enumerate() {
            column.clear();
            column.extend(self.timings.iter().map(|t| t.stages()[k].1));
            column.sort_unstable();
            slot.1.median_ns = percentile(&column, 0.5);
            slot.1.p99_ns = percentile(&column, 0.99);
        }
        out
    }

    /// Frames per second over the window, from the frames' host times (`None` with < 2 frames).
    pub fn rate_hz(&self) -> Option<f64> {
        let (first, last) = (self.times_us.front()?, self.times_us.back()?);
        let span = last.saturating_sub(*first) as f64 * 1e-6;
        (self.times_us.len() > 1 && span > 0.0).then(|| (self.times_us.len() - 1) as f64 / span)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_p99_and_rate() {
        let mut w = LatencyWindow::default();
        for i in 0..100u64 {
            let t = StageTimings {
                nets_ns: (i + 1) * 1000,
                total_ns: 5000,
                ..StageTimings::default()
            };
            w.push(i * 10_000, t);
        }
        let s = w.summary();
        assert_eq!(s[1].0, "nets");
        assert_eq!(s[1].1.last_ns, 100_000);
        assert_eq!(s[1].1.median_ns, 50_000);
        assert_eq!(s[1].1.p99_ns, 99_000);
        assert_eq!(s[4].1.median_ns, 5000);
        assert!((w.rate_hz().expect("rate") - 100.0).abs() < 1e-9);
    }

    #[test]
    fn window_is_bounded_and_resets_when_time_goes_back() {
        let mut w = LatencyWindow::default();
        for i in 0..1000u64 {
            w.push(i, StageTimings::default());
        }
        assert_eq!(w.len(), LatencyWindow::CAPACITY);
        w.push(3, StageTimings::default());
        assert_eq!(w.len(), 1);
        assert_eq!(w.rate_hz(), None);
        assert_eq!(
            LatencyWindow::default().summary()[0].1,
            StageSummary::default()
        );
    }
}
