#!/usr/bin/env bash
# deploy/experiment.sh on a tiny budget (two approaches x one scenario, 14 s of training, 6
# evaluation episodes per cell), real fleets: it is killed (-9, the script alone: its fleet lives
# on) while the second cell trains, then run again. Checks: the finished cell is not rerun (its
# record and its one training run unchanged), the killed cell resumes from its checkpoint with what
# was left of its budget, the orphaned fleet is stopped, the report has every cell; a changed
# approach setting redoes only that approach's cell; bad budgets and arguments are refused before
# anything starts; a corrupt record makes foresight-report fail naming it, with no report written.
# Usage: test_experiment.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD=$(cd "$1" && pwd)
SRC=$(cd "$2" && pwd)
source "$SRC/tests/integration/fleet_lib.sh"
# FORESIGHT_LOG=info (fleet_lib.sh): the learner logs its resume
OUT=$work/exp
stop_leftovers() {  # whatever the experiment started under $work (its fleet runs in a session of its own)
  pkill -9 -f -- "$work/" 2>/dev/null
  sleep 0.5
}
trap 'stop_leftovers; cleanup' EXIT

budget() {  # budget FILE [EXTRA_JSON]: the tiny budget, with EXTRA merged in
  python3 - "$1" "${2:-{\}}" "$SRC/tests/data/fleet_test.json" <<'PY'
import json, sys
b = {"description": "test: two approaches x one scenario", "base": sys.argv[3],
     "approaches": ["conv3d-dqn", "vfn"], "scenarios": ["highway"], "behaviours": ["mixed"],
     "train": {"duration_s": 14, "actors": 1}, "eval": {"episodes": 6, "seed": 4000000, "workers": 2},
     "config": {"learner": {"checkpoint_every_s": 1}}}
b.update(json.loads(sys.argv[2]))
json.dump(b, open(sys.argv[1], "w"), indent=1)
PY
}
run_experiment() {  # run_experiment BUDGET LOG [ARGS...]
  local b=$1 log=$2
  shift 2
  (cd "$SRC" && bash deploy/experiment.sh --budget "$b" --out "$OUT" --build "$BUILD" "$@") > "$log" 2>&1
}
jtrue() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(0 if eval(sys.argv[2]) else 1)" "$1" "$2"; }
A=conv3d-dqn__highway__mixed
V=vfn__highway__mixed

# -- refusals: nothing started, nothing written
budget "$work/typo.json" '{"trian": {}}'
run_experiment "$work/typo.json" "$work/typo.log"
rc=$?
check "a misspelt budget key is exit 2 naming it" test "$rc" = 2 -a -n "$(grep "unknown key 'trian'" "$work/typo.log")"
check "... and nothing was started" test ! -e "$OUT/cells"
budget "$work/tiny.json"
run_experiment "$work/tiny.json" "$work/bad_approach.log" --approaches conv3d-dqn,vfm
rc=$?
check "an unknown approach is exit 2 naming it" test "$rc" = 2 -a -n "$(grep "unknown approach 'vfm'" "$work/bad_approach.log")"

# -- the first run, killed while the second cell trains (after its first checkpoint)
(cd "$SRC" && exec bash deploy/experiment.sh --budget "$work/tiny.json" --out "$OUT" --build "$BUILD") > "$work/run1.log" 2>&1 &
exp=$!
pids+=("$exp")
second_has_checkpoint() {  # a checkpoint of less than a third of the budget
  python3 - "$OUT/cells/$V/checkpoints" <<'PY'
import glob, json, sys
for p in glob.glob(sys.argv[1] + "/*.json"):
    try:
        if json.load(open(p))["metrics"]["train_s"] < 5:  # early: the orphan trains on until run 2 stops it
            sys.exit(0)
    except (OSError, ValueError, KeyError):
        pass
sys.exit(1)
PY
}
t0=$SECONDS
wait_for 600 test -f "$OUT/cells/$A/record.json"
check "the first cell was recorded ($((SECONDS - t0)) s)" test -f "$OUT/cells/$A/record.json"
wait_for 300 second_has_checkpoint
check "the second cell wrote a checkpoint while training ($((SECONDS - t0)) s)" second_has_checkpoint
kill -9 "$exp"
wait "$exp" 2>/dev/null
fleet_pgid=$(head -n 1 "$OUT/fleet.pgid" 2>/dev/null)
check "the killed run left its fleet running (its pgid recorded)" kill -0 -- "-$fleet_pgid"
record_a=$(sha256sum < "$OUT/cells/$A/record.json")
runs_a=$(grep -c start "$OUT/cells/$A/segments.jsonl")
check "the second cell has no record yet" test ! -e "$OUT/cells/$V/record.json"

# -- the second run: resumes
run_experiment "$work/tiny.json" "$work/run2.log"
rc=$?
cat "$work/run2.log"
check "the resumed run exits 0" test "$rc" = 0
check "it stopped the fleet the killed run left" grep -q "stopping the fleet a killed run left" "$work/run2.log"
check "no process of the old fleet is left" bash -c "! kill -0 -- -$fleet_pgid 2>/dev/null"
check "the finished cell was skipped" grep -q "cell 1/2 conv3d-dqn highway mixed\] done before" "$work/run2.log"
check "... its record is unchanged" test "$(sha256sum < "$OUT/cells/$A/record.json")" = "$record_a"
check "... and it trained once" test "$(grep -c start "$OUT/cells/$A/segments.jsonl")" = "$runs_a" -a "$runs_a" = 1
check "the killed cell resumed from its checkpoint" grep -q "cell 2/2 vfn highway mixed\] resuming from its newest checkpoint" "$work/run2.log"
check "... its new learner resumed the checkpoint" grep -q "resumed from checkpoint" "$OUT/cells/$V/learner.log"
runs_v=$(json "$OUT/cells/$V/record.json" 'd["train"]["runs"]')
killed_v=$(json "$OUT/cells/$V/record.json" 'd["train"]["killed_runs"]')
check "... in two training runs, one of them killed (runs $runs_v, killed $killed_v)" test "$runs_v" -ge 2 -a "$killed_v" -ge 1
train_v=$(json "$OUT/cells/$V/record.json" 'd["train"]["train_s"]')
check "... with the budget's training time in all (train_s $train_v, budget 14)" \
  python3 -c "import sys; sys.exit(not 13.9 <= float('$train_v') <= 17)"
for c in $A $V; do
  check "$c: 6 evaluation episodes on seeds 4000000-4000005" \
    test "$(json "$OUT/cells/$c/eval.json" '",".join(str(e["seed"]) for e in d["episodes"])')" = "4000000,4000001,4000002,4000003,4000004,4000005"
  check "$c: the record has hash, code version, wall time, episodes and updates" \
    jtrue "$OUT/cells/$c/record.json" 'd["cell_hash"] and d["code_version"] and d["wall_s"] > 0 and d["train"]["episodes"] > 0 and d["train"]["updates"] > 0'
done
check "the report was written" test -s "$OUT/results.md"
for c in $A $V; do
  check "the report has $c" grep -q "\`$c\`" "$OUT/results.md"
done
check "the report has Table III with the paper's figures" grep -q "^| \*paper\* | \*1.31\* |" "$OUT/results.md"
check "always-IDLE was evaluated on the same seeds as the reference" \
  test "$(json "$OUT/baselines/highway__mixed/eval.json" '",".join(str(e["seed"]) for e in d["episodes"])')" = "4000000,4000001,4000002,4000003,4000004,4000005"
check "the report has its row" grep -q "^| always-IDLE, no prioritizer (reference) |" "$OUT/results.md"
check "the report's learning curves are a PNG" bash -c "file '$OUT/img/results_learning_curves.png' | grep -q PNG"

# -- a changed setting of one approach redoes only its cell; a fleet.pgid that names a process group
#    not of this experiment (a decoy in a session of its own) is left alone
setsid sleep 300 &
decoy=$!
pids+=("$decoy")
echo "$decoy" > "$OUT/fleet.pgid"
check "own-fleet refuses process group 1" bash -c "! (cd '$SRC' && python3 deploy/lib/experiment.py own-fleet 1 '$OUT' > /dev/null)"
budget "$work/tiny2.json" '{"approach_config": {"vfn": {"learner": {"prefill": 80}}}}'
run_experiment "$work/tiny2.json" "$work/run3.log" --no-report
rc=$?
check "a fleet.pgid naming another process group: that group lives on" kill -0 "$decoy"
check "... and the experiment said why it left it alone" grep -q "fleet.pgid: process group $decoy .*names no file under.*left alone" "$work/run3.log"
kill "$decoy" 2> /dev/null
check "after a change to vfn's settings: exit 0" test "$rc" = 0
check "... conv3d-dqn's cell skipped" grep -q "cell 1/2 conv3d-dqn highway mixed\] done before" "$work/run3.log"
check "... vfn's cell redone" grep -q "cell 2/2 vfn highway mixed\] its config changed" "$work/run3.log"
check "... conv3d-dqn's record unchanged" test "$(sha256sum < "$OUT/cells/$A/record.json")" = "$record_a"
check "... vfn's redone cell trained once" test "$(json "$OUT/cells/$V/record.json" 'd["train"]["runs"]')" = 1

# -- records that lie: each is exit 1 naming the file and the field, no report, no traceback
cp "$OUT/cells/$V/record.json" "$work/record_v.json"
lying() {  # lying NAME FIELD PYTHON-EXPRESSION-ON-r
  python3 -c "import json,sys; r=json.load(open(sys.argv[1])); $3; json.dump(r, open(sys.argv[2], 'w'))" \
    "$work/record_v.json" "$OUT/cells/$V/record.json"
  "$BUILD/actors/foresight-report" "$OUT" --out "$work/lying.md" > "$work/lying.log" 2>&1
  local rc=$?
  check "a record with $1: exit $rc, names $V/record.json and '$2', no report" \
    sh -c "test $rc = 1 && grep -q '$V/record.json: field .$2.' '$work/lying.log' && test ! -e '$work/lying.md' && ! grep -q 'type_error\|Traceback' '$work/lying.log'"
}
lying "episodes_file pointing at another cell" episodes_file "r['episodes_file'] = '../$A/eval.json'"
lying "a cell id of another cell" cell "r['cell'] = '$A'"
lying "0 evaluation episodes" eval.n "r['eval']['n'] = 0"
lying "-1 evaluation episodes" eval.n "r['eval']['n'] = -1"
lying "no train_s" train.train_s "del r['train']['train_s']"
lying "a train_s that is a string" train.train_s "r['train']['train_s'] = 'long'"
cp "$work/record_v.json" "$OUT/cells/$V/record.json"
# the record's one schema (deploy/config/experiment/record.schema.json), which the writer checks too
check "every record the run wrote fits the record schema" \
  python3 "$SRC/deploy/lib/experiment.py" check-records "$SRC" "$OUT"/cells/*/record.json
python3 -c "import json,sys; r=json.load(open(sys.argv[1])); del r['train']['updates']; json.dump(r, open(sys.argv[2], 'w'))" \
  "$work/record_v.json" "$work/unfit.json"
check "a record without train.updates does not fit it, and the field is named" \
  sh -c "! python3 '$SRC/deploy/lib/experiment.py' check-records '$SRC' '$work/unfit.json' > '$work/unfit.out' && grep -q 'train.updates is missing' '$work/unfit.out'"

# -- a corrupt record: the report names it and writes nothing
echo '{"cell": ' > "$OUT/cells/$V/record.json"
"$BUILD/actors/foresight-report" "$OUT" --out "$work/broken.md" > "$work/report.log" 2>&1
rc=$?
check "a corrupt record makes the report exit 1 naming it" test "$rc" = 1 -a -n "$(grep "$V/record.json" "$work/report.log")"
check "... and no report is written" test ! -e "$work/broken.md"

# -- issue 25: a budget in AV steps with training seeds, greedy curves and the references (with the
#    rate limiter, as the budgets have it: 2 samples per AV step)
budget "$work/steps.json" '{"approaches": ["vfn"], "train": {"max_env_steps": 400, "actors": 1, "seeds": {"vfn": [0, 1]},
  "curve_every_env_steps": 200, "curve_episodes": 2}, "config": {"learner": {"checkpoint_every_s": 1, "samples_per_insert": 2}}}'
run_experiment "$work/steps.json" "$work/steps.log" --out "$work/exp_steps" --no-report
rc=$?
S=$work/exp_steps
check "a steps budget with two seeds: exit 0 ($rc)" test "$rc" = 0
[ "$rc" = 0 ] || tail -20 "$work/steps.log"
for c in vfn__highway__mixed vfn__highway__mixed__seed1; do
  # (the rate limiter's slack: the actors step all their AVs at once)
  check "$c: trained to the budget of 400 AV steps ($(json "$S/cells/$c/record.json" 'd["train"]["env_steps"]'))" \
    jtrue "$S/cells/$c/record.json" '398 <= d["train"]["env_steps"] <= 401 and d["fleet"]["max_env_steps"] == 400'
  points=$(tail -n +2 "$S/cells/$c/greedy_curve.csv" | cut -d, -f1 | tr '\n' ' ')
  # (a point is kept at the first batch received at or past 200 AV steps; the final checkpoint at the
  # budget may add a point beside the one kept there: more updates)
  check "$c: its greedy curve at 0, ~200 and the end ($points)" \
    python3 -c "import sys; p = [int(x) for x in '$points'.split()]; sys.exit(not (p[0] == 0 and 200 <= p[1] < 300 and p[-1] >= 398 and len(p) <= 4))"
done
check "the seeds are the cells' fleet.seed (0, 1)" test "$(json "$S/cells/vfn__highway__mixed/cell.json" 'd["fleet"]["seed"]')$(json "$S/cells/vfn__highway__mixed__seed1/record.json" 'd["seed"]')" = 01
check "the seed-1 cell's tag names its seed" grep -q "cell 2/2 vfn highway mixed seed 1\] recorded" "$work/steps.log"
for r in baselines/highway__mixed references/highway__mixed/idle_gp-indirect references/highway__mixed/untrained_vfn; do
  check "the reference $r on the cells' seeds" \
    test "$(json "$S/$r/eval.json" '",".join(str(e["seed"]) for e in d["episodes"])')" = "4000000,4000001,4000002,4000003,4000004,4000005"
done
run_experiment "$work/steps.json" "$work/steps2.log" --out "$work/exp_steps" --no-report
check "run again: both cells done before" test "$(grep -c "done before" "$work/steps2.log")" = 2
"$BUILD/actors/foresight-report" "$S" --out "$S/results.md" > "$work/steps_report.log" 2>&1
check "the report of the seeds: exit 0" test "$?" = 0
check "... the VFN's row has its 2 seeds and the budget's AV steps" grep -qE '^\| \*\*VFN\*\* \| 2 \| (399|400|401) \|' "$S/results.md"
check "... beside the references" grep -q '^| always-IDLE + prioritizer (gp-indirect) |' "$S/results.md"
check "... whether it beats its prioritizer alone, computed" grep -qE '^\| \*\*VFN\*\* .*\| (\*\*yes\*\*|no: [CD]T?)' "$S/results.md"
check "... the greedy curves' figure" bash -c "file '$S/img/results_greedy_highway_mixed.png' | grep -q PNG"
check "... and the computed verdicts" grep -q "^\*\*Against the prioritizer alone\*\*" "$S/results.md"
check "... and how the curves end, counted" grep -qE "^The budget (\*\*is\*\* |is \*\*not\*\* )long enough for the curves by this test: [0-9]+ of [0-9]+ still change" "$S/results.md"

# -- a VFN+P cell: always-IDLE under its own trained prioritizer (its checkpoint's HPN), which the
#    report judges it against instead of the block's untrained-HPN idle_hpn-gp
budget "$work/own.json" '{"approaches": ["vfn-p"], "train": {"max_env_steps": 200, "actors": 1},
  "config": {"learner": {"checkpoint_every_s": 1, "samples_per_insert": 2}}}'
run_experiment "$work/own.json" "$work/own.log" --out "$work/exp_own"
rc=$?
O=$work/exp_own
P=$O/references/highway__mixed/idle_own_vfn-p__highway__mixed
check "a VFN+P cell: exit 0 ($rc)" test "$rc" = 0
[ "$rc" = 0 ] || tail -20 "$work/own.log"
check "... always-IDLE under its own trained prioritizer, on the cells' seeds" \
  test "$(json "$P/eval.json" '",".join(str(e["seed"]) for e in d["episodes"])')" = "4000000,4000001,4000002,4000003,4000004,4000005"
check "... with its checkpoint's HPN and hpn-gp" jtrue "$P/eval_w0.json" 'd["hpn_from_checkpoint"] and d["safety_config"]["look_ahead"] == "hpn-gp"'
check "... the report shows it and judges VFN+P against it" \
  bash -c "grep -q \"^| always-IDLE + VFN+P's trained prioritizer (hpn-gp, each seed's HPN; its prioritizer alone) |\" '$O/results.md' &&
           grep -qE '^\| \*\*VFN\+P\*\* .*\| (\*\*yes\*\*|no: [CD]T?)' '$O/results.md'"
run_experiment "$work/own.json" "$work/own2.log" --out "$work/exp_own" --no-report
check "run again: the reference is not evaluated again" test "$(grep -c "always-IDLE under its own trained prioritizer" "$work/own2.log")" = 0

no_leftovers() { ! pgrep -f -- "[f]oresight-.*$work/|[e]xperiment.sh.*$work/" > /dev/null; }

# -- a cell handed to the multi-host launcher (--hosts): two network namespaces, the learner on one
#    and the actor on the other (root only: skipped otherwise)
if [ "$(id -u)" = 0 ] && command -v ip > /dev/null && command -v unshare > /dev/null; then
  source "$SRC/tests/integration/netns_lib.sh"
  netns_init
  netns_add_host lh 10.77.0.1
  netns_add_host a1 10.77.0.2
  cat > "$work/hosts.json" << EOF
{"transport": "netns", "netns_prefix": "$NETNS_PREFIX", "root": "$SRC", "build": "$BUILD", "config": "unused.json",
 "domain": $FORESIGHT_DOMAIN, "discovery": "peers",
 "hosts": [{"name": "lh", "address": "10.77.0.1", "learner": true, "shm": "$work/netns-shm/lh"},
           {"name": "a1", "address": "10.77.0.2", "actors": 1, "shm": "$work/netns-shm/a1"}]}
EOF
  (cd "$SRC" && bash deploy/experiment.sh --budget "$work/tiny.json" --approaches conv3d-dqn --out "$work/exp_hosts" \
     --build "$BUILD" --hosts "$work/hosts.json" --no-report) > "$work/hosts_run.log" 2>&1
  rc=$?
  H=$work/exp_hosts/cells/$A
  check "--hosts: the cell trained on the hosts' fleet and was recorded (exit $rc)" test "$rc" = 0 -a -f "$H/record.json"
  check "--hosts: its learner ran on host lh, its actor on host a1" \
    test -n "$(grep -l "checkpoint v" "$H"/hosts/lh/*.log 2>/dev/null)" -a -n "$(ls "$H"/hosts/a1/actor* 2>/dev/null)"
  check "--hosts: the cell's hosts file has the cell's config" jtrue "$H/hosts.json" 'd["config"].endswith("/run.json")'
  [ "$rc" = 0 ] || tail -20 "$work/hosts_run.log"
else
  echo "SKIP: --hosts (network namespaces need root)"
fi
check "no process of the experiment is left" no_leftovers
echo "passed $passed, failed $failed"
[ "$failed" = 0 ]
