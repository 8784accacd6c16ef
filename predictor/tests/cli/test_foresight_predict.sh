#!/usr/bin/env bash
# End-to-end checks of foresight-predict: the output format of every implemented method, and a
# clear error (file, line, problem) with exit code 1 for each kind of bad input file, exit code 2
# with the option and its allowed values for each bad argument, never a crash.
set -uo pipefail
BIN=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

# expect_error CODE PATTERN ARGS...: the command exits with CODE and stderr matches PATTERN.
expect_error() {
  local code=$1 pattern=$2
  shift 2
  "$BIN" "$@" > "$work/out" 2> "$work/err"
  local rc=$?
  [ "$rc" -eq "$code" ] || fail "'$*' exited $rc, expected $code (stderr: $(cat "$work/err"))"
  grep -q -- "$pattern" "$work/err" || fail "'$*': stderr '$(cat "$work/err")' does not match '$pattern'"
}

# A straight constant-velocity track: 20 samples at 0.1 s, 20 m/s along +x.
awk 'BEGIN { print "t,x,y,v,psi"; for (i = 0; i < 20; ++i) printf "%.10g,%.10g,4,20,0\n", i * 0.1, i * 2 }' \
  > "$work/track.csv"

for m in cs ca gp-direct gp-indirect; do
  "$BIN" kinematics --method "$m" --in "$work/track.csv" --horizon 4 --out "$work/pred_$m.csv" \
    || fail "$m: exit $?"
  [ "$(head -1 "$work/pred_$m.csv")" = "t,x,y,v,psi" ] || fail "$m: header"
  [ "$(tail -n +2 "$work/pred_$m.csv" | wc -l)" -eq 40 ] || fail "$m: expected 40 rows"
  # last row: t = 5.9 s, x = 118 m within 1 cm
  awk -F, -v m="$m" 'END { if ($1 < 5.899 || $1 > 5.901 || $2 < 117.99 || $2 > 118.01 || $3 < 3.99 || $3 > 4.01) {
      print m ": last row " $0; exit 1 } }' "$work/pred_$m.csv" || fail "$m: wrong prediction"
done

# --help of the program lists every subcommand; each subcommand's --help exits 0 and names its options.
# (No pipes: grep -q would close them early, SIGPIPE under pipefail.)
"$BIN" --help > "$work/help.out" || fail "--help exit $?"
for c in kinematics record train train-kinematic fit-gp eval chain-strip plot-losses; do
  grep -q "^  $c " "$work/help.out" || fail "--help does not list $c: $(cat "$work/help.out")"
done
help_names() {  # help_names COMMAND OPTION...
  local c=$1
  shift
  "$BIN" "$c" --help > "$work/help.out" || fail "$c --help exit $?"
  for o in "$@"; do grep -q -- "$o" "$work/help.out" || fail "$c --help lacks $o: $(cat "$work/help.out")"; done
}
help_names kinematics --method --in --horizon --out --config --model "a number in \[0.01, 3600\]"
help_names record --scenario --episodes --seed --out --config --policy --max-steps
help_names train --data --epochs --out --window --batch --lr --seed --max-samples --keep "an integer in \[1, 64\]; default 3"
help_names train-kinematic --data --method --out --epochs --history --future --stride --seed --max-windows --batch --lr
help_names fit-gp --data --out --history --stride --max-windows --restarts --backend --vehicles
help_names eval --data --out --models --methods --history --horizon --stride --vehicles --max-windows --config --hpn \
  --hpn-current --chain-steps
help_names chain-strip --data --model --out --split --sample --steps --frame --scale
help_names plot-losses --in --out
expect_error 2 "A subcommand is required"
expect_error 2 "Run with --help for more information."

# the learned methods need a model (train-kinematic); eval needs data
for m in lstm-direct lstm-indirect ae-direct ae-indirect; do
  expect_error 1 "'$m' needs a trained model" \
    kinematics --method "$m" --in "$work/track.csv" --horizon 4 --out "$work/p.csv"
  expect_error 1 "nomodel.json" \
    kinematics --method "$m" --model "$work/nomodel" --in "$work/track.csv" --horizon 4 --out "$work/p.csv"
done
expect_error 2 "--data is required" eval --out "$work/e"
expect_error 1 "index.json" eval --data "$work/nodata" --out "$work/e"
expect_error 2 "unknown method 'kalman'" eval --data "$work/nodata" --out "$work/e" --methods cs,kalman
expect_error 1 "m.json: cannot open file" eval --data "$work/nodata" --out "$work/e" --hpn "$work/m"  # checked before any work
expect_error 2 "--pre-only needs --hpn or --hpn-current" eval --data "$work/nodata" --out "$work/e" --pre-only
expect_error 2 "--chain-steps: must be an integer in \[1, 64\], got '65'" eval --data "$work/nodata" --out "$work/e" \
  --chain-steps 65
expect_error 2 "--vehicles: must be hv, av or all, got 'cars'" eval --data "$work/nodata" --out "$work/e" --vehicles cars
expect_error 2 "^foresight-predict: error: unknown command 'fly' (commands: kinematics, record" fly

# bad arguments: exit 2, naming the option and its allowed values
expect_error 2 "--method: must be gp-direct, .* or ae-indirect, got 'kalman'" \
  kinematics --method kalman --in "$work/track.csv" --horizon 4 --out "$work/p.csv"
expect_error 2 "--horizon: must be a number in \[0.01, 3600\], got '0'" \
  kinematics --method cs --in "$work/track.csv" --horizon 0 --out "$work/p.csv"
expect_error 2 "--horizon: must be a number in \[0.01, 3600\], got '-2'" \
  kinematics --method cs --in "$work/track.csv" --horizon -2 --out "$work/p.csv"
expect_error 2 "--horizon: must be a number in \[0.01, 3600\], got 'abc'" \
  kinematics --method cs --in "$work/track.csv" --horizon abc --out "$work/p.csv"
expect_error 1 "shorter than the sampling interval" kinematics --method cs --in "$work/track.csv" --horizon 0.05 --out "$work/p.csv"
expect_error 2 "--out is required" kinematics --method cs --in "$work/track.csv" --horizon 4
expect_error 2 "Run with --help for more information." kinematics --method cs --in "$work/track.csv" --horizon 4
expect_error 2 "not expected: .*--speed" kinematics --method cs --speed 3 --in "$work/track.csv" --horizon 4 --out "$work/p.csv"
expect_error 2 "--horizon: 1 required SECONDS missing" kinematics --method cs --in "$work/track.csv" --out "$work/p.csv" --horizon
expect_error 1 "nope.csv: cannot open" kinematics --method cs --in "$work/nope.csv" --horizon 4 --out "$work/p.csv"
expect_error 1 "cannot create .*/no/dir/p.csv" kinematics --method cs --in "$work/track.csv" --horizon 4 --out "$work/no/dir/p.csv"

# bad CSV files: name the file and the line
bad() {  # bad NAME PATTERN CONTENT
  printf "%b" "$3" > "$work/$1.csv"
  expect_error 1 "$work/$1.csv:$2" kinematics --method gp-indirect --in "$work/$1.csv" --horizon 1 --out "$work/p.csv"
}
bad missing_col "1: header must be 't,x,y,v,psi'.*missing column(s) psi" "t,x,y,v\n0,0,0,1\n0.1,0,0,1\n0.2,0,0,1\n"
bad extra_col "1: header.*unexpected column(s) 'a'" "t,x,y,v,psi,a\n0,0,0,1,0,0\n"
bad short_row "3: expected 5 cells" "t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1\n0.2,0,0,1,0\n"
bad long_row "4: expected 5 cells" "t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1,0\n0.2,0,0,1,0,9\n"
bad two_rows "3: needs at least 3 data rows, got 2" "t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1,0\n"
bad nonuniform "5: non-uniform sampling" "t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1,0\n0.2,0,0,1,0\n0.31,0,0,1,0\n0.4,0,0,1,0\n"
bad decreasing "3: time" "t,x,y,v,psi\n0,0,0,1,0\n-0.1,0,0,1,0\n-0.2,0,0,1,0\n"
bad nan "3: column v: 'nan' is not finite" "t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,nan,0\n0.2,0,0,1,0\n"
bad inf "2: column x: 'inf' is not finite" "t,x,y,v,psi\n0,inf,0,1,0\n0.1,0,0,1,0\n0.2,0,0,1,0\n"
bad text "4: column psi: 'left' is not a number" "t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1,0\n0.2,0,0,1,left\n"
bad empty "1: empty file" ""

# a config file overrides the GP defaults and is validated
echo '{"fit": {"restarts": 0}, "history": 10}' > "$work/cfg.json"
"$BIN" kinematics --method gp-indirect --in "$work/track.csv" --horizon 1 --out "$work/p.csv" --config "$work/cfg.json" \
  || fail "config run"
echo '{"fit": {"restars": 0}}' > "$work/typo.json"
expect_error 1 "unknown key" kinematics --method gp-indirect --in "$work/track.csv" --horizon 1 --out "$work/p.csv" \
  --config "$work/typo.json"
echo "all foresight-predict checks passed"
