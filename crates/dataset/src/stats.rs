//! Dataset statistics: frames and minutes per source, split and activity (from `index.json`).
use crate::format::{Index, FPS};
use serde::Serialize;
use std::collections::BTreeMap;

/// Frames and sequences of one group.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Tally {
    pub sequences: usize,
    pub frames: usize,
    pub minutes: f64,
}

impl Tally {
    fn add(&mut self, frames: usize) {
        self.sequences += 1;
        self.frames += frames;
        self.minutes = self.frames as f64 / f64::from(FPS) / 60.0;
    }
}

/// Totals of a dataset.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Stats {
    pub total: Tally,
    pub by_source: BTreeMap<String, Tally>,
    pub by_split: BTreeMap<String, Tally>,
    pub by_activity: BTreeMap<String, Tally>,
    pub by_licence_class: BTreeMap<String, Tally>,
    /// split → source → tally.
    pub by_split_source: BTreeMap<String, BTreeMap<String, Tally>>,
}

impl Stats {
    pub fn from_index(index: &Index) -> Stats {
        let mut s = Stats::default();
        for q in &index.sequences {
            s.total.add(q.frames);
            s.by_source
                .entry(q.source.clone())
                .or_default()
                .add(q.frames);
            s.by_split
                .entry(q.split.name().to_string())
                .or_default()
                .add(q.frames);
            s.by_activity
                .entry(q.activity.clone())
                .or_default()
                .add(q.frames);
            s.by_licence_class
                .entry(q.licence_class.clone())
                .or_default()
                .add(q.frames);
            s.by_split_source
                .entry(q.split.name().to_string())
                .or_default()
                .entry(q.source.clone())
                .or_default()
                .add(q.frames);
        }
        s
    }

    /// Human-readable tables.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let table = |out: &mut String, title: &str, m: &BTreeMap<String, Tally>| {
            out.push_str(&format!(
                "{title:<24} {:>9} {:>10} {:>9}\n",
                "sequences", "frames", "minutes"
            ));
            for (k, t) in m {
                out.push_str(&format!(
                    "  {k:<22} {:>9} {:>10} {:>9.1}\n",
                    t.sequences, t.frames, t.minutes
                ));
            }
            out.push('\n');
        };
        out.push_str(&format!(
            "total: {} sequences, {} frames, {:.1} minutes at {} Hz\n\n",
            self.total.sequences, self.total.frames, self.total.minutes, FPS
        ));
        table(&mut out, "by split", &self.by_split);
        table(&mut out, "by source", &self.by_source);
        table(&mut out, "by licence", &self.by_licence_class);
        // Activities grouped by their base name (the part before a "(style)" suffix, e.g. Bandai's
        // "walk (proud)"); `--json` keeps the full labels.
        let mut base: BTreeMap<String, Tally> = BTreeMap::new();
        for (k, t) in &self.by_activity {
            let b = k.split(" (").next().unwrap_or(k).trim().to_string();
            let e = base.entry(b).or_default();
            e.sequences += t.sequences;
            e.frames += t.frames;
            e.minutes += t.minutes;
        }
        table(&mut out, "by activity (base)", &base);
        for (split, m) in &self.by_split_source {
            table(&mut out, &format!("{split}, by source"), m);
        }
        out
    }
}
