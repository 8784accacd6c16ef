#!/usr/bin/env bash
# The main job for now: sets up the machine, builds, and runs every scenario with random AV
# actions, writing a top-down video of each into out/ (AVs green, HVs blue, mission vehicle
# yellow, crashed red). Training over DDS replaces this in a later part (issue 4).
# Usage: bash deploy/demo.sh [seed]
set -euo pipefail
cd "$(dirname "$0")/.."
SEED=${1:-0}
bash deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(getconf _NPROCESSORS_ONLN)" --target foresight-sim
mkdir -p out
for s in highway merge exit intersection roundabout; do
  ./build/actors/foresight-sim run --scenario "$s" --seed "$SEED" --episodes 1 --policy random --video "out/$s.avi"
done
echo "videos written to $(pwd)/out/"
