#!/usr/bin/env bash
# Reproduces every committed model from the shared data, on a 2-core CPU, in one command:
#
#   models/training/train_all.sh [DATA=../shared/data] [DATASET=/tmp/simucap-dataset]
#
# Stages (times on the 2-core development machine are in models/README.md):
#   1. `simucap dataset build`   the dataset export (IMU synthesis, noise, split)      ~1 min
#   2. `simucap dataset physics` our Rust physics optimiser over every sequence, driven by
#                                perturbed ground truth: the TSN's input trajectories  ~5 min
#   3. networks, three jobs at once (one thread each), each with a wall-clock budget:
#        kinematic nets (= full's nets)           60 min
#        old nets (= old_tsn's nets)              50 min
#        kinematic nets on the permissive subset  45 min
#   4. a TSN on the physics-of-perturbed-ground-truth trajectories (old_tsn; 45 min on all data,
#      15 on the permissive subset), one thread each;
#   5. `simucap dataset physics --models models --config old|full`: the real pipeline (each
#      configuration's networks, then the physics optimiser) over every sequence: the trajectory
#      the pipeline really feeds its TSN (crates/dataset/FORMAT.md 7.1)                   ~11-25 min
#   6. each TSN configuration's TSN fine-tuned from stage 4's on its own pipeline's trajectories
#      (--tsn-init, --tsn-physics physics-<config>; 16 min each): old_tsn on physics-old, full
#      (kinematic's nets) on physics-full. Nothing else is trained twice (--nets-from).
#   The committed TSNs took one more step than this script: stage 4 was a fixed-window TSN
#   (23.5 min) fine-tuned for 22 min into the sliding-window one (models/README.md); this script
#   trains the sliding-window TSN directly for the same time.
# Every configuration can also be trained on its own, from scratch:
#   python -m simucap_train --data DATASET --out models --config full ...   (see models/README.md)
set -euo pipefail
cd "$(dirname "$0")/../.."
DATA=${1:-../shared/data}
DS=${2:-/tmp/simucap-dataset}
PY=${PYTHON:-.venv/bin/python}
BIN=${SIMUCAP:-target/release/simucap}
LOGS=${LOGS:-$DS/logs}
[ -x "$BIN" ] || cargo build --release --bin simucap
[ -f "$DS/index.json" ] || "$BIN" dataset build --data "$DATA" --out "$DS"
[ -f "$DS/physics/index.json" ] || "$BIN" dataset physics --data "$DS" --jobs 2
mkdir -p "$LOGS"
COMMON=(--data "$DS" --hidden 64 --window 90 --lr 1e-3 --threads 1 --seed 0)
TSN=(--tsn-width 128 --tsn-ff 512)
train() { (cd models/training && "../../$PY" -m simucap_train "$@"); }
train "${COMMON[@]}" --out .. --config kinematic --budget-minutes 60 > "$LOGS/kinematic.log" 2>&1 &
train "${COMMON[@]}" --out .. --config old --budget-minutes 50 > "$LOGS/old.log" 2>&1 &
train "${COMMON[@]}" --out ../permissive --config kinematic --licence permissive --budget-minutes 45 > "$LOGS/kinematic_permissive.log" 2>&1 &
wait
train "${COMMON[@]}" "${TSN[@]}" --tsn-budget-minutes 45 --out "$DS/tsn-gt" --config old_tsn --nets-from ../old > "$LOGS/tsn_gt.log" 2>&1 &
train "${COMMON[@]}" "${TSN[@]}" --tsn-budget-minutes 15 --out ../permissive --config full --licence permissive --nets-from ../permissive/kinematic > "$LOGS/full_permissive.log" 2>&1 &
wait
# full's manifest for the pipeline driver (its TSN is replaced in stage 6; physics does not read it).
train "${COMMON[@]}" "${TSN[@]}" --out .. --config full --nets-from ../kinematic --tsn-from "$DS/tsn-gt/old_tsn" > "$LOGS/full_gt.log" 2>&1
"$BIN" dataset physics --data "$DS" --models models --config old --jobs 1 > "$LOGS/physics_old.log" 2>&1 &
"$BIN" dataset physics --data "$DS" --models models --config full --jobs 1 > "$LOGS/physics_full.log" 2>&1 &
wait
train "${COMMON[@]}" "${TSN[@]}" --tsn-budget-minutes 16 --out .. --config old_tsn --nets-from ../old --tsn-init "$DS/tsn-gt/old_tsn" --tsn-physics physics-old > "$LOGS/old_tsn.log" 2>&1 &
train "${COMMON[@]}" "${TSN[@]}" --tsn-budget-minutes 16 --out .. --config full --nets-from ../kinematic --tsn-init "$DS/tsn-gt/old_tsn" --tsn-physics physics-full > "$LOGS/full.log" 2>&1 &
wait
rm -rf models/permissive/kinematic   # an intermediate: permissive full holds the same networks
echo "trained; logs in $LOGS"
