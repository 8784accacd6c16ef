#!/usr/bin/env bash
# Sets up the machine (Debian packages), builds with warnings as errors and runs the whole test
# suite with CTest on every core (JOBS). Usage: [JOBS=N] bash deploy/test.sh [build-dir]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
bash deploy/install-deps.sh
# the cores, counted before OMP_NUM_THREADS is set: nproc reads it (OMP_NUM_THREADS=1 nproc is 1,
# which built and tested on one core)
JOBS=${JOBS:-$(getconf _NPROCESSORS_ONLN)}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 FORESIGHT_LOG=warn
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DFORESIGHT_WERROR=ON
cmake --build "$BUILD" -j"$JOBS"
ctest --test-dir "$BUILD" --output-on-failure -j"$JOBS" --timeout 600
