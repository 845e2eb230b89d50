//! Print the default body's dynamics model as JSON (for `benches/reference/*.py`):
//! `cargo run -p simucap-dynamics --example export_model [HEIGHT MASS] > model.json`.
use simucap_body::Body;
use simucap_dynamics::Model;

fn main() {
    let args: Vec<f32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let body = match args[..] {
        [h, m] => Body::new(h, m),
        _ => Body::default(),
    };
    print!("{}", Model::from_body(&body).description_json());
}
