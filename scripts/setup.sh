#!/usr/bin/env bash
# Installs everything simucap's build, tests and demo need on a fresh Debian machine (idempotent).
#   - Debian packages: socat (virtual serial pairs), gcc-arm-none-eabi (firmware size check)
#   - a Python virtual environment in .venv with scripts/requirements.txt (Pinocchio as the dynamics
#     oracle, numpy/h5py/scipy for data checks, safetensors for the dataset reader, pytest)
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v socat >/dev/null 2>&1 || need_apt+=(socat)
command -v arm-none-eabi-gcc >/dev/null 2>&1 || need_apt+=(gcc-arm-none-eabi libnewlib-arm-none-eabi)
# The viewer's snapshot tests render with wgpu on Mesa's software GL (llvmpipe) through EGL.
ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so' || need_apt+=(libegl-mesa0 libgl1-mesa-dri libegl1)
if [ ${#need_apt[@]} -gt 0 ]; then
    echo "setup: installing Debian packages: ${need_apt[*]}"
    SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv"
    "$PY" -m venv .venv
fi
stamp=.venv/.requirements.sha
want=$(cat scripts/requirements.txt models/training/requirements.txt | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "setup: installing Python requirements into .venv"
    .venv/bin/pip install -q --disable-pip-version-check -r scripts/requirements.txt
    # PyPI's torch pulls in triton (1 GB) for GPUs; the CPU never uses it.
    .venv/bin/pip uninstall -q -y triton >/dev/null 2>&1 || true
    echo "$want" > "$stamp"
fi

# The Khronos glTF-Validator (pure JavaScript) gates the glTF export tests.
if [ ! -d crates/export/tests/node_modules/gltf-validator ]; then
    if command -v npm >/dev/null 2>&1; then
        echo "setup: installing gltf-validator (npm ci)"
        (cd crates/export/tests && npm ci --no-audit --no-fund --silent)
    else
        echo "setup: npm not found; glTF validation tests will skip (install Node.js 20)" >&2
    fi
fi

if ! command -v cargo >/dev/null 2>&1; then
    echo "setup: cargo not found; install Rust (https://rustup.rs) and re-run" >&2
    exit 1
fi
echo "setup: ok"
