#!/usr/bin/env bash
# Sets up and runs every test of the project (what CI runs): formatting, lints, the Rust tests
# (unit, property, vectors, Pinocchio agreement, physical tests, end-to-end over a virtual serial
# pair), the C reference's tests and its Cortex-M4 size build, and the Python tests.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
export SIMUCAP_PYTHON="$PWD/.venv/bin/python"

step() { echo; echo "=== $* ==="; }

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy (workspace, all targets, -D warnings)"
cargo clippy --workspace --all-targets --quiet -- -D warnings

step "wire crate builds without std"
cargo build -p simucap-wire --no-default-features --quiet

step "cargo test (workspace)"
cargo test --workspace --quiet 2>&1 | tee /tmp/simucap-cargo-test.log
if grep -q "test result: FAILED" /tmp/simucap-cargo-test.log; then exit 1; fi

if [ -f firmware-protocol/c/Makefile ]; then
    step "C reference: make test, make size"
    make -C firmware-protocol/c --no-print-directory test
    make -C firmware-protocol/c --no-print-directory size
fi

if [ -d models/training/tests ]; then
    step "Python tests"
    .venv/bin/python -m pytest -q models/training/tests
fi

step "all tests passed"
