#!/usr/bin/env bash
# The main job on a fresh machine: set up, build, then stream the built-in simulated performer over the
# real wire protocol through a pseudo-terminal and decode it live (what a device on a serial port does).
#   scripts/demo.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo build --release --quiet --bin simucap
BIN=target/release/simucap
SECONDS_TO_RUN=${1:-10}
RATE=60
FRAMES=$((SECONDS_TO_RUN * RATE))

fifo=$(mktemp -u)
mkfifo "$fifo"
"$BIN" simulate --pty --rate "$RATE" --seconds $((SECONDS_TO_RUN + 5)) > "$fifo" &
sim=$!
trap 'kill $sim 2>/dev/null || true; rm -f "$fifo"' EXIT
exec 3< "$fifo"
read -r pty <&3
echo "demo: simulated device on $pty, decoding $FRAMES frames..."
"$BIN" sniff --serial "$pty" --frames "$FRAMES"
