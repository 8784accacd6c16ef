#!/usr/bin/env bash
# foresight-predict record + train end to end: a tiny dataset (seeds 7, 8: train, validation),
# two epochs of the HPN, the model files written; bad arguments are exit 1.
set -u
BIN=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
"$BIN" record --scenario highway --episodes 2 --seed 7 --out "$work/data" --policy random --max-steps 3 \
  > "$work/rec.out" 2>&1 || fail "record: $(cat "$work/rec.out")"
[ -f "$work/data/index.json" ] || fail "no index.json"
[ -f "$work/data/train/episode_7/agent0_vm.npy" ] || fail "no train episode"
[ -f "$work/data/validation/episode_8/tracks.npy" ] || fail "no validation tracks"
"$BIN" train --data "$work/data" --epochs 2 --out "$work/hpn.pt" --window 2 > "$work/train.out" 2>&1 \
  || fail "train: $(cat "$work/train.out")"
grep -q "^epoch 2: train loss .* validation loss" "$work/train.out" || fail "no epoch lines: $(cat "$work/train.out")"
[ -f "$work/hpn.pt" ] && [ -f "$work/hpn.pt.json" ] || fail "no model files"
"$BIN" record --scenario nowhere --episodes 1 --seed 0 --out "$work/x" > /dev/null 2>&1
[ $? -eq 1 ] || fail "unknown scenario should exit 1"
"$BIN" train --data "$work/missing" --epochs 1 --out "$work/m.pt" > /dev/null 2>&1
[ $? -eq 1 ] || fail "missing data should exit 1"
"$BIN" record --scenario highway --episodes 0 --seed 0 --out "$work/x" > /dev/null 2>&1
[ $? -eq 1 ] || fail "--episodes 0 should exit 1"
echo "ok"
