#!/usr/bin/env bash
# foresight-monitor --http-port with real processes and a real browser (issue 26): a VFN+P learner
# and an actor with the safety prioritizer train on a random DDS domain while the monitor serves
# the page and prints --json; headless Chromium opens the page (page_check.py, over the DevTools
# protocol) and checks the process table against --json, the charts, the AV view (VelocityMap
# layers, M predicted frames beside the M that came, five Q-values) and keeps a screenshot
# (BUILD/Testing/artefacts/monitor_page.png). Then: nobody watching, the actor sends no views;
# unknown paths 404, bad queries 400, slow clients are cut; the page binds 127.0.0.1 by default;
# the evaluations in --eval-dir are listed under their checkpoint. Skipped (exit 77) without
# Chromium or curl.
# Usage: test_monitor_page.sh BUILD_DIR CONFIG.json
set -uo pipefail
BUILD=$(cd "$1" && pwd)
CONFIG=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")
HERE=$(cd "$(dirname "$0")" && pwd)
CHROMIUM=$(command -v chromium || command -v chromium-browser || true)
[ -n "$CHROMIUM" ] || { echo "SKIP: no Chromium (Debian package chromium)"; exit 77; }
command -v curl > /dev/null || { echo "SKIP: no curl"; exit 77; }
ARTEFACTS=$BUILD/Testing/artefacts
mkdir -p "$ARTEFACTS"
# shellcheck source=fleet_lib.sh
source "$HERE/fleet_lib.sh"
export FORESIGHT_LOG=warn
cd "$work"
# VFN+P with its prioritizer: the AV view has predicted frames, Q-values and masked actions. A
# paced actor (the test is about the page); a status a second, --json twice a second, so that
# every status the page shows is also printed.
python3 - "$CONFIG" << 'EOF'
import json, sys
c = json.load(open(sys.argv[1]))
c["approach"] = "vfn-p"
c["prediction"] = {"warmup_updates": 20}
c["actor"]["max_steps_per_s"] = 20
c["actor"]["status_period_s"] = 1.0
json.dump(c, open("fleet.json", "w"))
EOF
CONFIG=$work/fleet.json
port=$(free_port)
url=http://127.0.0.1:$port
mkdir evals

"$MON" --http-port "$port" --eval-dir evals --json --period 0.5 > monitor.jsonl 2> monitor.err &
mpid=$!; pids+=("$mpid")
"$LEARNER" --config "$CONFIG" --duration 120 > learner.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$ACTOR" --config "$CONFIG" --actor-id 2 --duration 120 > actor.log 2>&1 &
apid=$!; pids+=("$apid")

up() { curl -sf -o /dev/null "$url/"; }
check "the page answers on $url" wait_for 20 up
curl -s -D page.headers -o page.html "$url/"
check "GET / is the page (text/html)" grep -qi "^Content-Type: text/html" page.headers
check "... which loads scripts from the monitor only (no http(s):// source)" sh -c "! grep -Eq 'src=\"(https?:)?//' page.html"
curl -s -o chart.js -w '%{http_code}' "$url/chart.js" > chart.code
check "GET /chart.js serves Debian's Chart.js ($(wc -c < chart.js) bytes)" sh -c "[ \"\$(cat chart.code)\" = 200 ] && grep -q 'Chart.js v' chart.js"
# no views before anyone watches
sleep 3
curl -sf -o watch0.json "$url/api/watch"
check "nobody watching: the actor has sent no view ($(cat watch0.json))" \
  python3 -c 'import json,sys; sys.exit(json.load(open("watch0.json"))["views_received"] != 0)'

trained() { [ "$(curl -sf "$url/api/fleet" | python3 -c 'import json,sys; print(max([p["version"] for p in json.load(sys.stdin)["processes"] if p["role"] == "actor"] or [-1]))')" -ge 1 ]; }
check "the actor acts with the learner's weights" wait_for 90 trained
echo "== headless Chromium"
python3 "$HERE/page_check.py" "$CHROMIUM" "$url/" monitor.jsonl "$ARTEFACTS/monitor_page.png" 4 --timeout 60 > page_check.out 2>&1
rc=$?
sed 's/^/   /' page_check.out
check "page_check.py: every check of the page passed" test "$rc" = 0

# the browser closed: the requests' lease (3 s) ends, the actor stops sending
sleep 4
curl -sf -o watch1.json "$url/api/watch"
sleep 3
curl -sf -o watch2.json "$url/api/watch"
check "views were received while watched ($(python3 -c 'import json; print(json.load(open("watch1.json"))["views_received"])'), none rejected)" \
  python3 -c 'import json,sys; w=json.load(open("watch1.json")); sys.exit(not (w["views_received"] > 0 and w["views_rejected"] == 0))'
check "nobody watching again: no view in 3 s ($(python3 -c 'import json; print(json.load(open("watch1.json"))["views_received"], json.load(open("watch2.json"))["views_received"])'))" \
  python3 -c 'import json,sys; sys.exit(json.load(open("watch1.json"))["views_received"] != json.load(open("watch2.json"))["views_received"])'

# checkpoints and their evaluations: one checkpoint evaluated into --eval-dir shows under its version
ck=$(ls -1 checkpoints/vfn-*.json 2> /dev/null | grep -v latest | sort -t- -k2 -n | tail -1)
if [ -n "$ck" ]; then
  "$EVAL" --config "$CONFIG" --checkpoint-dir checkpoints --episodes 1 --json evals/eval_newest.json > eval.log 2>&1
  echo 'not json' > evals/broken.json
fi
listed() {
  curl -sf -o checkpoints.json "$url/api/checkpoints" && python3 -c '
import json, sys
c = json.load(open("checkpoints.json"))
ok = any(e["file"] == "eval_newest.json" and e["rows"] for k in c["checkpoints"] for e in k["evaluations"])
sys.exit(0 if ok and any(e["file"] == "broken.json" for e in c["eval_errors"]) else 1)'
}
check "an evaluation in --eval-dir is listed under its announced checkpoint; a broken file is named" wait_for 20 listed

# bad input
code() { curl -s -o /dev/null -w '%{http_code}' "$@"; }
check "an unknown path is 404" test "$(code "$url/nope")" = 404
check "/api/av without numbers is 400" test "$(code "$url/api/av?actor=x&slot=0")" = 400
check "/api/av with a slot beyond 255 is 400" test "$(code "$url/api/av?actor=2&slot=999")" = 400
check "a request body over 4 KiB is refused (413)" test "$(code -X POST --data-binary "@chart.js" "$url/api/fleet")" = 413
python3 -c '
import socket, sys, time
ss = [socket.create_connection(("127.0.0.1", int(sys.argv[1]))) for _ in range(6)]
for s in ss: s.sendall(b"GET /api/fleet HTTP/1.1\r\nHost: x\r\n")  # never finished
time.sleep(8)' "$port" &
slow=$!
sleep 0.5
check "with 6 slow clients holding connections, the page still answers" curl -sf --max-time 5 -o /dev/null "$url/api/fleet"
kill "$slow" 2> /dev/null
check "the monitor is alive" kill -0 "$mpid"
check "its --json lines are JSON" python3 -c 'import json; [json.loads(l) for l in open("monitor.jsonl")]'
port2=$(free_port)
"$MON" --http-port "$port2" --quiet --duration 10 > /dev/null 2>&1 &
m2=$!; pids+=("$m2")
check "without --http-address the page binds 127.0.0.1 only" binds_loopback_only "$port2"
check "--quiet without a port is a usage error (exit 2)" sh -c "'$MON' --quiet --duration 1 > /dev/null 2>&1; [ \$? = 2 ]"

kill -INT "$apid" "$lpid" 2> /dev/null
wait "$apid" 2> /dev/null
wait "$lpid" 2> /dev/null
check "the monitor stops cleanly on SIGTERM" stops_on_term "$mpid"
echo "passed $passed, failed $failed ($SECONDS s)"
[ "$failed" = 0 ]
