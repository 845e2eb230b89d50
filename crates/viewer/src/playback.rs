//! Replay timeline: play, pause, scrub and speed over a take's frames (by their `time_us`).
//!
//! (frame times, dt, speed) => current frame index; the playhead is a time, so scrubbing and odd
//! frame spacing (dropped frames in a recording) behave the same way.

/// Speeds offered by the timeline.
pub const SPEEDS: [f32; 6] = [0.1, 0.25, 0.5, 1.0, 2.0, 4.0];

/// The playhead over a sorted list of frame times.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    times_us: Vec<u64>,
    /// Playhead, µs (between the first and last frame time).
    position_us: f64,
    pub playing: bool,
    pub speed: f32,
    /// Start over at the end instead of stopping.
    pub looping: bool,
}

impl Playback {
    /// A timeline over frames with these times (taken in order; a time earlier than its
    /// predecessor is treated as equal to it, so the list is monotonic).
    pub fn new(times_us: impl IntoIterator<Item = u64>) -> Playback {
        let mut last = 0;
        let times_us: Vec<u64> = times_us
            .into_iter()
            .map(|t| {
                last = last.max(t);
                last
            })
            .collect();
        let start = times_us.first().copied().unwrap_or(0) as f64;
        Playback {
            times_us,
            position_us: start,
            playing: true,
            speed: 1.0,
            looping: true,
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.times_us.len()
    }

    pub fn is_empty(&self) -> bool {
        self.times_us.is_empty()
    }

    /// First and last frame time, µs.
    pub fn range_us(&self) -> (u64, u64) {
        (
            self.times_us.first().copied().unwrap_or(0),
            self.times_us.last().copied().unwrap_or(0),
        )
    }

    /// Playhead, µs.
    pub fn position_us(&self) -> f64 {
        self.position_us
    }

    /// Playhead in seconds from the first frame.
    pub fn position_s(&self) -> f64 {
        (self.position_us - self.range_us().0 as f64) * 1e-6
    }

    /// Length of the take, seconds.
    pub fn duration_s(&self) -> f64 {
        let (a, b) = self.range_us();
        (b - a) as f64 * 1e-6
    }

    /// Moves the playhead to `t` seconds from the first frame (clamped).
    pub fn seek_s(&mut self, t: f64) {
        let (a, b) = self.range_us();
        let t = if t.is_finite() { t } else { 0.0 };
        self.position_us = (a as f64 + t * 1e6).clamp(a as f64, b as f64);
    }

    /// Advances by `dt_s` seconds of wall time if playing; at the end it loops or pauses.
    pub fn advance(&mut self, dt_s: f64) {
        if !self.playing || self.is_empty() || !dt_s.is_finite() || dt_s <= 0.0 {
            return;
        }
        let (a, b) = self.range_us();
        let (a, b) = (a as f64, b as f64);
        self.position_us += dt_s * f64::from(self.speed) * 1e6;
        if self.position_us > b {
            if self.looping && b > a {
                self.position_us = a + (self.position_us - a) % (b - a);
            } else {
                self.position_us = b;
                self.playing = false;
            }
        }
    }

    /// Index of the frame shown at the playhead (the last one at or before it), `None` when empty.
    pub fn index(&self) -> Option<usize> {
        if self.is_empty() {
            return None;
        }
        // Rounded: a playhead set from seconds (f64) must not fall a hair short of its frame.
        let t = self.position_us.max(0.0).round() as u64;
        Some(self.times_us.partition_point(|&x| x <= t).saturating_sub(1))
    }

    /// Steps one frame forward or back (pauses).
    pub fn step_frames(&mut self, delta: i64) {
        let Some(i) = self.index() else { return };
        self.playing = false;
        let j = (i as i64 + delta).clamp(0, self.len() as i64 - 1) as usize;
        self.position_us = self.times_us[j] as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn take() -> Playback {
        // 61 frames at 60 Hz starting at t = 5 s.
        Playback::new((0..61).map(|i| 5_000_000 + i * 16_667))
    }

    #[test]
    fn plays_at_the_chosen_speed_and_loops() {
        let mut p = take();
        assert_eq!(p.index(), Some(0));
        p.advance(0.5);
        assert_eq!(p.index(), Some(29)); // 0.5 s / 16.667 ms = 29.99 -> frame 29
        p.speed = 2.0;
        p.advance(0.25);
        assert_eq!(p.index(), Some(59));
        p.advance(0.1); // past the end (1.0 s) -> wraps
        assert!(p.position_s() < 0.2, "{}", p.position_s());
        p.looping = false;
        p.advance(10.0);
        assert_eq!(p.index(), Some(60));
        assert!(!p.playing);
    }

    #[test]
    fn pause_scrub_and_step() {
        let mut p = take();
        p.playing = false;
        p.advance(1.0);
        assert_eq!(p.index(), Some(0));
        p.seek_s(0.5);
        assert_eq!(p.index(), Some(29));
        p.seek_s(99.0);
        assert_eq!(p.index(), Some(60));
        p.seek_s(f64::NAN);
        assert_eq!(p.index(), Some(0));
        p.step_frames(3);
        assert_eq!(p.index(), Some(3));
        p.step_frames(-10);
        assert_eq!(p.index(), Some(0));
        assert!((take().duration_s() - 1.00002).abs() < 1e-6);
    }

    #[test]
    fn empty_and_unsorted_takes_do_not_panic() {
        let mut p = Playback::new([]);
        p.advance(1.0);
        p.step_frames(1);
        assert_eq!(p.index(), None);
        let p = Playback::new([10, 5, 20]);
        assert_eq!(p.range_us(), (10, 20));
        assert_eq!(p.index(), Some(1)); // frames 0 and 1 share t = 10; the later one is shown
    }
}
