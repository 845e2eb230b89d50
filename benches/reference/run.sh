#!/usr/bin/env bash
# The Rust pipeline and the Python reference pipeline on the same replayed clip, the same frames and
# the same models, in one run, back to back, single thread; prints both tables and their ratio.
#
#   benches/reference/run.sh [simucap bench options]     e.g. --frames 2000 --config full --models DIR
#
# 1. `simucap bench --stage all --export WORK ...` (release build): replays the clip through
#    decode -> calibrate-apply -> Pipeline::step, prints its table and writes the decoded, calibrated
#    inputs (and its own outputs) into WORK;
# 2. `benches/reference/pipeline.py WORK`: the same per-frame work in Python (onnxruntime, Pinocchio,
#    Clarabel; see its docs for what it does and does not replicate), same frames and warm-up;
# 3. the medians (and p99s) side by side with the ratio Python / Rust.
# Env: SIMUCAP_PYTHON (default .venv/bin/python), CARGO_TARGET_DIR, SIMUCAP_BIN (a prebuilt simucap
# binary instead of `cargo build --release`), KEEP=DIR (keep the exchange files there).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${SIMUCAP_PYTHON:-.venv/bin/python}
[ -x "$PY" ] || PY=python3
TARGET=${CARGO_TARGET_DIR:-target}
if [ -n "${KEEP:-}" ]; then WORK=$KEEP; mkdir -p "$WORK"; else WORK=$(mktemp -d); trap 'rm -rf "$WORK"' EXIT; fi
"$PY" -c "import clarabel, pinocchio, onnxruntime" 2>/dev/null || {
  echo "run.sh: the Python reference needs clarabel, pin and onnxruntime: scripts/setup.sh (or pip install -r scripts/requirements.txt)" >&2
  exit 1
}
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
BIN=${SIMUCAP_BIN:-}
if [ -z "$BIN" ]; then
  cargo build --release -q --bin simucap
  BIN="$TARGET/release/simucap"
  SUB=bench
else
  SUB=${SIMUCAP_BIN_SUB-bench}
fi
echo "== Rust (simucap bench --stage all $*) =="
# shellcheck disable=SC2086
"$BIN" $SUB --stage all --export "$WORK" "$@"
echo
echo "== Python reference (benches/reference/pipeline.py) =="
"$PY" benches/reference/pipeline.py "$WORK"
echo
"$PY" - "$WORK" <<'PYEOF'
import json, os, sys
d = sys.argv[1]
rust = json.load(open(os.path.join(d, "rust.json")))
py = json.load(open(os.path.join(d, "python.json")))
rr = {r["name"]: r for r in rust["rows"]}
pr = {r["name"]: r for r in py["rows"]}
print(f"== ratio, same {rust['frames']} frames (+{rust['warmup']} warm-up), {rust['config']} models, 1 thread ==")
print(f"{'stage':<16}{'Rust p50 us':>13}{'Python p50 us':>15}{'ratio':>8}{'Rust p99 us':>13}{'Python p99 us':>15}{'ratio':>8}")
for name in ("normalise", "nets", "physics", "tsn", "pipeline_step", "end_to_end"):
    if name in rr and name in pr:
        a, b = rr[name], pr[name]
        print(f"{name:<16}{a['p50_us']:>13.1f}{b['p50_us']:>15.1f}{b['p50_us'] / a['p50_us']:>7.1f}x"
              f"{a['p99_us']:>13.1f}{b['p99_us']:>15.1f}{b['p99_us'] / a['p99_us']:>7.1f}x")
rc, pc = rust.get("cpu_us_per_frame"), py.get("cpu_us_per_frame")
if rc and pc:
    print(f"{'CPU per frame':<16}{rc:>13.1f}{pc:>15.1f}{pc / rc:>7.1f}x   (mean thread CPU time over the timed loop: robust to other load)")
print("(Rust end_to_end includes wire decode and calibrate-apply; Python's starts at the calibrated frame.)")
print(f"peak RSS: Rust {rust.get('peak_rss_mb') or float('nan'):.1f} MB, Python {py['peak_rss_mb']:.1f} MB")
if "physics_parity" in py:
    pp = py["physics_parity"]
    print(f"physics step, Python vs Rust on identical inputs (the clip's own poses, {pp['steps']} steps): root max {pp['root_max_m'] * 1e3:.3f} mm, rotations max {pp['angle_max_deg']:.3f} deg")
if "root_vs_rust_m" in py:
    r = py["root_vs_rust_m"]
    print(f"root position, Python vs Rust pipeline over the first {r['frames']} frames: median {r['median']*100:.2f} cm, max {r['max']*100:.2f} cm"
          " (each side feeds its physics its own network outputs; they agree to float32 rounding, and a trajectory"
          " near a contact-label threshold amplifies that)")
PYEOF
