//! BVH (Biovision Hierarchy) reader: any channel order per joint, position channels on any joint,
//! `End Site`s kept as channel-less leaf joints named `<parent>_end`.
//!
//! Rotation channels compose in the order listed: `CHANNELS 3 Zrotation Xrotation Yrotation` means
//! `R = Rz · Rx · Ry` (intrinsic rotations, the BVH convention), mapping the joint's frame into its
//! parent's. Position channels replace the corresponding component of the joint's `OFFSET`
//! (the usual reading: the root's `Xposition...` are its world position).
//!
//! Axes and units are left as in the file; `import` converts them per skeleton (see `maps.rs`).
use crate::source::{Format, SkeletonKind, SourceClip, SourceSkeleton};
use crate::ImportError;
use glam::{Quat, Vec3};
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Channel {
    Pos(usize),
    Rot(usize),
}

fn channel(tok: &str) -> Option<Channel> {
    let t = tok.to_ascii_lowercase();
    let axis = match t.as_bytes().first()? {
        b'x' => 0,
        b'y' => 1,
        b'z' => 2,
        _ => return None,
    };
    match &t[1..] {
        "position" => Some(Channel::Pos(axis)),
        "rotation" => Some(Channel::Rot(axis)),
        _ => None,
    }
}

const AXES: [Vec3; 3] = [Vec3::X, Vec3::Y, Vec3::Z];

fn num(path: &Path, line: usize, tok: Option<&str>, what: &str) -> Result<f32, ImportError> {
    let tok = tok.ok_or_else(|| ImportError::parse(path, line, format!("missing {what}")))?;
    let v: f32 = tok
        .parse()
        .map_err(|_| ImportError::parse(path, line, format!("{what}: '{tok}' is not a number")))?;
    if !v.is_finite() {
        return Err(ImportError::parse(
            path,
            line,
            format!("{what}: '{tok}' is not finite"),
        ));
    }
    Ok(v)
}

/// Parse BVH text. `kind` is a guess the caller refines; axes and units are the file's.
pub fn parse(path: &Path, text: &str) -> Result<SourceClip, ImportError> {
    let mut names: Vec<String> = Vec::new();
    let mut parents: Vec<Option<usize>> = Vec::new();
    let mut offsets: Vec<Vec3> = Vec::new();
    let mut channels: Vec<Vec<Channel>> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut pending: Option<usize> = None; // joint declared, waiting for its '{'
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let mut saw_hierarchy = false;
    let mut motion_line = 0;
    for (ln, line) in lines.by_ref() {
        let mut tok = line.split_whitespace();
        let Some(first) = tok.next() else { continue };
        match first {
            "HIERARCHY" => saw_hierarchy = true,
            "ROOT" | "JOINT" => {
                if first == "ROOT" && !stack.is_empty() {
                    return Err(ImportError::parse(path, ln, "ROOT inside a joint"));
                }
                if first == "JOINT" && stack.is_empty() {
                    return Err(ImportError::parse(path, ln, "JOINT outside ROOT"));
                }
                let name = tok.collect::<Vec<_>>().join(" ");
                if name.is_empty() {
                    return Err(ImportError::parse(path, ln, "joint without a name"));
                }
                names.push(name);
                parents.push(stack.last().copied());
                offsets.push(Vec3::ZERO);
                channels.push(Vec::new());
                pending = Some(names.len() - 1);
            }
            "End" => {
                let parent = *stack
                    .last()
                    .ok_or_else(|| ImportError::parse(path, ln, "End Site outside a joint"))?;
                names.push(format!("{}_end", names[parent]));
                parents.push(Some(parent));
                offsets.push(Vec3::ZERO);
                channels.push(Vec::new());
                pending = Some(names.len() - 1);
            }
            "{" => {
                let j = pending
                    .take()
                    .ok_or_else(|| ImportError::parse(path, ln, "'{' without a joint"))?;
                stack.push(j);
            }
            "}" => {
                stack
                    .pop()
                    .ok_or_else(|| ImportError::parse(path, ln, "unbalanced '}'"))?;
            }
            "OFFSET" => {
                let j = *stack
                    .last()
                    .ok_or_else(|| ImportError::parse(path, ln, "OFFSET outside a joint"))?;
                let x = num(path, ln, tok.next(), "OFFSET x")?;
                let y = num(path, ln, tok.next(), "OFFSET y")?;
                let z = num(path, ln, tok.next(), "OFFSET z")?;
                offsets[j] = Vec3::new(x, y, z);
            }
            "CHANNELS" => {
                let j = *stack
                    .last()
                    .ok_or_else(|| ImportError::parse(path, ln, "CHANNELS outside a joint"))?;
                let n = num(path, ln, tok.next(), "channel count")? as usize;
                let list: Vec<&str> = tok.collect();
                if list.len() != n {
                    return Err(ImportError::parse(
                        path,
                        ln,
                        format!("CHANNELS says {n} but lists {}", list.len()),
                    ));
                }
                channels[j] = list
                    .iter()
                    .map(|c| {
                        channel(c).ok_or_else(|| {
                            ImportError::parse(path, ln, format!("unknown channel '{c}'"))
                        })
                    })
                    .collect::<Result<_, _>>()?;
            }
            "MOTION" => {
                if !stack.is_empty() {
                    return Err(ImportError::parse(
                        path,
                        ln,
                        "MOTION before the hierarchy is closed",
                    ));
                }
                motion_line = ln;
                break;
            }
            other => {
                return Err(ImportError::parse(
                    path,
                    ln,
                    format!("unexpected '{other}' in the hierarchy"),
                ));
            }
        }
    }
    if !saw_hierarchy || names.is_empty() {
        return Err(ImportError::parse(
            path,
            1,
            "not a BVH file (no HIERARCHY / ROOT)",
        ));
    }
    if motion_line == 0 {
        return Err(ImportError::parse(
            path,
            text.lines().count(),
            "file ends before MOTION",
        ));
    }
    // Frames: N / Frame Time: t
    let mut frames: Option<usize> = None;
    let mut frame_time: Option<f32> = None;
    let mut last_ln = motion_line;
    while frames.is_none() || frame_time.is_none() {
        let Some((ln, line)) = lines.next() else {
            return Err(ImportError::parse(
                path,
                last_ln,
                "file ends before 'Frames:' / 'Frame Time:'",
            ));
        };
        last_ln = ln;
        let l = line.trim();
        if l.is_empty() {
            continue;
        }
        if let Some(rest) = l.strip_prefix("Frames:") {
            let n = num(path, ln, rest.split_whitespace().next(), "frame count")?;
            if n < 0.0 {
                return Err(ImportError::parse(path, ln, "negative frame count"));
            }
            frames = Some(n as usize);
        } else if let Some(rest) = l.strip_prefix("Frame Time:") {
            let t = num(path, ln, rest.split_whitespace().next(), "frame time")?;
            if t <= 0.0 {
                return Err(ImportError::parse(
                    path,
                    ln,
                    format!("frame time {t} is not positive"),
                ));
            }
            frame_time = Some(t);
        } else {
            return Err(ImportError::parse(
                path,
                ln,
                format!("expected 'Frames:' or 'Frame Time:', found '{l}'"),
            ));
        }
    }
    let (frames, frame_time) = (frames.unwrap_or(0), frame_time.unwrap_or(1.0));
    let n = names.len();
    let total: usize = channels.iter().map(Vec::len).sum();
    let mut rotations = Vec::with_capacity(frames * n);
    let mut translations = Vec::with_capacity(frames * n);
    let mut values = vec![0.0f32; total];
    let mut done = 0;
    for (ln, line) in lines {
        last_ln = ln;
        let mut k = 0;
        for tok in line.split_whitespace() {
            if k >= total {
                return Err(ImportError::parse(
                    path,
                    ln,
                    format!(
                        "frame {} has more than the {total} values the channels declare",
                        done + 1
                    ),
                ));
            }
            values[k] = num(path, ln, Some(tok), "motion value")?;
            k += 1;
        }
        if k == 0 {
            continue;
        }
        if k != total {
            return Err(ImportError::parse(
                path,
                ln,
                format!(
                    "frame {} has {k} values, the channels declare {total}",
                    done + 1
                ),
            ));
        }
        if done == frames {
            return Err(ImportError::parse(
                path,
                ln,
                format!("more frames than the {frames} declared"),
            ));
        }
        let mut v = values.iter();
        for j in 0..n {
            let mut q = Quat::IDENTITY;
            let mut t = offsets[j];
            for c in &channels[j] {
                let x = v.next().copied().unwrap_or(0.0);
                match *c {
                    Channel::Pos(a) => t[a] = x,
                    Channel::Rot(a) => q *= Quat::from_axis_angle(AXES[a], x.to_radians()),
                }
            }
            rotations.push(q.normalize());
            translations.push(t);
        }
        done += 1;
    }
    if done < frames {
        return Err(ImportError::parse(
            path,
            last_ln,
            format!("truncated: file ends after {done} of {frames} frames"),
        ));
    }
    Ok(SourceClip {
        path: path.to_path_buf(),
        format: Format::Bvh,
        kind: SkeletonKind::Cmu31,
        skeleton: SourceSkeleton {
            names,
            parents,
            offsets,
        },
        fps: 1.0 / frame_time,
        frames,
        rotations,
        translations,
        skipped_frames: 0,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    const TINY: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 10 0
    CHANNELS 3 Yrotation Xrotation Zrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 2 3 0 0 0 0 0 0
1 2 3 90 0 0 0 0 90
";

    #[test]
    fn parses_hierarchy_and_channels() {
        let c = parse(Path::new("tiny.bvh"), TINY).unwrap();
        assert_eq!(c.skeleton.names, ["Hips", "Chest", "Chest_end"]);
        assert_eq!(c.skeleton.parents, [None, Some(0), Some(1)]);
        assert_eq!(c.frames, 2);
        assert!((c.fps - 30.0).abs() < 1e-3);
        let (mut r, mut p) = (Vec::new(), Vec::new());
        c.global(1, &mut r, &mut p);
        // Root rotated 90° about z: the chest (10 up) goes to -x.
        assert!((p[0] - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-5);
        assert!(
            (p[1] - Vec3::new(-9.0, 2.0, 3.0)).length() < 1e-4,
            "{}",
            p[1]
        );
        // Chest's Zrotation 90 after Yrotation 0, Xrotation 0: its child (5 up) rotates twice more.
        assert!(
            (p[2] - Vec3::new(-9.0, -3.0, 3.0)).length() < 1e-4,
            "{}",
            p[2]
        );
    }

    #[test]
    fn channel_order_is_respected() {
        // Z then X (R = Rz Rx) differs from X then Z.
        let zx = TINY.replace("1 2 3 90 0 0 0 0 90", "0 0 0 90 90 0 0 0 0");
        let c = parse(Path::new("a.bvh"), &zx).unwrap();
        let q = c.rotations[c.skeleton.len()];
        let want =
            Quat::from_rotation_z(90f32.to_radians()) * Quat::from_rotation_x(90f32.to_radians());
        assert!(q.dot(want).abs() > 0.99999);
    }

    #[test]
    fn truncated_file_names_the_line() {
        let cut = TINY.replace("1 2 3 90 0 0 0 0 90\n", "");
        let e = parse(Path::new("cut.bvh"), &cut).unwrap_err().to_string();
        assert!(
            e.contains("cut.bvh:19") && e.contains("1 of 2 frames"),
            "{e}"
        );
    }

    #[test]
    fn wrong_value_count_names_the_line() {
        let bad = TINY.replace("1 2 3 90 0 0 0 0 90", "1 2 3 90 0 0 0 0");
        let e = parse(Path::new("bad.bvh"), &bad).unwrap_err().to_string();
        assert!(e.contains("bad.bvh:20") && e.contains("8 values"), "{e}");
        let bad = TINY.replace("CHANNELS 3 Yrotation", "CHANNELS 4 Yrotation");
        let e = parse(Path::new("bad.bvh"), &bad).unwrap_err().to_string();
        assert!(
            e.contains("bad.bvh:9") && e.contains("CHANNELS says 4"),
            "{e}"
        );
    }

    #[test]
    fn nan_is_rejected_with_its_line() {
        let bad = TINY.replace("1 2 3 90 0 0 0 0 90", "1 2 NaN 90 0 0 0 0 90");
        let e = parse(Path::new("nan.bvh"), &bad).unwrap_err().to_string();
        assert!(e.contains("nan.bvh:20") && e.contains("not finite"), "{e}");
        let bad = TINY.replace("OFFSET 0 10 0", "OFFSET 0 ten 0");
        let e = parse(Path::new("o.bvh"), &bad).unwrap_err().to_string();
        assert!(e.contains("o.bvh:8"), "{e}");
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        for s in ["", "HIERARCHY", "HIERARCHY\nROOT a\n{\n", "MOTION\nFrames: 1", "{ } } {", "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: -1\nFrame Time: 0.1\n"] {
            assert!(parse(Path::new("g.bvh"), s).is_err(), "{s:?}");
        }
    }
}
