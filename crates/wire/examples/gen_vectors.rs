//! Writes the shared test vectors (firmware-protocol/vectors, SPEC §13):
//!
//! ```sh
//! cargo run -p simucap-wire --example gen_vectors -- firmware-protocol/vectors
//! ```
//!
//! Every `.bin`, `index.tsv` and `index.json`; the generator decodes each vector with the Rust
//! decoder and stops if the result is not the one intended. `tests/vectors.rs` checks that the
//! committed files equal what this writes. With `--examples`, prints the worked examples of
//! SPEC §12 instead.
#![allow(clippy::unwrap_used)] // tests, examples and benches may unwrap (workspace rule)

#[path = "../tests/support/vectors.rs"]
mod vectors;

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--examples") {
        print!("{}", vectors::examples_md());
        return Ok(());
    }
    let dir = std::path::PathBuf::from(
        args.first()
            .map(String::as_str)
            .unwrap_or("firmware-protocol/vectors"),
    );
    std::fs::create_dir_all(&dir)?;
    // Remove stale vectors so that renamed ones do not linger.
    for e in std::fs::read_dir(&dir)? {
        let p = e?.path();
        if p.extension().is_some_and(|x| x == "bin") {
            std::fs::remove_file(p)?;
        }
    }
    let vs = vectors::all();
    let rows = vectors::rows(&vs);
    for v in &vs {
        std::fs::write(dir.join(&v.name), &v.bytes)?;
    }
    std::fs::write(dir.join("index.tsv"), vectors::index_tsv(&vs, &rows))?;
    std::fs::write(dir.join("index.json"), vectors::index_json(&vs, &rows))?;
    println!("wrote {} vectors to {}", vs.len(), dir.display());
    Ok(())
}
