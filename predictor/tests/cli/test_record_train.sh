#!/usr/bin/env bash
# foresight-predict end to end on a tiny dataset (seeds 7, 8, 9: train, validation, test):
# record, train (HPN, two windows), train-kinematic, eval (PE and PRE reports), fit-gp and eval in
# online mode, plot-losses, chain-strip; the files each writes; bad arguments are exit 2, bad or
# missing input files exit 1.
set -u
BIN=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
"$BIN" record --scenario highway --episodes 3 --seed 7 --out "$work/data" --policy random --max-steps 8 \
  > "$work/rec.out" 2>&1 || fail "record: $(cat "$work/rec.out")"
[ -f "$work/data/index.json" ] || fail "no index.json"
[ -f "$work/data/train.h5" ] || fail "no train split file"
[ -f "$work/data/validation.h5" ] || fail "no validation split file"
"$BIN" train --data "$work/data" --epochs 2 --out "$work/hpn.pt" --window 2 > "$work/train.out" 2>&1 \
  || fail "train: $(cat "$work/train.out")"
grep -q "^epoch 2: train loss .* validation loss" "$work/train.out" || fail "no epoch lines: $(cat "$work/train.out")"
[ -f "$work/hpn.pt" ] && [ -f "$work/hpn.pt.json" ] || fail "no model files"
grep -q "epoch [12] of lowest validation loss" "$work/train.out" || fail "best epoch not reported: $(cat "$work/train.out")"
"$BIN" train --data "$work/data" --epochs 1 --out "$work/x.pt" --keep first > /dev/null 2> "$work/err"
[ $? -eq 2 ] && grep -q -- "--keep: must be best or last, got 'first'" "$work/err" || fail "--keep first: $(cat "$work/err")"
[ "$(wc -l < "$work/hpn.pt.losses.csv")" -eq 3 ] || fail "losses.csv: $(cat "$work/hpn.pt.losses.csv")"
"$BIN" train --data "$work/data" --epochs 1 --out "$work/hpn1.pt" --window 1 > "$work/train1.out" 2>&1 \
  || fail "train window 1: $(cat "$work/train1.out")"

mkdir -p "$work/models"
for m in lstm-indirect ae-direct; do
  "$BIN" train-kinematic --data "$work/data" --method "$m" --epochs 1 --out "$work/models/$m" > "$work/tk.out" 2>&1 \
    || fail "train-kinematic $m: $(cat "$work/tk.out")"
  [ -f "$work/models/$m" ] && [ -f "$work/models/$m.json" ] || fail "no $m model files"
done
"$BIN" eval --data "$work/data" --out "$work/eval" --models "$work/models" --max-windows 20 --chain-steps 2 \
  --methods cs,ca,gp-indirect,lstm-indirect,ae-direct,lstm-direct --hpn "$work/hpn.pt" --hpn-current "$work/hpn1.pt" \
  > "$work/eval.out" 2>&1 || fail "eval: $(cat "$work/eval.out")"
for f in pe.csv pe.md pe.png pre.csv pre.md; do [ -s "$work/eval/$f" ] || fail "eval wrote no $f"; done
[ "$(grep -c '^highway,' "$work/eval/pe.csv")" -eq 5 ] || fail "pe.csv rows: $(cat "$work/eval/pe.csv")"
grep -q "lstm-direct.*not evaluated: no trained model" "$work/eval/pe.md" || fail "pe.md: $(cat "$work/eval/pe.md")"
# every PE is a finite non-negative number, increasing from 1 s to 4 s for CS
awk -F, 'NR > 1 { for (i = 4; i <= 7; ++i) if (!($i >= 0 && $i < 1000)) { print "bad PE " $0; exit 1 } }
  $2 == "cs" && !($4 <= $7) { print "CS PE not growing " $0; exit 1 }' "$work/eval/pe.csv" || fail "pe.csv values"
[ "$(wc -l < "$work/eval/pre.csv")" -eq 5 ] || fail "pre.csv: $(cat "$work/eval/pre.csv")"
# every pre.csv row has the header's fields (the HPN's label holds commas: quoted)
python3 -c 'import csv, sys; r = list(csv.reader(open(sys.argv[1]))); sys.exit(any(len(x) != len(r[0]) for x in r))' \
  "$work/eval/pre.csv" || fail "pre.csv rows differ from its header: $(cat "$work/eval/pre.csv")"
# fit-gp: shared hyperparameters as a predictor config, then eval in online mode with the
# diagnostic variants; holding the heading leaves exactly CS's lateral error.
"$BIN" fit-gp --data "$work/data" --out "$work/gp.json" --max-windows 50 --restarts 1 > "$work/fit.out" 2>&1 \
  || fail "fit-gp: $(cat "$work/fit.out")"
for k in speed heading x y; do grep -q "\"$k\"" "$work/gp.json" || fail "gp.json lacks $k: $(cat "$work/gp.json")"; done
"$BIN" eval --data "$work/data" --out "$work/online" --max-windows 20 --config "$work/gp.json" \
  --methods cs,gp-indirect,gp-indirect-hold-psi,gp-indirect-hold-v > "$work/online.out" 2>&1 \
  || fail "eval --config gp.json: $(cat "$work/online.out")"
awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "lat_4s") c = i; next }
  { lat[$2] = $c } END { if (c == 0 || lat["cs"] == "" || lat["cs"] != lat["gp-indirect-hold-psi"]) {
    print "lat_4s cs " lat["cs"] " vs hold-psi " lat["gp-indirect-hold-psi"]; exit 1 } }' "$work/online/pe.csv" \
  || fail "hold-psi lateral error: $(cat "$work/online/pe.csv")"
"$BIN" fit-gp --data "$work/data" --out "$work/gp2.json" --backend sparse > /dev/null 2>&1
[ $? -eq 2 ] || fail "fit-gp --backend sparse should exit 2"
"$BIN" fit-gp --data "$work/data" --out "$work/gp2.json" --history 5000 > "$work/fit2.out" 2>&1
[ $? -eq 1 ] && grep -q "no train windows" "$work/fit2.out" || fail "fit-gp without windows: $(cat "$work/fit2.out")"
"$BIN" plot-losses --in "$work/hpn.pt.losses.csv:w2,$work/hpn1.pt.losses.csv:w1" --out "$work/losses.png" \
  > /dev/null 2>&1 && [ -s "$work/losses.png" ] || fail "plot-losses"
"$BIN" chain-strip --data "$work/data" --model "$work/hpn.pt" --out "$work/strip.png" --steps 2 > "$work/cs.out" 2>&1 \
  && [ -s "$work/strip.png" ] || fail "chain-strip: $(cat "$work/cs.out")"
"$BIN" plot-losses --in "$work/data/index.json" --out "$work/x.png" > /dev/null 2>&1
[ $? -eq 1 ] || fail "plot-losses of a non-losses file should exit 1"
"$BIN" record --scenario nowhere --episodes 1 --seed 0 --out "$work/x" > /dev/null 2>&1
[ $? -eq 2 ] || fail "unknown scenario should exit 2"
"$BIN" train --data "$work/missing" --epochs 1 --out "$work/m.pt" > /dev/null 2>&1
[ $? -eq 1 ] || fail "missing data should exit 1"
"$BIN" record --scenario highway --episodes 0 --seed 0 --out "$work/x" > /dev/null 2> "$work/err"
[ $? -eq 2 ] && grep -q -- "--episodes: must be an integer in \[1, 1000000\], got '0'" "$work/err" ||
  fail "--episodes 0: $(cat "$work/err")"
"$BIN" chain-strip --data "$work/data" --model "$work/hpn.pt" --out "$work/s.png" --frame 0 > /dev/null 2> "$work/err"
[ $? -eq 2 ] && grep -q -- "--frame: must be an integer in \[1, 1000000\]" "$work/err" || fail "--frame 0: $(cat "$work/err")"
echo "ok"
