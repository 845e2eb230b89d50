//! The CMU-Li exponential-map CSV and DeepMimic JSON readers, and `import` (format detection).
use crate::maps::{self, CMU_UNIT};
use crate::source::{Format, SkeletonKind, SourceClip, SourceSkeleton};
use crate::{bvh, read, ImportError};
use glam::{Quat, Vec3};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Import a motion file: BVH, CMU-Li CSV (`*.txt`, its `skeleton_cmu38.json` found in a parent
/// folder) or DeepMimic JSON (its `humanoid3d_character.json` found in a parent folder), gzip or
/// plain, detected by content. The clip comes out in our axes and metres.
pub fn import(path: &Path) -> Result<SourceClip, ImportError> {
    let text = read::read_text(path)?;
    let first = text.trim_start().chars().next();
    let mut clip = match first {
        Some('H') => import_bvh_text(path, &text),
        Some('{') => {
            let character = find_upwards(path, "humanoid3d_character.json").ok_or_else(|| {
                ImportError::invalid(
                    path,
                    "DeepMimic clip without humanoid3d_character.json in a parent folder",
                )
            })?;
            let ctext = read::read_text(&character)?;
            parse_deepmimic(path, &text, &character, &ctext)
        }
        Some(c) if c.is_ascii_digit() || c == '-' || c == '.' => {
            let skel = find_upwards(path, "skeleton_cmu38.json").ok_or_else(|| {
                ImportError::invalid(
                    path,
                    "CMU-Li CSV without skeleton_cmu38.json in a parent folder",
                )
            })?;
            let stext = read::read_text(&skel)?;
            parse_cmu_li(path, &text, &skel, &stext)
        }
        _ => Err(ImportError::Unsupported {
            path: path.to_path_buf(),
            msg: "neither BVH, CSV nor JSON".into(),
        }),
    }?;
    clip.drop_leading_outlier();
    Ok(clip)
}

fn find_upwards(path: &Path, name: &str) -> Option<PathBuf> {
    let mut dir = path.parent();
    for _ in 0..4 {
        let d = dir?;
        let p = d.join(name);
        if p.is_file() {
            return Some(p);
        }
        dir = d.parent();
    }
    None
}

/// Parse BVH text, recognise its skeleton and convert it to our axes and units.
pub fn import_bvh_text(path: &Path, text: &str) -> Result<SourceClip, ImportError> {
    let mut c = bvh::parse(path, text)?;
    c.kind = maps::detect_bvh(&c.skeleton).ok_or_else(|| ImportError::Unsupported {
        path: path.to_path_buf(),
        msg: format!(
            "unknown BVH skeleton (root '{}', {} joints)",
            c.skeleton.names.first().map_or("", |s| s.as_str()),
            c.skeleton.len()
        ),
    })?;
    let mut scale = maps::info(c.kind).scale;
    if matches!(c.kind, SkeletonKind::Cmu31 | SkeletonKind::Cmu31Mb) {
        // cgspeed files come in ASF units or, as `scaled_*`, in metres: decide by the thigh length
        // (about 7 units = 0.4 m).
        let knee = c
            .skeleton
            .find("LeftKnee")
            .or_else(|| c.skeleton.find("LeftLeg"));
        let thigh = knee.map_or(0.0, |k| c.skeleton.offsets[k].length());
        if thigh < 2.0 {
            scale = 1.0;
        }
    }
    c.convert(maps::info(c.kind).axes, scale);
    Ok(c)
}

fn num(v: &Value, path: &Path, what: &str) -> Result<f32, ImportError> {
    let x = v
        .as_f64()
        .ok_or_else(|| ImportError::invalid(path, format!("{what} is not a number")))?
        as f32;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(ImportError::invalid(path, format!("{what} is not finite")))
    }
}

/// CMU-Li CSV: per line, root position (3, ASF units) + 38 × exponential map (radians).
/// Convention (skeleton JSON, `file_layout`): row vectors, `R[i] = R_local[i] R[parent]`, so in our
/// column convention the local rotation is the transpose, a rotation by `-|r|` about `r`.
pub fn parse_cmu_li(
    path: &Path,
    text: &str,
    skel_path: &Path,
    skel_text: &str,
) -> Result<SourceClip, ImportError> {
    let sj: Value = serde_json::from_str(skel_text)
        .map_err(|e| ImportError::parse(skel_path, e.line(), e.to_string()))?;
    let names: Vec<String> = sj["joint_names"]
        .as_array()
        .ok_or_else(|| ImportError::invalid(skel_path, "no joint_names"))?
        .iter()
        .map(|v| v.as_str().unwrap_or("").to_string())
        .collect();
    let n = names.len();
    let parents: Vec<Option<usize>> = sj["parents"]
        .as_array()
        .ok_or_else(|| ImportError::invalid(skel_path, "no parents"))?
        .iter()
        .map(|v| v.as_i64().filter(|p| *p >= 0).map(|p| p as usize))
        .collect();
    let offs = sj["offsets"]
        .as_array()
        .ok_or_else(|| ImportError::invalid(skel_path, "no offsets"))?;
    if parents.len() != n
        || offs.len() != n
        || parents
            .iter()
            .enumerate()
            .any(|(j, p)| p.is_some_and(|p| p >= j))
    {
        return Err(ImportError::invalid(
            skel_path,
            "joint_names, parents and offsets disagree",
        ));
    }
    let mut offsets = Vec::with_capacity(n);
    for (i, o) in offs.iter().enumerate() {
        let a = o.as_array().filter(|a| a.len() == 3).ok_or_else(|| {
            ImportError::invalid(skel_path, format!("offset {i} is not 3 numbers"))
        })?;
        offsets.push(Vec3::new(
            num(&a[0], skel_path, "offset")?,
            num(&a[1], skel_path, "offset")?,
            num(&a[2], skel_path, "offset")?,
        ));
    }
    let cols = 3 + 3 * n;
    let (mut rotations, mut translations) = (Vec::new(), Vec::new());
    let mut frames = 0;
    let mut first_root_rot: Option<[f32; 3]> = None;
    let mut skipped = 0;
    let mut row = vec![0.0f32; cols];
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let mut k = 0;
        for tok in line.split(',') {
            if k >= cols {
                return Err(ImportError::parse(
                    path,
                    ln,
                    format!("more than {cols} values"),
                ));
            }
            let t = tok.trim();
            let v: f32 = t
                .parse()
                .map_err(|_| ImportError::parse(path, ln, format!("'{t}' is not a number")))?;
            if !v.is_finite() {
                return Err(ImportError::parse(path, ln, format!("'{t}' is not finite")));
            }
            row[k] = v;
            k += 1;
        }
        if k != cols {
            return Err(ImportError::parse(
                path,
                ln,
                format!("{k} values, expected {cols} (3 + 3 × {n} joints)"),
            ));
        }
        if frames == 0 {
            first_root_rot = Some([row[3], row[4], row[5]]);
        }
        for j in 0..n {
            let r = Vec3::new(row[3 + 3 * j], row[4 + 3 * j], row[5 + 3 * j]);
            rotations.push(Quat::from_scaled_axis(-r));
            translations.push(if j == 0 {
                Vec3::new(row[0], row[1], row[2])
            } else {
                offsets[j]
            });
        }
        frames += 1;
    }
    // Li et al.'s files (all 96 in the shared data) start with a rest-pose row: root orientation
    // written as exactly `-0,-0,-0` and most joints zero, after which the motion jumps to its first
    // real frame (0.6-1.1 m of joint travel in 1/120 s). A real frame never has an exactly zero
    // root orientation, so such a first row is dropped (it would show up as a huge acceleration).
    if frames > 1 && first_root_rot == Some([0.0; 3]) {
        rotations.drain(..n);
        translations.drain(..n);
        frames -= 1;
        skipped = 1;
    }
    if frames == 0 {
        return Err(ImportError::parse(path, 1, "no frames"));
    }
    let fps = sj["frame_rate_hz"].as_f64().unwrap_or(120.0) as f32;
    let mut c = SourceClip {
        path: path.to_path_buf(),
        format: Format::CmuLiExpmap,
        kind: SkeletonKind::CmuLi38,
        skeleton: SourceSkeleton {
            names,
            parents,
            offsets,
        },
        fps,
        frames,
        rotations,
        translations,
        skipped_frames: skipped,
    };
    c.convert(Quat::IDENTITY, CMU_UNIT);
    Ok(c)
}

/// DeepMimic motion JSON (`{"Loop": .., "Frames": [[dt, root pos 3, root quat wxyz 4, joints...]]}`)
/// on the character of `humanoid3d_character.json` (joint types: spherical = quaternion wxyz,
/// revolute = one angle about the joint's z axis, fixed = nothing).
pub fn parse_deepmimic(
    path: &Path,
    text: &str,
    char_path: &Path,
    char_text: &str,
) -> Result<SourceClip, ImportError> {
    let cj: Value = serde_json::from_str(char_text)
        .map_err(|e| ImportError::parse(char_path, e.line(), e.to_string()))?;
    let joints = cj["Skeleton"]["Joints"]
        .as_array()
        .ok_or_else(|| ImportError::invalid(char_path, "no Skeleton.Joints"))?;
    let mut names = Vec::new();
    let mut parents = Vec::new();
    let mut offsets = Vec::new();
    let mut types = Vec::new();
    for (i, jv) in joints.iter().enumerate() {
        names.push(jv["Name"].as_str().unwrap_or("").to_string());
        let p = jv["Parent"].as_i64().unwrap_or(-1);
        if p >= i as i64 {
            return Err(ImportError::invalid(
                char_path,
                format!("joint {i} has parent {p}"),
            ));
        }
        parents.push((p >= 0).then_some(p as usize));
        offsets.push(Vec3::new(
            num(&jv["AttachX"], char_path, "AttachX")?,
            num(&jv["AttachY"], char_path, "AttachY")?,
            num(&jv["AttachZ"], char_path, "AttachZ")?,
        ));
        types.push(jv["Type"].as_str().unwrap_or("").to_string());
    }
    let v: Value = serde_json::from_str(text)
        .map_err(|e| ImportError::parse(path, e.line(), e.to_string()))?;
    let rows = v["Frames"]
        .as_array()
        .ok_or_else(|| ImportError::invalid(path, "no Frames array"))?;
    let width: usize = 1
        + 7
        + types
            .iter()
            .skip(1)
            .map(|t| match t.as_str() {
                "spherical" => 4,
                "revolute" => 1,
                _ => 0,
            })
            .sum::<usize>();
    let n = names.len();
    let (mut rotations, mut translations) = (Vec::new(), Vec::new());
    let mut dt_sum = 0.0f64;
    for (f, r) in rows.iter().enumerate() {
        let a = r
            .as_array()
            .ok_or_else(|| ImportError::invalid(path, format!("frame {f} is not an array")))?;
        if a.len() != width {
            return Err(ImportError::invalid(
                path,
                format!(
                    "frame {f} has {} values, the character needs {width}",
                    a.len()
                ),
            ));
        }
        let x: Vec<f32> = a
            .iter()
            .map(|v| num(v, path, "frame value"))
            .collect::<Result<_, _>>()?;
        if f + 1 < rows.len() {
            dt_sum += x[0] as f64;
        }
        let mut k = 8;
        for j in 0..n {
            let (q, t) = if j == 0 {
                (
                    Quat::from_xyzw(x[5], x[6], x[7], x[4]).normalize(),
                    Vec3::new(x[1], x[2], x[3]),
                )
            } else {
                let q = match types[j].as_str() {
                    "spherical" => {
                        let q = Quat::from_xyzw(x[k + 1], x[k + 2], x[k + 3], x[k]).normalize();
                        k += 4;
                        q
                    }
                    "revolute" => {
                        let q = Quat::from_rotation_z(x[k]);
                        k += 1;
                        q
                    }
                    _ => Quat::IDENTITY,
                };
                (q, offsets[j])
            };
            if !q.is_finite() {
                return Err(ImportError::invalid(
                    path,
                    format!(
                        "frame {f}, joint '{}': zero or non-finite quaternion",
                        names[j]
                    ),
                ));
            }
            rotations.push(q);
            translations.push(t);
        }
    }
    let frames = rows.len();
    if frames == 0 {
        return Err(ImportError::invalid(path, "no frames"));
    }
    let dt = if frames > 1 {
        dt_sum / (frames - 1) as f64
    } else {
        1.0 / 30.0
    };
    if dt <= 0.0 {
        return Err(ImportError::invalid(path, "non-positive frame durations"));
    }
    let mut c = SourceClip {
        path: path.to_path_buf(),
        format: Format::DeepMimic,
        kind: SkeletonKind::DeepMimic15,
        skeleton: SourceSkeleton {
            names,
            parents,
            offsets,
        },
        fps: (1.0 / dt) as f32,
        frames,
        rotations,
        translations,
        skipped_frames: 0,
    };
    c.convert(maps::info(SkeletonKind::DeepMimic15).axes, 1.0);
    Ok(c)
}
