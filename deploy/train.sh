#!/usr/bin/env bash
# The main job: sets up the machine (Debian packages), builds, and trains a local fleet on the
# small default config (learner + 2 actors + monitor over Fast DDS, about 10 minutes on a 2-core
# machine), then prints the evaluation table of the trained agent beside an untrained network
# and always-IDLE on the same seeds. Ctrl-C stops the training early (the learner writes its final
# checkpoint) and goes on to the evaluation. The fleet's page is on http://127.0.0.1:8765/
# ($FORESIGHT_HTTP_PORT) while it runs.
# Usage: bash deploy/train.sh [CONFIG.json]
set -euo pipefail
cd "$(dirname "$0")/.."
CONFIG=${1:-deploy/config/local.json}
bash deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(getconf _NPROCESSORS_ONLN)" --target foresight-learner foresight-actor foresight-monitor foresight-eval foresight-curve
exec bash deploy/run-fleet.sh "$CONFIG" build --http-port "${FORESIGHT_HTTP_PORT:-8765}"
