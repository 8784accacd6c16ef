#!/usr/bin/env bash
# End-to-end checks of foresight-sim: replay output format and accuracy, clear errors on bad
# input, and a video of every scenario.
set -euo pipefail
SIM=$1
REF=$2
DATA=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
# expect CODE CMD...: runs CMD with stderr in $work/err and fails unless it exits with CODE.
expect() {
  local want=$1 rc=0
  shift
  "$@" > "$work/out" 2> "$work/err" || rc=$?
  [ "$rc" -eq "$want" ] || fail "exit $rc, not $want: $* ($(cat "$work/err"))"
}

# replay writes steps[0..K] for every vehicle, and agrees with the recording
"$SIM" replay "$REF/s1_free_4lane_16veh.json" --steps 20 --out "$work/out.json"
python3 - "$work/out.json" "$REF/s1_free_4lane_16veh.json" <<'PY' || fail "replay output"
import json, math, sys
out = json.load(open(sys.argv[1]))["steps"]
ref = json.load(open(sys.argv[2]))["steps"]
assert len(out) == 21, len(out)
assert len(out[0]) == 16
for k in range(21):
    for a, b in zip(out[k], ref[k]):
        assert set(a) == {"x", "y", "speed", "heading", "lane", "target_lane", "crashed"}, a.keys()
        assert math.hypot(a["x"] - b["x"], a["y"] - b["y"]) < 0.01
        assert a["lane"] == b["lane"] and a["crashed"] == b["crashed"]
PY
"$SIM" replay "$REF/s3_dense_idm_only_20veh.json" | grep -q "steps=150 vehicles=20" || fail "replay summary"

# malformed inputs: non-zero exit, a message naming the problem, no crash
echo '{"dt": 0.1, "lanes": 2, "initial": [{"x": 0}]}' > "$work/bad.json"
expect 1 "$SIM" replay "$work/bad.json"
grep -q "initial\[0\]: missing 'y'" "$work/err" || fail "unclear fixture error: $(cat "$work/err")"
echo '{"dt": 0.1,' > "$work/trunc.json"
expect 1 "$SIM" replay "$work/trunc.json"
grep -q "malformed JSON" "$work/err" || fail "unclear JSON error"
echo '{"highway": {"lanes": 99}}' > "$work/cfg.json"
expect 1 "$SIM" run --scenario highway --config "$work/cfg.json"
grep -q "highway.lanes" "$work/err" || fail "unclear config error: $(cat "$work/err")"

# usage errors (exit 2): the message names the option and states the allowed values in plain numbers
expect 2 "$SIM" run --scenario motorway
grep -q -- "--scenario: must be highway, merge, exit, intersection or roundabout, got 'motorway'" "$work/err" ||
  fail "unclear scenario error: $(cat "$work/err")"
expect 2 "$SIM" run --scenario highway --seed x
grep -q -- "--seed: must be an integer in \[0, 1000000000\], got 'x'" "$work/err" || fail "unclear seed error: $(cat "$work/err")"
grep -q "Run with --help for more information." "$work/err" || fail "no --help hint: $(cat "$work/err")"
expect 2 "$SIM" snapshot --scenario highway --time 601 --out "$work/x.png"
grep -q -- "--time: must be an integer in \[0, 600\], got '601'" "$work/err" || fail "unclear range error: $(cat "$work/err")"
expect 2 "$SIM" replay "$REF/s1_free_4lane_16veh.json" --bogus 1
grep -q "^foresight-sim: error: .*--bogus" "$work/err" || fail "unclear unknown-option error: $(cat "$work/err")"
expect 2 "$SIM" observe --scenario highway
grep -q -- "--out is required" "$work/err" || fail "unclear missing-option error: $(cat "$work/err")"
expect 2 "$SIM" frobnicate
grep -q "unknown command .frobnicate. (commands: replay, run, observe, snapshot)" "$work/err" || fail "unclear command error: $(cat "$work/err")"
expect 2 "$SIM"
# --help of the program and of each subcommand exits 0 and names the options
expect 0 "$SIM" --help
for c in replay run observe snapshot; do grep -q "^  $c " "$work/out" || fail "--help does not list $c"; done
expect 0 "$SIM" replay --help
grep -q -- "--steps INT" "$work/out" && grep -q -- "--out" "$work/out" || fail "replay --help: $(cat "$work/out")"
expect 0 "$SIM" run --help
for o in --scenario --seed --episodes --policy --video --config; do grep -q -- "$o" "$work/out" || fail "run --help lacks $o"; done
grep -q "an integer in \[1, 1000000\]; default 1" "$work/out" || fail "run --help lacks the --episodes range"
expect 0 "$SIM" observe --help
for o in --scenario --step --agent --out; do grep -q -- "$o" "$work/out" || fail "observe --help lacks $o"; done
expect 0 "$SIM" snapshot --help
grep -q -- "--time" "$work/out" || fail "snapshot --help lacks --time"

# every scenario runs and writes a non-empty video
for s in highway merge exit intersection roundabout; do
  "$SIM" run --scenario "$s" --seed 1 --episodes 1 --policy random --video "$work/$s.avi" > "$work/$s.txt"
  grep -q "^episode 0 scenario=$s" "$work/$s.txt" || fail "$s: no episode line"
  [ -s "$work/$s.avi" ] || fail "$s: empty video"
done
# observe: PNG per layer, raw floats with the right size, K as CSV with padding rows
mkdir -p "$work/obs"
"$SIM" observe --scenario roundabout --seed 2 --step 3 --agent 1 --out "$work/obs" > /dev/null
for f in vm_road.png vm_av.png vm_hv.png vm_mission.png vm.png vm.npy k.csv; do
  [ -s "$work/obs/$f" ] || fail "observe: missing $f"
done
python3 - "$work/obs" <<'PY' || fail "observe output"
import struct, sys
d = open(sys.argv[1] + "/vm.npy", "rb").read()
assert d[:6] == b"\x93NUMPY"
n = struct.unpack("<H", d[8:10])[0]
header = d[10:10 + n].decode()
assert "(4, 32, 128)" in header, header
assert len(d) - 10 - n == 4 * 32 * 128 * 4
rows = open(sys.argv[1] + "/k.csv").read().split()
assert rows[0] == "presence,x,y,v,psi" and len(rows) == 10, rows
assert rows[1].startswith("1,0,0,")
PY
expect 2 "$SIM" observe --scenario highway --agent 9 --out "$work/obs"
grep -q -- "--agent: must be an integer in \[0, 5\]" "$work/err" || fail "unclear agent error: $(cat "$work/err")"
echo '{"observation": {"preset": "tiny"}}' > "$work/cfg2.json"
expect 1 "$SIM" observe --scenario highway --config "$work/cfg2.json" --out "$work/obs"
grep -q "observation.preset" "$work/err" || fail "unclear preset error: $(cat "$work/err")"

# issue 12, item 10: n_steps beyond the bound is an error naming it (2^31 wrapped to 0 steps)
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d['n_steps']=2**31; json.dump(d, open(sys.argv[2],'w'))" \
  "$REF/s1_free_4lane_16veh.json" "$work/steps.json"
expect 1 "$SIM" replay "$work/steps.json"
grep -q "'n_steps' must be an integer in \[0, 10000000\]" "$work/err" || fail "unclear n_steps error: $(cat "$work/err")"
# 1,000 co-located vehicles: the crash bookkeeping is O(1) per contact (it was a list: 57 s per
# frame); two steps finish well inside the 60 s limit
python3 -c "
import json, sys
v = [{'x': 100.0, 'y': 0.0, 'heading': 0.0, 'speed': 10.0, 'lane': ['0', '1', 0]} for _ in range(1000)]
json.dump({'name': 'crowd', 'dt': 1 / 15, 'n_steps': 2, 'lanes': 3, 'initial': v}, open(sys.argv[1], 'w'))" "$work/crowd.json"
timeout 60 "$SIM" replay "$work/crowd.json" > "$work/out" 2>&1 || fail "1,000 co-located vehicles: $(tail -1 "$work/out")"
grep -q "steps=2 vehicles=1000 crashed=1000" "$work/out" || fail "crowd replay: $(cat "$work/out")"

echo "cli_sim: all checks passed"
