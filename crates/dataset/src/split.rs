//! The deterministic train / validation / test split (documented in `FORMAT.md` §4).
//!
//! Rules, in order (paths relative to the data folder, `/`-separated):
//! 1. CMU-Li (`motion/cmu_li2018_expmap/`): the published `test/` folder is **test**; the `train/`
//!    folder is split per file (`FNV-1a-64(path relative to the data folder) mod 10 == 1` →
//!    validation, else train; its file names are `<action>_<n>`, so grouping would put whole
//!    actions into validation).
//! 2. DeepMimic (`motion/deepmimic/`): fixed lists — test: walk, jump, kick; validation: run, punch;
//!    everything else train. (20 short clips; a hash would leave some split empty.)
//! 3. Everything else (Bandai Namco, CMU BVH sets, performer): a **group key** = the file name with
//!    its extensions and a trailing take number (`_001`, `-02`) removed, so all takes of one
//!    content × style (Bandai) or one CMU trial family land in the same split; `h = FNV-1a-64(key)
//!    mod 10`: 0 → test, 1 → validation, otherwise train (about 10 % / 10 % / 80 %).
use serde::{Deserialize, Serialize};

/// One of the three splits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Validation,
    Test,
}

impl Split {
    pub const ALL: [Split; 3] = [Split::Train, Split::Validation, Split::Test];

    pub const fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Validation => "validation",
            Split::Test => "test",
        }
    }
}

/// FNV-1a, 64 bit (Fowler–Noll–Vo; offset basis 0xcbf29ce484222325, prime 0x100000001b3).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The group key of a file: its name without extensions and without a trailing take number.
pub fn group_key(rel_path: &str) -> String {
    let name = rel_path.rsplit('/').next().unwrap_or(rel_path);
    let stem = name.split('.').next().unwrap_or(name);
    let trimmed = stem.trim_end_matches(|c: char| c.is_ascii_digit());
    let trimmed = if trimmed.len() < stem.len() {
        trimmed.trim_end_matches(['_', '-'])
    } else {
        stem
    };
    if trimmed.is_empty() {
        stem.to_string()
    } else {
        trimmed.to_string()
    }
}

/// The split of a clip, from its path relative to the data folder.
pub fn split_for(rel_path: &str) -> Split {
    let p = rel_path.replace('\\', "/");
    if p.contains("cmu_li2018_expmap/") {
        if p.contains("/test/") {
            return Split::Test;
        }
        let rel = p.find("motion/").map_or(p.as_str(), |i| &p[i..]);
        return if fnv1a64(rel.as_bytes()) % 10 == 1 {
            Split::Validation
        } else {
            Split::Train
        };
    }
    if p.contains("deepmimic/") {
        let stem = p.rsplit('/').next().unwrap_or(&p);
        let stem = stem.split('.').next().unwrap_or(stem);
        let skill = stem.strip_prefix("humanoid3d_").unwrap_or(stem);
        return match skill {
            "walk" | "jump" | "kick" => Split::Test,
            "run" | "punch" => Split::Validation,
            _ => Split::Train,
        };
    }
    match fnv1a64(group_key(&p).as_bytes()) % 10 {
        0 => Split::Test,
        1 => Split::Validation,
        _ => Split::Train,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn group_keys() {
        assert_eq!(
            group_key("motion/bandai_namco/dataset-1/data/dataset-1_bow_active_001.bvh.gz"),
            "dataset-1_bow_active"
        );
        assert_eq!(group_key("motion/cmu_extra_bvh/111_10.bvh"), "111");
        assert_eq!(group_key("a/scaled_131_01.bvh"), "scaled_131");
        assert_eq!(group_key("a/walking_1.txt.gz"), "walking");
        assert_eq!(group_key("a/123.bvh"), "123");
    }

    #[test]
    fn fixed_rules() {
        assert_eq!(
            split_for("motion/cmu_li2018_expmap/test/walking/walking_1.txt.gz"),
            Split::Test
        );
        assert_ne!(
            split_for("motion/cmu_li2018_expmap/train/walking/walking_1.txt.gz"),
            Split::Test
        );
        assert_eq!(
            split_for("motion/deepmimic/motions/humanoid3d_walk.txt"),
            Split::Test
        );
        assert_eq!(
            split_for("motion/deepmimic/motions/humanoid3d_run.txt"),
            Split::Validation
        );
        assert_eq!(
            split_for("motion/deepmimic/motions/humanoid3d_backflip.txt"),
            Split::Train
        );
        // Takes of one content x style share a split.
        let a = split_for("motion/bandai_namco/dataset-2/data/dataset-2_walk_active_001.bvh.gz");
        let b = split_for("motion/bandai_namco/dataset-2/data/dataset-2_walk_active_017.bvh.gz");
        assert_eq!(a, b);
    }

    #[test]
    fn hash_split_is_roughly_balanced() {
        let mut n = [0usize; 3];
        for i in 0..2000 {
            let s = split_for(&format!("motion/x/clip{i}x_001.bvh"));
            n[s as usize] += 1;
        }
        assert!(
            n[1] > 120 && n[1] < 280 && n[2] > 120 && n[2] < 280,
            "{n:?}"
        );
    }
}
