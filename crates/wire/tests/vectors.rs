//! The shared test vectors (firmware-protocol/vectors, SPEC §13, contract in VECTORS.md): every
//! committed vector decodes as its index says, its decoded values equal index.json, `reencode=1`
//! vectors re-encode byte for byte, and the committed files are exactly what the generator writes.
#![allow(clippy::unwrap_used)] // tests, examples and benches may unwrap (workspace rule)

#[path = "support/vectors.rs"]
mod vectors;

use simucap_wire::{encode_frame, Message, MAX_ENCODED_LEN};
use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../firmware-protocol/vectors")
}

fn tsv() -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir().join("index.tsv"))
        .expect("firmware-protocol/vectors/index.tsv");
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "name\ttransport\texpect\ttype\tseq\tpayload_len\treencode"
    );
    lines
        .map(|l| l.split('\t').map(String::from).collect())
        .collect()
}

fn opt(x: Option<impl ToString>) -> String {
    x.map(|v| v.to_string()).unwrap_or_else(|| "-".into())
}

#[test]
fn every_vector_decodes_as_indexed() {
    let rows = tsv();
    assert!(
        rows.len() >= 60,
        "expected the full vector set, found {}",
        rows.len()
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir().join("index.json")).unwrap()).unwrap();
    let jv = json["vectors"].as_array().unwrap();
    assert_eq!(jv.len(), rows.len());
    let mut reencoded = 0;
    for (r, j) in rows.iter().zip(jv) {
        assert_eq!(r.len(), 7, "row {r:?}");
        let name = &r[0];
        assert_eq!(j["name"], *name);
        let bytes = std::fs::read(dir().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (row, dec) = vectors::decode_vector(&r[1], &bytes);
        assert_eq!(row.expect, r[2], "{name}: expect");
        assert_eq!(opt(row.msg_type), r[3], "{name}: type");
        assert_eq!(opt(row.seq), r[4], "{name}: seq");
        assert_eq!(opt(row.payload_len), r[5], "{name}: payload_len");
        assert_eq!(
            row.decoded.unwrap_or(serde_json::Value::Null),
            j["decoded"],
            "{name}: decoded values"
        );
        if r[6] == "1" {
            assert_eq!(r[2], "ok", "{name}: only ok vectors are canonical");
            let (seq, m): (u16, Message) = dec.unwrap();
            let mut out = [0u8; MAX_ENCODED_LEN];
            let n = encode_frame(seq, &m, &mut out).unwrap();
            let expected = if r[1] == "hid" {
                vectors::hid_wrap(&out[..n])
            } else {
                out[..n].to_vec()
            };
            assert_eq!(expected, bytes, "{name}: re-encode differs");
            reencoded += 1;
        }
    }
    assert!(reencoded >= 30, "only {reencoded} canonical vectors");
}

#[test]
fn committed_vectors_equal_generator_output() {
    let vs = vectors::all();
    let rows = vectors::rows(&vs);
    let stale =
        "run `cargo run -p simucap-wire --example gen_vectors -- firmware-protocol/vectors`";
    for v in &vs {
        let committed = std::fs::read(dir().join(&v.name))
            .unwrap_or_else(|e| panic!("{}: {e}; {stale}", v.name));
        assert_eq!(
            committed, v.bytes,
            "{} differs from the generator; {stale}",
            v.name
        );
    }
    assert_eq!(
        std::fs::read_to_string(dir().join("index.tsv")).unwrap(),
        vectors::index_tsv(&vs, &rows),
        "{stale}"
    );
    assert_eq!(
        std::fs::read_to_string(dir().join("index.json")).unwrap(),
        vectors::index_json(&vs, &rows),
        "{stale}"
    );
    let bins = std::fs::read_dir(dir())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "bin")
        })
        .count();
    assert_eq!(bins, vs.len(), "stray .bin files; {stale}");
}

#[test]
fn spec_worked_examples_are_generated() {
    let spec = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../firmware-protocol/SPEC.md"),
    )
    .unwrap();
    let begin = "<!-- BEGIN GENERATED EXAMPLES";
    let end = "<!-- END GENERATED EXAMPLES -->";
    let (Some(b), Some(e)) = (spec.find(begin), spec.find(end)) else {
        panic!("SPEC.md lacks the generated-examples markers");
    };
    let body = &spec[b..e];
    let body = &body[body.find("-->").unwrap() + 4..];
    assert_eq!(
        body.trim(),
        vectors::examples_md().trim(),
        "SPEC §12 differs from `cargo run -p simucap-wire --example gen_vectors -- --examples`"
    );
}
