//! A [`ClipSource`] made of built-in performer clips (no external data): tests, the Python parity
//! check, and optional synthetic padding of a real build.
use crate::build::{ClipEntry, ClipSource};
use simucap_body::{Body, Pose};

/// Performer clips `(seed, seconds, subject height)`.
#[derive(Clone, Debug, PartialEq)]
pub struct PerformerSource {
    pub clips: Vec<(u64, f32, f32)>,
}

impl PerformerSource {
    /// Mass used for a performer body of height `h`: BMI 23 (only the IMU-free tensors depend on
    /// the offsets, and mass does not enter the dataset).
    fn body(height: f32) -> Body {
        Body::new(height, 23.0 * height * height)
    }
}

impl ClipSource for PerformerSource {
    fn entries(&self) -> Vec<ClipEntry> {
        self.clips
            .iter()
            .map(|(seed, seconds, height)| ClipEntry {
                origin: format!("performer/seed{seed}_{seconds}s_{:.0}cm", height * 100.0),
                source: "performer".into(),
                licence: "MIT OR Apache-2.0 (generated)".into(),
                activity: "mixed".into(),
                subject_height: *height,
            })
            .collect()
    }

    fn load(&self, entry: &ClipEntry) -> Result<(Body, Vec<Pose>), String> {
        let clip = self
            .clips
            .iter()
            .find(|(seed, seconds, height)| {
                entry.origin == format!("performer/seed{seed}_{seconds}s_{:.0}cm", height * 100.0)
            })
            .ok_or_else(|| format!("no performer clip `{}`", entry.origin))?;
        let body = Self::body(clip.2);
        let poses = simucap_performer::generate(&body, clip.0, clip.1, crate::FPS);
        Ok((body, poses))
    }
}
