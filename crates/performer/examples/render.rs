//! Render a strip of stick-figure frames (front and side views) of the performer to a PNG.
//!
//! `cargo run -p simucap-performer --example render -- OUT.png [SEED] [START_S] [STEP_S] [N]`
use simucap_body::{forward_kinematics, Body, PARENTS};
use simucap_performer::Performer;
use tiny_skia::{Color, Paint, PathBuilder, Pixmap, Stroke, Transform};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "performer.png".into());
    let seed: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(1);
    // START_S may also be a comma-separated list of times (then STEP_S and N are ignored).
    let times: Vec<f32> = match args.get(3) {
        Some(list) if list.contains(',') => list
            .split(',')
            .map(|t| t.parse())
            .collect::<Result<_, _>>()?,
        other => {
            let start: f32 = other.map(|s| s.parse()).transpose()?.unwrap_or(4.0);
            let step: f32 = args.get(4).map(|s| s.parse()).transpose()?.unwrap_or(0.25);
            let n: usize = args.get(5).map(|s| s.parse()).transpose()?.unwrap_or(12);
            (0..n).map(|i| start + step * i as f32).collect()
        }
    };
    let n = times.len();
    let body = Body::default();
    let mut p = Performer::new(&body, seed);
    let fps = 60.0;
    let (cell_w, cell_h) = (150u32, 220u32);
    let mut pix = Pixmap::new(cell_w * n as u32, cell_h * 2).ok_or("pixmap")?;
    pix.fill(Color::WHITE);
    let mut t = 0.0f32;
    let mut pose = p.step(1.0 / fps);
    for i in 0..n {
        let _ = &times;
        let want = times[i];
        while t + 0.5 / fps < want {
            pose = p.step(1.0 / fps);
            t += 1.0 / fps;
        }
        let g = forward_kinematics(&body, &pose);
        println!(
            "t {:6.2} {:>9} root {:?}",
            t,
            p.activity().name(),
            pose.root
        );
        // Views relative to the root's horizontal position: row 0 front (x, y), row 1 side (z, y).
        // Views in the body's heading frame (facing the viewer in the front view).
        let fwd = pose.local[0] * glam::Vec3::Z;
        let yaw = fwd.x.atan2(fwd.z);
        let unyaw = glam::Quat::from_rotation_y(-yaw);
        for view in 0..2 {
            let ox = (i as u32 * cell_w) as f32 + cell_w as f32 * 0.5;
            let oy = (view as u32 * cell_h + cell_h - 15) as f32;
            let s = 100.0;
            let proj = |v: glam::Vec3| {
                let v = unyaw * (v - glam::Vec3::new(pose.root.x, 0.0, pose.root.z));
                let h = if view == 0 { -v.x } else { v.z };
                (ox + h * s, oy - v.y * s)
            };
            let mut floor = PathBuilder::new();
            floor.move_to(ox - 70.0, oy);
            floor.line_to(ox + 70.0, oy);
            let mut paint = Paint::default();
            paint.set_color_rgba8(150, 150, 150, 255);
            if let Some(path) = floor.finish() {
                pix.stroke_path(
                    &path,
                    &paint,
                    &Stroke {
                        width: 1.0,
                        ..Stroke::default()
                    },
                    Transform::identity(),
                    None,
                );
            }
            for j in 1..24 {
                let Some(pj) = PARENTS[j] else { continue };
                let (a, b) = (proj(g.positions[pj]), proj(g.positions[j]));
                let mut pb = PathBuilder::new();
                pb.move_to(a.0, a.1);
                pb.line_to(b.0, b.1);
                let name = simucap_body::JOINT_NAMES[j];
                let c = if name.starts_with("L_") {
                    (200, 40, 40)
                } else if name.starts_with("R_") {
                    (40, 40, 200)
                } else {
                    (20, 20, 20)
                };
                paint.set_color_rgba8(c.0, c.1, c.2, 255);
                if let Some(path) = pb.finish() {
                    pix.stroke_path(
                        &path,
                        &paint,
                        &Stroke {
                            width: 2.5,
                            ..Stroke::default()
                        },
                        Transform::identity(),
                        None,
                    );
                }
            }
        }
    }
    pix.save_png(&out)?;
    println!("wrote {out}");
    Ok(())
}
