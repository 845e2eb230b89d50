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
#   4. TSNs on the physics trajectories (26 min on all data, 15 on the smaller permissive subset; one on all data, trained with old_tsn, one on
#      the permissive subset, trained with permissive full); full = kinematic's nets + old_tsn's
#      TSN (--nets-from / --tsn-from: nothing is trained twice; the TSN's input is physics driven
#      by perturbed ground truth, the same for every configuration).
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
train "${COMMON[@]}" "${TSN[@]}" --tsn-budget-minutes 26 --out .. --config old_tsn --nets-from ../old > "$LOGS/old_tsn.log" 2>&1 &
train "${COMMON[@]}" "${TSN[@]}" --tsn-budget-minutes 15 --out ../permissive --config full --licence permissive --nets-from ../permissive/kinematic > "$LOGS/full_permissive.log" 2>&1 &
wait
train "${COMMON[@]}" "${TSN[@]}" --out .. --config full --nets-from ../kinematic --tsn-from ../old_tsn > "$LOGS/full.log" 2>&1
rm -rf models/permissive/kinematic   # an intermediate: permissive full holds the same networks
echo "trained; logs in $LOGS"
