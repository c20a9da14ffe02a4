#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds stagvio and runs the main job:
# simulates a short, highly dynamic city drive and runs the whole pipeline on
# it (replayed simulated detections -> adaptive prompt tracker -> box masks ->
# morphological refinement -> KLT + ANMS -> sliding-window VIO), printing the
# speed, the mask and feature figures and the ATE against the ground truth.
# Outputs land in build/demo/ (trajectory, diagnostics, overlays).
# Extra arguments go to `stagvio run`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2
rm -rf build/demo
./build/stagvio sim --env day --level high --duration 8 --seed 1 --quiet --out build/demo/sequence
# The estimator starts from the ground-truth state: visual-inertial
# initialization from scratch is still to come.
./build/stagvio run build/demo/sequence --out build/demo/run --init-from-gt --visualize build/demo/run/overlays "$@"
