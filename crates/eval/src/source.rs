//! Where evaluation sequences come from:
//!
//! - [`load_data`] on the shared data folder (`../shared/data`, holding `motion/`): the clips of
//!   one split, chosen by `simucap_dataset::split_for` on the same origin paths `simucap dataset
//!   build` uses, imported and retargeted the same way (`simucap_motion`, subject height stated or
//!   estimated, 1.45–2.05 m, 60 Hz), turned into the dataset's tensors in memory by
//!   `simucap_dataset::sequence_from_poses` with the same per-clip noise seed
//!   (`noise_seed ^ FNV-1a-64(origin)`). Nothing is written; the numbers equal those on a dataset
//!   built with `simucap dataset build --noise SEED`.
//! - [`load_data`] on a built dataset folder (holding `index.json`): its sequences of one split.
//! - [`load_motion_files`]: any motion files the importers read (BVH, CMU-Li CSV, DeepMimic JSON,
//!   gzip or not), retargeted and synthesised the same way (a user's own mocap).
use crate::sequence::{EvalSequence, Imu};
use crate::EvalError;
use serde::Serialize;
use simucap_body::{Body, Pose};
use simucap_dataset::{licence_class, read_sequence, sequence_from_poses, Index, Split, FPS};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Clips shorter than this are skipped (as `simucap dataset build` does).
pub const MIN_FRAMES: usize = 16;

/// FNV-1a, 64 bit: the per-clip noise seed of the dataset build (`FORMAT.md` §2).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// What to load.
#[derive(Clone, Debug)]
pub struct LoadOptions {
    pub split: Split,
    pub imu: Imu,
    /// Base seed of the sensor noise (the dataset build's `--noise`; ignored for a built folder,
    /// whose noise is in its files).
    pub noise_seed: u64,
    /// Only the first N sequences (sorted by origin).
    pub max_sequences: Option<usize>,
    /// Worker threads for importing (0 = all cores).
    pub threads: usize,
}

/// A sequence that could not be loaded (reported, not fatal).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoadFailure {
    pub name: String,
    pub error: String,
}

/// What was loaded, for the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DataDescription {
    /// `shared-data` (built in memory), `dataset` (a built folder) or `motion-files`.
    pub kind: String,
    pub path: String,
    pub split: String,
    pub imu: String,
    pub noise_seed: Option<u64>,
    pub sequences: usize,
    pub frames: usize,
    pub minutes: f64,
    pub failures: Vec<LoadFailure>,
}

/// Sequences and their description.
#[derive(Clone, Debug)]
pub struct Loaded {
    pub sequences: Vec<EvalSequence>,
    pub description: DataDescription,
}

/// Worker threads: `n`, or all cores for 0.
pub fn worker_count(n: usize) -> usize {
    if n > 0 {
        n
    } else {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    }
}

/// Run `f` over `items` on `threads` workers, results in item order.
fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: &(dyn Fn(&T) -> R + Sync),
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..worker_count(threads).min(items.len().max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(i) else { break };
                let r = f(item);
                if let Ok(mut o) = out.lock() {
                    o[i] = Some(r);
                }
            });
        }
    });
    out.into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect()
}

/// Load one split from `path`: a built dataset folder (`index.json`) or the shared data folder
/// (`motion/`). `progress(done, total)` is called as sequences are loaded (from worker threads).
pub fn load_data(
    path: &Path,
    opts: &LoadOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Loaded, EvalError> {
    if path.join(simucap_dataset::INDEX_FILE).is_file() {
        load_dataset_dir(path, opts, progress)
    } else if path.join("motion").is_dir() {
        load_shared_data(path, opts, progress)
    } else {
        Err(EvalError::Data(format!(
            "{} is neither a dataset folder (no {}) nor the shared data folder (no motion/)",
            path.display(),
            simucap_dataset::INDEX_FILE
        )))
    }
}

fn describe(
    kind: &str,
    path: &Path,
    opts: &LoadOptions,
    noise_seed: Option<u64>,
    sequences: &[EvalSequence],
    failures: Vec<LoadFailure>,
) -> DataDescription {
    let frames: usize = sequences.iter().map(EvalSequence::frames).sum();
    DataDescription {
        kind: kind.into(),
        path: path.display().to_string(),
        split: opts.split.name().into(),
        imu: opts.imu.name().into(),
        noise_seed,
        sequences: sequences.len(),
        frames,
        minutes: frames as f64 / f64::from(FPS) / 60.0,
        failures,
    }
}

fn split_results(
    results: Vec<Result<EvalSequence, LoadFailure>>,
) -> (Vec<EvalSequence>, Vec<LoadFailure>) {
    let (mut seqs, mut fails) = (Vec::new(), Vec::new());
    for r in results {
        match r {
            Ok(s) => seqs.push(s),
            Err(f) => fails.push(f),
        }
    }
    (seqs, fails)
}

fn load_dataset_dir(
    dir: &Path,
    opts: &LoadOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Loaded, EvalError> {
    let index = Index::read(dir)?;
    if (index.fps - FPS).abs() > 1e-3 {
        return Err(EvalError::Data(format!(
            "{}: dataset at {} Hz, this build evaluates at {FPS} Hz",
            dir.display(),
            index.fps
        )));
    }
    let mut metas: Vec<_> = index
        .sequences
        .iter()
        .filter(|m| m.split == opts.split)
        .cloned()
        .collect();
    metas.sort_by(|a, b| a.origin.cmp(&b.origin));
    if let Some(n) = opts.max_sequences {
        metas.truncate(n);
    }
    let total = metas.len();
    let done = AtomicUsize::new(0);
    let results = parallel_map(&metas, opts.threads, &|m| {
        let r = read_sequence(&dir.join(&m.file))
            .map_err(EvalError::from)
            .and_then(|seq| {
                EvalSequence::from_dataset(
                    &m.origin,
                    &m.source,
                    &m.activity,
                    &m.licence_class,
                    m.subject_height,
                    &seq,
                    opts.imu,
                    index.fps,
                )
            })
            .map_err(|e| LoadFailure {
                name: m.origin.clone(),
                error: e.to_string(),
            });
        progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
        r
    });
    let (sequences, failures) = split_results(results);
    let seed = index.build.get("noise_seed").and_then(|s| s.parse().ok());
    let description = describe("dataset", dir, opts, seed, &sequences, failures);
    Ok(Loaded {
        sequences,
        description,
    })
}

/// A clip of the shared data, as `simucap dataset build` names it.
#[derive(Clone, Debug)]
struct Clip {
    origin: String,
    path: PathBuf,
    source: String,
    licence: String,
    activity: String,
    subject_height: Option<f32>,
}

/// The clips of the shared data (duplicates left out), with the origins of `simucap dataset
/// build` (`motion/<set>/...`).
fn shared_clips(data: &Path) -> Vec<Clip> {
    let mut out: Vec<Clip> = simucap_dataset::shared_data_clips(data)
        .into_iter()
        .map(|(e, path)| Clip {
            origin: e.origin,
            path,
            source: e.source,
            licence: e.licence,
            activity: e.activity,
            subject_height: Some(e.subject_height).filter(|h| *h > 0.0),
        })
        .collect();
    out.sort_by(|a, b| a.origin.cmp(&b.origin));
    out
}

/// Import a motion file and retarget it as `simucap dataset build` does.
pub use simucap_dataset::import_retargeted;

/// An evaluation sequence from motion at [`FPS`] on `body`: the dataset's tensors made in memory
/// (`simucap_dataset::sequence_from_poses`: forward kinematics, clean and noisy synthesised IMU
/// with `noise_seed`, contact labels), then [`EvalSequence::from_dataset`]. `class` is the licence
/// class (`permissive`, `non-commercial`, `unknown`).
pub fn synthesise(
    name: &str,
    source: &str,
    activity: &str,
    class: &str,
    body: &Body,
    poses: &[Pose],
    noise_seed: u64,
    imu: Imu,
) -> Result<EvalSequence, String> {
    if poses.len() < MIN_FRAMES {
        return Err(format!(
            "only {} frames (minimum {MIN_FRAMES})",
            poses.len()
        ));
    }
    let seq = sequence_from_poses(body, poses, noise_seed);
    EvalSequence::from_dataset(name, source, activity, class, body.height, &seq, imu, FPS)
        .map_err(|e| e.to_string())
}

fn load_shared_data(
    data: &Path,
    opts: &LoadOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Loaded, EvalError> {
    let mut clips: Vec<Clip> = shared_clips(data)
        .into_iter()
        .filter(|c| simucap_dataset::split_for(&c.origin) == opts.split)
        .collect();
    if let Some(n) = opts.max_sequences {
        clips.truncate(n);
    }
    if clips.is_empty() {
        return Err(EvalError::Data(format!(
            "no motion clips of the {} split under {}",
            opts.split.name(),
            data.display()
        )));
    }
    let total = clips.len();
    let done = AtomicUsize::new(0);
    let results = parallel_map(&clips, opts.threads, &|c| {
        let r = import_retargeted(&c.path, c.subject_height)
            .and_then(|(body, poses)| {
                synthesise(
                    &c.origin,
                    &c.source,
                    &c.activity,
                    licence_class(&c.licence),
                    &body,
                    &poses,
                    opts.noise_seed ^ fnv1a64(c.origin.as_bytes()),
                    opts.imu,
                )
            })
            .map_err(|error| LoadFailure {
                name: c.origin.clone(),
                error,
            });
        progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
        r
    });
    let (sequences, failures) = split_results(results);
    let description = describe(
        "shared-data",
        data,
        opts,
        Some(opts.noise_seed),
        &sequences,
        failures,
    );
    Ok(Loaded {
        sequences,
        description,
    })
}

/// Load motion files (any format the importers read), synthesising their sensors like the
/// dataset (per file noise seed `noise_seed ^ FNV-1a-64(path as given)`). The split option is
/// ignored.
pub fn load_motion_files(
    paths: &[PathBuf],
    opts: &LoadOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Loaded, EvalError> {
    if paths.is_empty() {
        return Err(EvalError::Data("no motion files given".into()));
    }
    let total = paths.len();
    let done = AtomicUsize::new(0);
    let results = parallel_map(paths, opts.threads, &|p| {
        let name = p.display().to_string();
        let r = import_retargeted(p, None)
            .and_then(|(body, poses)| {
                synthesise(
                    &name,
                    "file",
                    "",
                    "unknown",
                    &body,
                    &poses,
                    opts.noise_seed ^ fnv1a64(name.as_bytes()),
                    opts.imu,
                )
            })
            .map_err(|error| LoadFailure {
                name: name.clone(),
                error,
            });
        progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
        r
    });
    let (sequences, failures) = split_results(results);
    let mut description = describe(
        "motion-files",
        Path::new(
            &paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(" "),
        ),
        opts,
        Some(opts.noise_seed),
        &sequences,
        failures,
    );
    description.split = "-".into();
    Ok(Loaded {
        sequences,
        description,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_reference_values() {
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }
}
