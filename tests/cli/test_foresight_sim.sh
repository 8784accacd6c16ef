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
if "$SIM" replay "$work/bad.json" 2> "$work/err"; then fail "malformed fixture accepted"; fi
grep -q "initial\[0\]: missing 'y'" "$work/err" || fail "unclear fixture error: $(cat "$work/err")"
echo '{"dt": 0.1,' > "$work/trunc.json"
if "$SIM" replay "$work/trunc.json" 2> "$work/err"; then fail "truncated JSON accepted"; fi
grep -q "malformed JSON" "$work/err" || fail "unclear JSON error"
echo '{"highway": {"lanes": 99}}' > "$work/cfg.json"
if "$SIM" run --scenario highway --config "$work/cfg.json" 2> "$work/err"; then fail "bad config accepted"; fi
grep -q "highway.lanes" "$work/err" || fail "unclear config error: $(cat "$work/err")"
if "$SIM" run --scenario motorway 2> "$work/err"; then fail "unknown scenario accepted"; fi
grep -q "unknown scenario" "$work/err" || fail "unclear scenario error"
if "$SIM" run --scenario highway --seed x 2> "$work/err"; then fail "bad seed accepted"; fi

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
if "$SIM" observe --scenario highway --agent 9 --out "$work/obs" 2> "$work/err"; then fail "bad agent accepted"; fi
grep -q -- "--agent must be an integer in \[0, 5\]" "$work/err" || fail "unclear agent error: $(cat "$work/err")"
echo '{"observation": {"preset": "tiny"}}' > "$work/cfg2.json"
if "$SIM" observe --scenario highway --config "$work/cfg2.json" --out "$work/obs" 2> "$work/err"; then fail "bad preset accepted"; fi
grep -q "observation.preset" "$work/err" || fail "unclear preset error: $(cat "$work/err")"

echo "cli_sim: all checks passed"
