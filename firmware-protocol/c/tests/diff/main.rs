//! Rust half of the optional C-vs-Rust differential test (`make diff-rust` in
//! firmware-protocol/c): decodes the streams gen.c wrote with simucap-wire's
//! StreamDecoder, re-encodes every ok frame, and quantises the same floats, in
//! the same output format as gen.c.
use simucap_wire::{encode_frame, quantize, Event, Message, StreamDecoder};
use std::fmt::Write;

fn main() {
    let data = std::fs::read("streams.bin").expect("streams.bin");
    let mut out = String::new();
    let mut off = 0;
    while off + 4 <= data.len() {
        let l = u32::from_le_bytes([data[off], data[off + 1], data[off + 2], data[off + 3]]) as usize;
        let s = &data[off + 4..off + 4 + l];
        off += 4 + l;
        let mut d = StreamDecoder::new();
        d.push(s, |ev| match ev {
            Event::Frame { seq, message, .. } => {
                if let Message::Unknown { .. } = message {
                    out.push_str("unknown ");
                } else {
                    let mut e = [0u8; 516];
                    let n = encode_frame(seq, message, &mut e).expect("re-encode");
                    out.push_str("ok:");
                    for b in &e[..n] {
                        write!(out, "{b:02x}").expect("fmt");
                    }
                    out.push(' ');
                }
            }
            Event::Duplicate { .. } => out.push_str("duplicate "),
            Event::Error(e) => {
                out.push_str(e.token());
                out.push(' ');
            }
            _ => out.push_str("other-event "),
        });
        let st = d.stats();
        writeln!(out, "| lost {} gaps {} dup {} reord {}", st.lost, st.gap_events, st.duplicates, st.reordered)
            .expect("fmt");
    }
    std::fs::write("rust_results.txt", out).expect("write");
    let q = std::fs::read("quant.bin").expect("quant.bin");
    let mut qo = String::new();
    for c in q.chunks(5) {
        let x = f32::from_bits(u32::from_le_bytes([c[0], c[1], c[2], c[3]]));
        match quantize(x, c[4]) {
            Some(v) => writeln!(qo, "{v}").expect("fmt"),
            None => qo.push_str("nan\n"),
        }
    }
    std::fs::write("rust_quant.txt", qo).expect("write");
}
