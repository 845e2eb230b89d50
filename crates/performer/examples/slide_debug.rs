//! Debug aid: print the frames of the worst-sliding foot contacts of one activity.
//! `cargo run -p simucap-performer --example slide_debug -- SEED ACTIVITY`
use simucap_body::Body;
use simucap_performer::{generate_labelled, sole_positions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let act = args.get(2).cloned().unwrap_or_else(|| "walk".into());
    let body = Body::default();
    let frames = generate_labelled(&body, seed, 300.0, 60.0);
    let soles: Vec<_> = frames
        .iter()
        .map(|(p, _)| sole_positions(&body, p))
        .collect();
    if let Some(r) = args.get(3) {
        let from: usize = r.parse().unwrap_or(0);
        if args.get(4).is_some() {
            state_report(seed, from, 12);
            return;
        }
        pitch_report(&body, &frames, from, from + 40);
        return;
    }
    for foot in 0..2 {
        let mut run: Vec<(usize, f32, usize)> = Vec::new();
        for f in 1..soles.len() {
            let pts = [soles[f][2 * foot], soles[f][2 * foot + 1]];
            let low = if pts[0].y <= pts[1].y { 0 } else { 1 };
            if pts[low].y < 0.005 {
                let prev = soles[f - 1][2 * foot + low];
                let d = ((pts[low].x - prev.x).powi(2) + (pts[low].z - prev.z).powi(2)).sqrt();
                run.push((f, d, low));
            } else if !run.is_empty() {
                let total: f32 = run.iter().map(|r| r.1).sum();
                if total > 0.05 && frames[run[0].0].1.name() == act {
                    println!(
                        "foot {foot} contact frames {}..{} slide {total:.3}",
                        run[0].0, f
                    );
                    for (i, d, low) in &run {
                        let p = soles[*i][2 * foot + low];
                        println!(
                            "   f {i} {} low {low} d {d:.4} y {:.4} other-foot y {:.4}",
                            frames[*i].1.name(),
                            p.y,
                            soles[*i][2 * (1 - foot)]
                                .y
                                .min(soles[*i][2 * (1 - foot) + 1].y)
                        );
                    }
                }
                run.clear();
            }
        }
    }
}

#[allow(dead_code)]
fn pitch_report(
    body: &Body,
    frames: &[(simucap_body::Pose, simucap_performer::Activity)],
    from: usize,
    to: usize,
) {
    for (f, (p, a)) in frames.iter().enumerate().take(to).skip(from) {
        let g = simucap_body::forward_kinematics(body, p);
        let fw = g.rotations[7] * glam::Vec3::Z;
        let s = sole_positions(body, p);
        println!(
            "f {f} {} L toe-down pitch {:6.1} deg  heel y {:.3} toe y {:.3}  ankle {:?}",
            a.name(),
            (-fw.y)
                .atan2((fw.x * fw.x + fw.z * fw.z).sqrt())
                .to_degrees(),
            s[0].y,
            s[1].y,
            g.positions[7]
        );
    }
}

/// `slide_debug SEED ACT FROM state`: anchor and IK offsets per frame.
#[allow(dead_code)]
pub fn state_report(seed: u64, from: usize, n: usize) {
    let body = Body::default();
    let mut p = simucap_performer::Performer::new(&body, seed);
    for f in 0..from + n {
        let pose = p.step(1.0 / 60.0);
        if f >= from {
            let s = sole_positions(&body, &pose);
            let (a, off) = p.support();
            println!(
                "f {f} {:>8} anchor {a:?} off {:?} {:?} soles y {:.3} {:.3} {:.3} {:.3} root {:?}",
                p.activity().name(),
                off[0],
                off[1],
                s[0].y,
                s[1].y,
                s[2].y,
                s[3].y,
                pose.root
            );
        }
    }
}
