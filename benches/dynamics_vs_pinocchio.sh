#!/usr/bin/env bash
# simucap-dynamics vs Pinocchio on the same model, measured in one run, back to back, ROUNDS times.
#
#   benches/dynamics_vs_pinocchio.sh [ROUNDS]        (default 3)
#
# Per round, back to back: criterion (release; medians of long samples), then the same
# short-loop scheme on every side (REPEAT loops of NUMBER calls, median; short loops dodge the
# preemption of a busy machine): simucap (crates/dynamics/examples/timing.rs), Pinocchio in C++
# (benches/reference/pinocchio_bench.cpp, if g++ and Eigen headers are there:
# apt-get install g++ libeigen3-dev; built against the pip wheel's headers and libraries) and
# Pinocchio from Python (benches/reference/pinocchio_bench.py, which prints the table and ratios).
# Env: SIMUCAP_PYTHON (default .venv/bin/python, else python3), CARGO_TARGET_DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-3}
PY=${SIMUCAP_PYTHON:-.venv/bin/python}
[ -x "$PY" ] || PY=python3
TARGET=${CARGO_TARGET_DIR:-target}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "rustc: $(rustc --version); build: cargo bench (release profile, no target-cpu flags)"
cargo run --release -q -p simucap-dynamics --example export_model > "$WORK/model.json"
cargo bench -q -p simucap-dynamics --bench dynamics --no-run 2>/dev/null

# Optional C++ build of the Pinocchio reference.
CXXBENCH=""
PREFIX=$("$PY" -c 'import cmeel, os; print(os.path.join(os.path.dirname(cmeel.__file__), "..", "cmeel.prefix"))' 2>/dev/null || true)
if command -v g++ >/dev/null && [ -d /usr/include/eigen3 ] && [ -n "$PREFIX" ] && [ -d "$PREFIX/include/pinocchio" ]; then
  PREFIX=$(realpath "$PREFIX")
  echo "building the C++ Pinocchio benchmark (-O3, no -march flags, like the Rust build; minutes) ..."
  CXXBIN="$TARGET/pinocchio_bench"
  if [ "$CXXBIN" -nt benches/reference/pinocchio_bench.cpp ] || g++ -O3 -DNDEBUG -std=c++17 -w \
      -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS \
      -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -I/usr/include/eigen3 -I"$PREFIX/include" \
      benches/reference/pinocchio_bench.cpp -o "$CXXBIN" \
      -L"$PREFIX/lib" -lboost_serialization -lpinocchio_default -Wl,-rpath,"$PREFIX/lib"; then
    CXXBENCH="$CXXBIN"
    "$PY" -c "
import json, sys; sys.path.insert(0, 'benches/reference')
from pinocchio_model import RefModel
RefModel(json.load(open('$WORK/model.json'))).model.saveToText('$WORK/model.txt')"
  else
    echo "(C++ build failed; Python timings only)"
  fi
else
  echo "(no g++ / Eigen headers / Pinocchio headers: Python timings only)"
fi

cargo build -q --release -p simucap-dynamics --example timing
EXAMPLES="$TARGET/release/examples"
for r in $(seq 1 "$ROUNDS"); do
  echo
  echo "== round $r/$ROUNDS (load $(cut -d' ' -f1-3 /proc/loadavg))"
  cargo bench -q -p simucap-dynamics --bench dynamics -- --warm-up-time 1 --measurement-time 3 \
    '^dynamics/(rnea|nle|crba|aba|forward_kinematics|frame_jacobian_foot)$' >/dev/null 2>&1
  "$EXAMPLES/timing" 2001 50 > "$WORK/ours.txt"
  CXXARG=()
  if [ -n "$CXXBENCH" ]; then
    "$CXXBENCH" "$WORK/model.txt" 2001 50 2>/dev/null > "$WORK/cxx.txt"
    CXXARG=(--cxx "$WORK/cxx.txt")
  fi
  "$PY" benches/reference/pinocchio_bench.py "$WORK/model.json" --ours "$WORK/ours.txt" "${CXXARG[@]}" \
    --criterion "$TARGET/criterion" --repeat 2001 --number 50
done
