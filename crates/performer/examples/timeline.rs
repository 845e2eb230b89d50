//! Print the activity timeline of a seed: `cargo run -p simucap-performer --example timeline -- [SEED] [SECONDS]`
use simucap_body::Body;
use simucap_performer::Performer;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let seconds: f32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(120.0);
    let mut p = Performer::new(&Body::default(), seed);
    let mut last = None;
    for i in 0..(seconds * 60.0) as usize {
        let pose = p.step(1.0 / 60.0);
        if last != Some(p.activity()) {
            println!(
                "{:7.2} s  {:>9}  root ({:.2}, {:.2}, {:.2})",
                i as f32 / 60.0,
                p.activity().name(),
                pose.root.x,
                pose.root.y,
                pose.root.z
            );
            last = Some(p.activity());
        }
    }
}
