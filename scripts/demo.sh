#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds stagvio and runs the main job:
# the whole stage chain on a short generated sequence, printing per-stage
# diagnostics for every frame. Extra arguments go to `stagvio demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2
./build/stagvio demo "$@"
