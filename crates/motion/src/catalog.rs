//! The catalogue of every motion clip in the shared data (`../shared/data/motion`): where it is,
//! which set and licence, what activity (from file names, labels and the sets' READMEs).
use std::path::{Path, PathBuf};

/// The motion sets of the shared data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Source {
    /// `cmu_li2018_expmap`
    CmuLi,
    /// `cmu_subject131_bvh`
    CmuBvh131,
    /// `cmu_extra_bvh`
    CmuExtra,
    /// `cmu_salsa_bvh`
    CmuSalsa,
    /// `cmu_iclone_bvh`
    CmuIclone,
    /// `deepmimic`
    DeepMimic,
    /// `bandai_namco` (non-commercial)
    Bandai,
}

impl Source {
    pub const ALL: [Source; 7] = [
        Source::CmuLi,
        Source::CmuBvh131,
        Source::CmuExtra,
        Source::CmuSalsa,
        Source::CmuIclone,
        Source::DeepMimic,
        Source::Bandai,
    ];

    /// Folder under `motion/`.
    pub const fn folder(self) -> &'static str {
        match self {
            Source::CmuLi => "cmu_li2018_expmap",
            Source::CmuBvh131 => "cmu_subject131_bvh",
            Source::CmuExtra => "cmu_extra_bvh",
            Source::CmuSalsa => "cmu_salsa_bvh",
            Source::CmuIclone => "cmu_iclone_bvh",
            Source::DeepMimic => "deepmimic",
            Source::Bandai => "bandai_namco",
        }
    }

    /// The licence of the set.
    pub fn licence(self) -> Licence {
        match self {
            Source::DeepMimic => {
                Licence::Permissive("MIT (DeepMimic; clips from CMU and SFU mocap)")
            }
            Source::Bandai => Licence::NonCommercial(
                "CC BY-NC 4.0 (Bandai Namco Research; cite Kobayashi et al. 2023)",
            ),
            _ => Licence::Permissive(
                "CMU Graphics Lab terms: research and commercial products, no resale of the data",
            ),
        }
    }
}

/// Licence class of a clip, with the licence's name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Licence {
    Permissive(&'static str),
    NonCommercial(&'static str),
}

impl Licence {
    pub const fn is_commercial_ok(self) -> bool {
        matches!(self, Licence::Permissive(_))
    }
}

/// Split suggested by the data set itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Split {
    Train,
    Test,
}

/// One clip of the shared data.
#[derive(Clone, Debug, PartialEq)]
pub struct CatalogEntry {
    pub path: PathBuf,
    pub source: Source,
    pub licence: Licence,
    pub activity: String,
    /// Performer height when the set states it (none of the motion sets does: use
    /// [`crate::SourceClip::subject_height`] on the imported clip for an estimate).
    pub subject_height: Option<f32>,
    pub split_hint: Option<Split>,
    /// Another entry with the same motion (the `scaled_*` copies of subject 131 in metres).
    pub duplicate_of: Option<PathBuf>,
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut v: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    v.sort();
    for p in v {
        if p.is_dir() {
            files(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn stem(p: &Path) -> String {
    let name = p.file_name().and_then(|s| s.to_str()).unwrap_or("");
    let name = name.strip_suffix(".gz").unwrap_or(name);
    name.rsplit_once('.').map_or(name, |(a, _)| a).to_string()
}

fn ends(p: &Path, exts: &[&str]) -> bool {
    let name = p.file_name().and_then(|s| s.to_str()).unwrap_or("");
    exts.iter().any(|e| name.ends_with(e))
}

/// iClone descriptions from `SOURCE_CMU_data.csv` (`subject,trial,"description",...`).
fn iclone_labels(dir: &Path) -> Vec<((u32, u32), String)> {
    let Ok(text) = std::fs::read_to_string(dir.join("SOURCE_CMU_data.csv")) else {
        return Vec::new();
    };
    text.lines()
        .filter_map(|l| {
            let mut it = l.splitn(3, ',');
            let s: u32 = it.next()?.trim().parse().ok()?;
            let t: u32 = it.next()?.trim().parse().ok()?;
            let rest = it.next()?;
            let desc = rest.strip_prefix('"')?.split('"').next()?.to_string();
            Some(((s, t), desc))
        })
        .collect()
}

/// Every motion clip under `data_dir` (the `shared/data` folder, or its `motion` subfolder).
pub fn catalog(data_dir: &Path) -> Vec<CatalogEntry> {
    let root = if data_dir.join("motion").is_dir() {
        data_dir.join("motion")
    } else {
        data_dir.to_path_buf()
    };
    let mut out = Vec::new();
    for src in Source::ALL {
        let dir = root.join(src.folder());
        let mut all = Vec::new();
        files(&dir, &mut all);
        let labels = if src == Source::CmuIclone {
            iclone_labels(&dir)
        } else {
            Vec::new()
        };
        for p in all {
            let s = stem(&p);
            let rel = p
                .strip_prefix(&dir)
                .unwrap_or(&p)
                .to_string_lossy()
                .replace('\\', "/");
            let (activity, split, dup) = match src {
                Source::CmuLi
                    if (rel.starts_with("train/") || rel.starts_with("test/"))
                        && ends(&p, &[".txt", ".txt.gz"]) =>
                {
                    let split = if rel.starts_with("test/") {
                        Split::Test
                    } else {
                        Split::Train
                    };
                    let act = rel.split('/').nth(1).unwrap_or("").replace('_', " ");
                    (act, Some(split), None)
                }
                Source::CmuBvh131 | Source::CmuExtra if ends(&p, &[".bvh", ".bvh.gz"]) => {
                    let base = s.strip_prefix("scaled_").unwrap_or(&s);
                    let act = match base {
                        "131_01" | "131_02" => "start, walk, stop",
                        "131_03" => "start, hop, stop",
                        "111_10" | "114_04" => "sit, stand up",
                        "113_15" => "stand, sit down, stand up",
                        "115_06" => "squat (brief sit)",
                        _ => "unknown",
                    };
                    let dup = s
                        .starts_with("scaled_")
                        .then(|| p.with_file_name(format!("{base}.bvh")));
                    (act.to_string(), None, dup)
                }
                Source::CmuSalsa if ends(&p, &[".bvh", ".bvh.gz"]) => {
                    let role = if s.starts_with("60_") {
                        "lead"
                    } else {
                        "follow"
                    };
                    (format!("salsa dance ({role})"), None, None)
                }
                Source::CmuIclone if ends(&p, &[".bvh", ".bvh.gz"]) => {
                    let key = s
                        .split_once('_')
                        .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)));
                    let act = key
                        .and_then(|k| labels.iter().find(|(l, _)| *l == k).map(|(_, d)| d.clone()));
                    (act.unwrap_or_else(|| "unknown".into()), None, None)
                }
                Source::DeepMimic
                    if rel.starts_with("motions/") && ends(&p, &[".txt", ".txt.gz"]) =>
                {
                    (
                        s.strip_prefix("humanoid3d_")
                            .unwrap_or(&s)
                            .replace('_', " "),
                        None,
                        None,
                    )
                }
                Source::Bandai if ends(&p, &[".bvh", ".bvh.gz"]) => {
                    // dataset-N_<content>_<style>_<take>
                    let parts: Vec<&str> = s.split('_').collect();
                    let act = match parts.as_slice() {
                        [_, content, style, _] => {
                            format!("{} ({style})", content.replace('-', " "))
                        }
                        _ => s.clone(),
                    };
                    (act, None, None)
                }
                _ => continue,
            };
            out.push(CatalogEntry {
                path: p,
                source: src,
                licence: src.licence(),
                activity,
                subject_height: None,
                split_hint: split,
                duplicate_of: dup,
            });
        }
    }
    out
}
