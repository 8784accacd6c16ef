#!/usr/bin/env bash
# Sets up the machine (Debian packages), builds with warnings as errors and runs the whole test
# suite with CTest. Usage: bash deploy/test.sh [build-dir]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
bash deploy/install-deps.sh
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 FORESIGHT_LOG=warn
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DFORESIGHT_WERROR=ON
cmake --build "$BUILD" -j"$(nproc)"
ctest --test-dir "$BUILD" --output-on-failure -j"$(nproc)" --timeout 600
