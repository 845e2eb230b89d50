#!/usr/bin/env bash
# The main job on a fresh machine: set up, build, then `simucap demo`: a simulated six-sensor device
# streams the built-in performer over the real wire protocol, the first second of its T-pose calibrates,
# the full pipeline runs live and the viewer opens. Without a display (DISPLAY unset) it runs headless:
# rate and latency once a second, and take.glb written at the end.
#   scripts/demo.sh [SECONDS] [more `simucap demo` flags]   (no SECONDS: until the window closes or Ctrl-C)
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo build --release --quiet --bin simucap
BIN=target/release/simucap
args=()
if [[ $# -gt 0 && $1 =~ ^[0-9]+([.][0-9]+)?$ ]]; then
    args+=(--seconds "$1")
    shift
fi
if [[ -z "${DISPLAY:-}" ]]; then
    args+=(--headless)
fi
echo "demo: $BIN demo ${args[*]} $*"
exec "$BIN" demo "${args[@]}" "$@"
