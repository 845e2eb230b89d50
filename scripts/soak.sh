#!/usr/bin/env bash
# Memory soak (not in CI): the whole pipeline headless over FRAMES replayed frames (the bench clip,
# looped as one continuous take), printing the resident set size every EVERY frames, then the
# growth from the first sample to the last.
#
#   scripts/soak.sh [FRAMES] [EVERY] [simucap bench options]   (defaults 1000000 and 50000)
#   e.g. scripts/soak.sh 1000000 50000 --models /path/to/models --config full
#
# Env: CARGO_TARGET_DIR. About 1 ms per frame on a laptop core: 10^6 frames take ~15-30 minutes.
# The short version (20,000 frames, growth < 4 MB) is the test `tests/bench_cli.rs`.
set -euo pipefail
cd "$(dirname "$0")/.."
FRAMES=${1:-1000000}
EVERY=${2:-50000}
shift $(( $# > 2 ? 2 : $# ))
TARGET=${CARGO_TARGET_DIR:-target}
cargo build --release -q --bin simucap
OUT=$(mktemp)
trap 'rm -f "$OUT"' EXIT
echo "soak: $FRAMES frames, RSS every $EVERY, start $(date -u +%H:%M:%S) UTC"
"$TARGET/release/simucap" bench --stage all --frames "$FRAMES" --rss-every "$EVERY" "$@" | tee "$OUT"
awk '/^rss after/ { mb = $(NF-1); if (first == "") { first = mb; f0 = $3 } last = mb; fl = $3 }
     END { if (first != "") printf "soak: RSS %.1f MB after %d frames -> %.1f MB after %d frames: growth %+.1f MB\n", first, f0, last, fl, last - first }' "$OUT"
echo "soak: end $(date -u +%H:%M:%S) UTC"
