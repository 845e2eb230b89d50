//! Renders the viewer headless (egui_kittest's wgpu renderer; Mesa llvmpipe works without a
//! display) replaying the built-in performer, paused mid-walk, and writes a PNG.
//!
//! `cargo run -p simucap-viewer --example screenshot -- docs/viewer.png [--seed N] [--size WxH]`
//!
//! The panels show only what this take has: the performer's motion and contact labels from its
//! sole heights; no pipeline ran, so there are no latency numbers or sensor statuses.

#[path = "../tests/common/mod.rs"]
mod common;

use egui_kittest::Harness;
use simucap_viewer::{egui, HostStatus, ViewerApp, ViewerSource};

fn main() {
    if let Err(e) = run() {
        eprintln!("screenshot: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let mut out = None;
    let mut seed = 7u64;
    let mut size = [1280.0f32, 800.0];
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seed" => {
                seed = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or("--seed needs an integer")?
            }
            "--size" => {
                let s = args.next().ok_or("--size needs WxH")?;
                let (w, h) = s.split_once('x').ok_or("--size needs WxH")?;
                size = [
                    w.parse().map_err(|_| "bad width")?,
                    h.parse().map_err(|_| "bad height")?,
                ];
            }
            _ if out.is_none() => out = Some(a),
            _ => return Err(format!("unexpected argument {a:?}")),
        }
    }
    let out = out.ok_or("usage: screenshot OUT.png [--seed N] [--size WxH]")?;

    let (frames, walk) = common::performer_take(seed, 20.0);
    let walk = walk.ok_or(format!("the performer (seed {seed}) does not walk in 20 s"))?;
    let t_walk = frames[walk].time_us;
    let mut app = ViewerApp::new(ViewerSource::Replay {
        frames,
        status: HostStatus {
            config: "none (performer motion, no pipeline)".into(),
            details: vec![
                ("source".into(), format!("built-in performer, seed {seed}")),
                ("rate".into(), "60 Hz".into()),
                ("contacts".into(), "from sole heights".into()),
            ],
            ..HostStatus::default()
        },
    });
    let p = app.playback_mut().ok_or("not a replay")?;
    p.playing = false;
    p.seek_s(t_walk as f64 * 1e-6);

    let mut h = Harness::builder()
        .with_size(egui::Vec2::from(size))
        .with_pixels_per_point(1.0)
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    h.run_steps(2);
    let img = h.render()?;
    img.save(&out).map_err(|e| format!("writing {out}: {e}"))?;
    let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
    println!(
        "wrote {out} ({}x{}, {bytes} bytes)",
        img.width(),
        img.height()
    );
    Ok(())
}
