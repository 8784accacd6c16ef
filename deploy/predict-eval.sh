#!/usr/bin/env bash
# The paper's prediction comparison, end to end (docs/predictor.md "Prediction comparison"):
#  1. records a mixed-behaviour dataset of each scenario (random AV actions; split by seed),
#  2. trains the four LSTM/AE kinematic baselines per scenario,
#  3. fits shared GP hyperparameters over all scenarios' train splits (fit-gp, the online mode),
#  4. trains two HPNs on a larger highway recording: a history window of 3 frames and the current
#     frame only,
#  5. evaluates PE (eight methods, five scenarios; per-vehicle GP fits), PE of the GPs in online
#     mode and of GP-indirect's diagnostic variants, and PRE (HPN with history vs current only),
#  6. draws the HPN loss curves and prediction-chain strips.
# Usage: bash deploy/predict-eval.sh [OUT_DIR]   (default experiments/predictor; BUILD=build)
# Knobs (environment): EPISODES (60 per scenario), KIN_EPOCHS (15), HPN_EPISODES (200, highway),
# HPN_EPOCHS (12; the models keep the epoch of lowest validation loss), SCENARIOS. Steps whose outputs exist are skipped (delete them to redo).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-experiments/predictor}
BUILD=${BUILD:-build}
EPISODES=${EPISODES:-60}
KIN_EPOCHS=${KIN_EPOCHS:-15}
HPN_EPISODES=${HPN_EPISODES:-200}
HPN_EPOCHS=${HPN_EPOCHS:-12}
SCENARIOS=${SCENARIOS:-"highway merge exit intersection roundabout"}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1  # two shared cores: one thread per process
P=$BUILD/predictor/foresight-predict
[ -x "$P" ] || { echo "predict-eval: $P not built (cmake --build $BUILD --target foresight-predict)" >&2; exit 1; }
mkdir -p "$OUT/models" "$OUT/eval" "$OUT/log"
start=$(date +%s)
stamp() { echo "[predict-eval $(( $(date +%s) - start )) s] $*"; }

dirs=""
for s in $SCENARIOS; do
  printf '{"%s": {"behaviour": "mixed"}}\n' "$s" > "$OUT/config_$s.json"
  if [ ! -f "$OUT/data/$s/index.json" ]; then
    stamp "recording $s ($EPISODES episodes)"
    "$P" record --scenario "$s" --episodes "$EPISODES" --seed 0 --policy random --config "$OUT/config_$s.json" \
      --out "$OUT/data/$s" | tail -1
  fi
  dirs="${dirs:+$dirs,}$OUT/data/$s"
done

# Kinematic baselines: two trainings at a time (one per core).
for s in $SCENARIOS; do
  for m in lstm-direct lstm-indirect ae-direct ae-indirect; do
    mkdir -p "$OUT/models/$s"
    [ -f "$OUT/models/$s/$m.json" ] && continue
    stamp "training $m on $s"
    "$P" train-kinematic --data "$OUT/data/$s" --method "$m" --epochs "$KIN_EPOCHS" --out "$OUT/models/$s/$m" \
      > "$OUT/log/train_${s}_$m.log" 2>&1 &
    while [ "$(jobs -rp | wc -l)" -ge 2 ]; do wait -n; done
  done
done
wait

# a fit from before the time origin was recorded holds for another origin: fit again
if [ ! -f "$OUT/models/gp_shared.json" ] || ! grep -q time_origin "$OUT/models/gp_shared.json"; then
  stamp "fitting shared GP hyperparameters (all train windows of all scenarios)"
  "$P" fit-gp --data "$dirs" --out "$OUT/models/gp_shared.json" --max-windows 1000000 | tee "$OUT/log/fit_gp.log"
fi

H=$OUT/data/highway_hpn
if [ ! -f "$H/index.json" ]; then
  stamp "recording highway for the HPN ($HPN_EPISODES episodes, seeds from 1000)"
  "$P" record --scenario highway --episodes "$HPN_EPISODES" --seed 1000 --policy random \
    --config "$OUT/config_highway.json" --out "$H" | tail -1
fi
if [ ! -f "$OUT/models/hpn_w3.json" ] || [ ! -f "$OUT/models/hpn_w1.json" ]; then
  stamp "training the HPNs (window 3 and window 1, $HPN_EPOCHS epochs, side by side)"
  "$P" train --data "$H" --epochs "$HPN_EPOCHS" --window 3 --out "$OUT/models/hpn_w3" > "$OUT/log/hpn_w3.log" 2>&1 &
  "$P" train --data "$H" --epochs "$HPN_EPOCHS" --window 1 --out "$OUT/models/hpn_w1" > "$OUT/log/hpn_w1.log" 2>&1 &
  wait
fi

stamp "evaluating"
"$P" eval --data "$dirs" --out "$OUT/eval" --models "$OUT/models" | tee "$OUT/log/eval.log"
"$P" eval --data "$dirs" --out "$OUT/eval/online" --methods gp-direct,gp-indirect,gp-indirect-hold-psi,gp-indirect-hold-v \
  --config "$OUT/models/gp_shared.json" > "$OUT/log/eval_online.log"
"$P" eval --data "$dirs" --out "$OUT/eval/diagnostic" --methods cs,ca,gp-indirect,gp-indirect-hold-psi,gp-indirect-hold-v \
  > "$OUT/log/eval_diagnostic.log"
"$P" eval --data "$H" --out "$OUT/eval/highway_pre" --methods cs \
  --hpn "$OUT/models/hpn_w3" --hpn-current "$OUT/models/hpn_w1" | tee -a "$OUT/log/eval.log"
"$P" plot-losses --in "$OUT/models/hpn_w3.losses.csv:window 3,$OUT/models/hpn_w1.losses.csv:window 1" \
  --out "$OUT/eval/hpn_losses.png"
"$P" chain-strip --data "$H" --model "$OUT/models/hpn_w3" --out "$OUT/eval/chain_strip_w3.png" --steps 4 --frame 2
"$P" chain-strip --data "$H" --model "$OUT/models/hpn_w1" --out "$OUT/eval/chain_strip_w1.png" --steps 4 --frame 2
stamp "done: $OUT/eval/{pe.md,pe.png,online/pe.md,diagnostic/pe.md,highway_pre/pre.md,hpn_losses.png,chain_strip_*.png}"
