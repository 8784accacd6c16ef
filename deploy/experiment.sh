#!/usr/bin/env bash
# The paper's comparison in one command (docs/results.md): every cell approach x scenario x
# behaviour x training seed trains with the local fleet (deploy/run-fleet.sh --train-only) on the
# budget's settings (the same AV steps for every cell), its kept checkpoints give its greedy
# learning curve (deploy/curve.sh), it is evaluated greedily on held-out seeds shared by all cells
# (the budget's eval.seed onward, split over eval.workers processes), and is recorded in
# OUT/cells/ID/record.json with its config hash, code version, wall time, AV steps, episodes and
# updates. Each scenario's references are evaluated on the same seeds first (always-IDLE without and
# under each prioritizer, each approach's untrained network). Then foresight-report writes
# OUT/results.md.
#
# Usage: bash deploy/experiment.sh [--budget quick|standard|full|FILE.json] [--approaches a,b,...]
#          [--scenarios s,...] [--behaviours b,...] [--out runs/experiment] [--build build]
#          [--report OUT.md] [--no-report] [--hosts HOSTS.json]
#   --budget: deploy/config/experiment/NAME.json or a file (default quick)
#   --approaches/--scenarios/--behaviours: replace the budget's lists; the budget's merge sweep
#     (its "sweep" behaviours on its scenario) is added unless --behaviours is given
#   --report: where foresight-report writes (default OUT/results.md)
#   --hosts: train every cell with deploy/run-hosts.sh on that hosts file (its "config" replaced by
#     the cell's) instead of the local fleet; OUT must be on a file system the learner host shares
#     (the learner writes the cell's checkpoints there and the evaluation here reads them)
# Resumable: a finished cell (record.json, same hash) is skipped; a cell whose run was killed goes on
# from its newest checkpoint with what is left of its budget (the checkpoint's train_s and
# episodes); a cell whose config or evaluation settings changed (its hash) is redone from scratch,
# and only that cell. Ctrl-C stops the fleet (final checkpoint) and exits 130; run it again to go on.
# Exit: 0 done, 2 bad arguments or budget, 1 a cell's training or evaluation failed, 130 interrupted.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
ARGS=("$@")
BUDGET=quick OUT=runs/experiment BUILD=build APPROACHES="" SCENARIOS="" BEHAVIOURS="" REPORT="" NO_REPORT=0 HOSTS=
while [ $# -gt 0 ]; do
  case $1 in
    --budget|--approaches|--scenarios|--behaviours|--out|--build|--report|--hosts)
      [ $# -ge 2 ] || { echo "experiment: $1 needs a value" >&2; exit 2; }
      case $1 in
        --budget) BUDGET=$2 ;; --approaches) APPROACHES=$2 ;; --scenarios) SCENARIOS=$2 ;;
        --behaviours) BEHAVIOURS=$2 ;; --out) OUT=$2 ;; --build) BUILD=$2 ;; --report) REPORT=$2 ;;
        --hosts) HOSTS=$(realpath -m "$2") ;;
      esac
      shift 2 ;;
    --no-report) NO_REPORT=1; shift ;;
    -h|--help) sed -n 2,26p "$0"; exit 0 ;;
    *) echo "experiment: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case $BUDGET in
  */*|*.json) BUDGET_FILE=$BUDGET ;;
  *) BUDGET_FILE=deploy/config/experiment/$BUDGET.json ;;
esac
[ -f "$BUDGET_FILE" ] || { echo "experiment: no budget '$BUDGET' ($BUDGET_FILE; the budgets: $(ls deploy/config/experiment | grep -v paper | sed 's/\.json//' | tr '\n' ' '))" >&2; exit 2; }
for b in learner/foresight-learner actors/foresight-actor actors/foresight-eval actors/foresight-report; do
  [ -x "$BUILD/$b" ] || { echo "experiment: no $BUILD/$b (build first: cmake --build $BUILD)" >&2; exit 1; }
done
[ -n "$REPORT" ] || REPORT=$OUT/results.md
[ -z "$HOSTS" ] || [ -f "$HOSTS" ] || { echo "experiment: no hosts file '$HOSTS'" >&2; exit 2; }
PY="python3 deploy/lib/experiment.py"
mkdir -p "$OUT"
# One experiment per OUT (the lock is not inherited by the fleet or the evaluators; the short-lived
# children of a run killed a moment ago may hold it for a second: wait up to 10 s).
exec 9> "$OUT/.lock"
flock -w 10 9 || { echo "experiment: another experiment.sh is running on $OUT" >&2; exit 3; }
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
# one DDS domain for this run's fleets (each cell's fleet in turn): its /dev/shm files are the ones cleaned
[[ ${FORESIGHT_DOMAIN:-} =~ ^[0-9]+$ ]] || FORESIGHT_DOMAIN=$(( (RANDOM % 200) + 10 ))
export FORESIGHT_DOMAIN

# The fleet runs in a session of its own (its process group is OUT/fleet.pgid), so that it can be
# stopped as a whole. A fleet left by a killed experiment.sh is stopped here, first (it would
# train on while this run prepares).
stop_fleet() {  # stop_fleet PGID: INT to the group (the learner's final checkpoint), after 30 s KILL
  local g=$1 i
  kill -TERM "$g" 2>/dev/null || true
  kill -INT -- "-$g" 2>/dev/null || return 0
  kill -CONT -- "-$g" 2>/dev/null || true  # a stopped fleet (^Z, SIGSTOP) handles them too
  for i in $(seq 1 60); do
    kill -0 -- "-$g" 2>/dev/null || break
    sleep 0.5
  done
  kill -9 -- "-$g" 2>/dev/null || true
  bash deploy/clean-shm.sh --domain "${2:-$FORESIGHT_DOMAIN}" > /dev/null 2>&1 || true
}
# The file is only a hint: the group is stopped only if it is alive and is this experiment's fleet
# (deploy/lib/experiment.py own-fleet: a process of it names a file under OUT/cells/).
if [ -s "$OUT/fleet.pgid" ]; then
  old=$(head -n 1 "$OUT/fleet.pgid" | head -c 64)
  old_domain=$(sed -n 2p "$OUT/fleet.pgid" | head -c 8)  # the DDS domain it ran on (its /dev/shm files)
  [[ $old_domain =~ ^[0-9]+$ ]] && [ "$old_domain" -le 232 ] || old_domain=$FORESIGHT_DOMAIN
  if why=$($PY own-fleet "$old" "$OUT"); then
    echo "experiment: stopping the fleet a killed run left (process group $old)"
    stop_fleet "$old" "$old_domain"
  elif [ "$why" != "process group $old is gone" ]; then
    echo "experiment: $OUT/fleet.pgid: $why; left alone" >&2
  fi
  rm -f "$OUT/fleet.pgid"
fi

# the one approach table (names, scenarios, behaviours): the learner's
"$BUILD/learner/foresight-learner" --list-approaches > "$OUT/approaches.json.tmp" && mv "$OUT/approaches.json.tmp" "$OUT/approaches.json" ||
  { echo "experiment: $BUILD/learner/foresight-learner --list-approaches failed" >&2; exit 1; }
plan=$($PY plan "$BUDGET_FILE" "$OUT" "$APPROACHES" "$SCENARIOS" "$BEHAVIOURS" "$ROOT") || exit 2
settings=$($PY settings "$BUDGET_FILE" "$OUT") || exit 2
read -r EVAL_EPISODES EVAL_SEED WORKERS FALLBACK_S CURVE_EPISODES APPROACH_LIST <<< "$settings"
total=$(echo "$plan" | wc -l)
{ printf 'bash deploy/experiment.sh'; [ ${#ARGS[@]} -gt 0 ] && printf ' %q' "${ARGS[@]}"; echo; } > "$OUT/command.txt"
echo "experiment: budget $BUDGET_FILE, $total cells, out $OUT/ ($(echo "$plan" | grep -c ' done$' || true) already done)"

fleet=""
evaluators=()
interrupted=0
trap '[ -n "$fleet" ] && stop_fleet "$fleet"; for p in "${evaluators[@]}"; do kill -9 "$p" 2>/dev/null || true; done; rm -f "$OUT/fleet.pgid"' EXIT
# (TERM to run-fleet.sh: a background shell ignores INT; it stops its processes with INT itself)
trap 'interrupted=1; echo; echo "experiment: interrupted; stopping the current cell (run again to resume)"; [ -n "$fleet" ] && kill -TERM "$fleet" 2>/dev/null; for p in "${evaluators[@]}"; do kill -TERM "$p" 2>/dev/null || true; done' INT TERM

# evaluate DIR CONFIG TAG [foresight-eval options...]: the same held-out seeds for every cell, split
# over the workers (DIR/eval_wK.json), merged into DIR/eval.json; sets `summary`
evaluate() {
  local dir=$1 cfg=$2 tag=$3 eval_start w n i rc per
  shift 3
  eval_start=$(date +%s)
  per=$(( (EVAL_EPISODES + WORKERS - 1) / WORKERS ))
  local files=() pids=()
  for w in $(seq 0 $((WORKERS - 1))); do
    n=$(( EVAL_EPISODES - w * per < per ? EVAL_EPISODES - w * per : per ))
    [ "$n" -gt 0 ] || continue
    "$BUILD/actors/foresight-eval" --config "$cfg" --episodes "$n" --seed $((EVAL_SEED + w * per)) "$@" \
      --json "$dir/eval_w$w.json" > "$dir/eval_w$w.log" 2>&1 9>&- &
    pids+=("$!")
    evaluators+=("$!")
    files+=("$dir/eval_w$w.json")
  done
  for i in "${!pids[@]}"; do
    rc=0
    wait "${pids[$i]}" || rc=$?
    [ "$interrupted" = 1 ] && exit 130
    if [ "$rc" != 0 ]; then
      echo "experiment: $tag evaluation worker $i failed (exit $rc): $(tail -2 "$dir/eval_w$i.log" | tr '\n' ' ')" >&2
      exit 1
    fi
  done
  evaluators=()
  summary=$($PY merge-eval "$dir" "$(( $(date +%s) - eval_start ))" "${files[@]}")
}

# references SCENARIO BEHAVIOUR: on the cells' evaluation seeds, always-IDLE without a prioritizer
# (OUT/baselines/S__B), under each prioritizer the approaches use (OUT/references/S__B/idle_LOOKAHEAD)
# and each approach's untrained network under its prioritizer (untrained_APPROACH); skipped when done
references() {
  local scenario=$1 behaviour=$2 r a safety b=$OUT/baselines/${1}__$2
  r=$($PY ref-configs "$BUDGET_FILE" "$OUT" "$scenario" "$behaviour" "$ROOT" "$APPROACH_LIST") || exit 2
  if [ ! -f "$b/eval.json" ]; then
    mkdir -p "$b"
    evaluate "$b" "$r/${APPROACH_LIST%%,*}.json" "[baseline idle $scenario $behaviour]" --policy idle --safety off
    echo "[baseline idle $scenario $behaviour] $summary"
  fi
  for a in ${APPROACH_LIST//,/ }; do
    safety=$($PY safety-of "$("$BUILD/learner/foresight-learner" --config "$r/$a.json" --check-config)") || exit 2
    if [ "$safety" != off ] && [ ! -f "$r/idle_$safety/eval.json" ]; then
      mkdir -p "$r/idle_$safety"
      evaluate "$r/idle_$safety" "$r/$a.json" "[reference idle + $safety $scenario $behaviour]" --policy idle --safety on
      echo "[reference idle + $safety prioritizer $scenario $behaviour] $summary"
    fi
    if [ ! -f "$r/untrained_$a/eval.json" ]; then
      mkdir -p "$r/untrained_$a"
      evaluate "$r/untrained_$a" "$r/$a.json" "[reference untrained $a $scenario $behaviour]" --policy untrained \
        --safety "$([ "$safety" = off ] && echo off || echo on)"
      echo "[reference untrained $a ($safety) $scenario $behaviour] $summary"
    fi
  done
}

walls=()
done_n=0
start_all=$(date +%s)
# own_prioritizer DIR CID SCENARIO BEHAVIOUR TAG: for a cell whose prioritizer uses its own trained
# HPN (hpn-gp), always-IDLE under that prioritizer on the same seeds (foresight-eval
# --hpn-from-checkpoint: OUT/references/S__B/idle_own_CID), its "prioritizer alone": the block's
# idle_hpn-gp reference has an untrained HPN (the chain's persistence); skipped when done
own_prioritizer() {
  local d=$1 cid=$2 tag=$5 look
  local r=$OUT/references/${3}__${4}/idle_own_$cid
  [ -f "$r/eval.json" ] && return 0
  look=$($PY look-ahead-of "$d/eval.json") || exit 2  # as the cell was evaluated
  case $look in hpn-gp*) ;; *) return 0 ;; esac
  mkdir -p "$r"
  evaluate "$r" "$d/cell.json" "$tag idle under its trained prioritizer" --policy idle --safety on --hpn-from-checkpoint
  echo "$tag always-IDLE under its own trained prioritizer (hpn-gp with its HPN): $summary"
}

block=""
while read -r idx cid approach scenario behaviour hash state seed; do
  d=$OUT/cells/$cid
  tag="[cell $idx/$total $approach $scenario $behaviour$([ "$seed" = 0 ] || echo " seed $seed")]"
  if [ "$block" != "$scenario $behaviour" ]; then  # a new scenario: its references first
    block="$scenario $behaviour"
    references "$scenario" "$behaviour"
  fi
  if [ "$state" = done ]; then
    done_n=$((done_n + 1))
    echo "$tag done before (record.json, hash $hash): skipped"
    own_prioritizer "$d" "$cid" "$scenario" "$behaviour" "$tag"
    continue
  fi
  if [ "$state" = changed ]; then
    echo "$tag its config changed (hash now $hash): redone from scratch"
    rm -rf "$d"
  fi
  [ "$state" = partial ] && echo "$tag resuming from its newest checkpoint"
  cell_start=$(date +%s)
  # train until the budget is used up (a killed run left a checkpoint: go on from it)
  while :; do
    prep=$($PY prepare "$BUDGET_FILE" "$OUT" "$cid" "$ROOT") || exit 2
    [ "$prep" = trained ] && break
    echo "$tag training ${prep#train }"
    # an earlier run's logs stay beside the new ones
    run_n=$(find "$d" -maxdepth 1 -name "fleet.out*" | wc -l)
    if [ "$run_n" -gt 0 ]; then
      for f in "$d"/*.log "$d/fleet.out"; do [ -e "$f" ] && mv "$f" "$f.run$run_n"; done
    fi
    $PY segment "$d" start
    rc=0
    progress='^t=|^fleet: (actor|the learner)'
    if [ -n "$HOSTS" ]; then  # the cell on the hosts file's fleet: its config is the cell's run.json
      $PY hosts-for-cell "$HOSTS" "$d/run.json" "$d/hosts.json" || exit 2
      setsid bash deploy/run-hosts.sh "$d/hosts.json" --run-dir "$d" > "$d/fleet.out" 2>&1 9>&- &
      progress='.'
    else
      setsid bash deploy/run-fleet.sh "$d/run.json" "$BUILD" --train-only > "$d/fleet.out" 2>&1 9>&- &
    fi
    fleet=$!
    printf '%s\n%s\n' "$fleet" "$FORESIGHT_DOMAIN" > "$OUT/fleet.pgid"
    shown=0
    while kill -0 "$fleet" 2>/dev/null; do  # the fleet's progress lines, as they come
      sleep 1
      n=$(wc -l < "$d/fleet.out")
      if [ "$n" -gt "$shown" ]; then
        sed -n "$((shown + 1)),${n}p" "$d/fleet.out" | grep -E "$progress" | awk -v t="$tag" '{ print t " " $0 }' || true
        shown=$n
      fi
    done
    wait "$fleet" || rc=$?
    fleet=""
    rm -f "$OUT/fleet.pgid"
    $PY segment "$d" end "$rc"
    if [ "$interrupted" = 1 ]; then exit 130; fi
    if [ "$rc" != 0 ]; then
      echo "experiment: $tag training failed (the fleet launcher's exit $rc): $(tail -3 "$d/fleet.out" | tr '\n' ' ')" >&2
      exit 1
    fi
  done
  [ -f "$d/trained.json" ] || $PY trained "$d"
  if [ "$CURVE_EPISODES" -gt 0 ]; then  # the greedy learning curve: every kept checkpoint on held-out seeds
    curve_start=$(date +%s)
    bash deploy/curve.sh "$d/cell.json" --run-dir "$d" --build "$BUILD" --episodes "$CURVE_EPISODES" \
      --seed $((EVAL_SEED + 1000000)) > "$d/curve.log" 2>&1 9>&- &
    evaluators+=("$!")
    rc=0
    wait "$!" || rc=$?
    evaluators=()
    [ "$interrupted" = 1 ] && exit 130
    if [ "$rc" != 0 ]; then
      echo "experiment: $tag greedy curve failed (exit $rc): $(tail -3 "$d/curve.log" | tr '\n' ' ')" >&2
      exit 1
    fi
    echo $(( $(date +%s) - curve_start )) > "$d/curve_wall_s"
    echo "$tag greedy curve: $(tail -n +2 "$d/greedy_curve.csv" | awk -F, '{ printf "%s%s steps C %.0f%% DT %.0f m", s, $1, $3, $6; s="; " }')"
  fi
  evaluate "$d" "$d/cell.json" "$tag"
  wall=$($PY record "$OUT" "$cid" "$ROOT")
  walls+=("$wall")
  done_n=$((done_n + 1))
  left_n=$((total - done_n))
  echo "$tag recorded: $summary; cell wall ${wall}s (this run $(( $(date +%s) - cell_start ))s)." \
       "cells done $done_n/$total, left $left_n, ETA $($PY eta "$left_n" "$FALLBACK_S" "${walls[@]}")"
  own_prioritizer "$d" "$cid" "$scenario" "$behaviour" "$tag"
done <<< "$plan"
echo "experiment: all $total cells recorded in $OUT/cells/ ($(( $(date +%s) - start_all ))s this run)"
trap - EXIT INT TERM
if [ "$NO_REPORT" = 0 ]; then
  "$BUILD/actors/foresight-report" "$OUT" --out "$REPORT"
fi
