#!/usr/bin/env bash
# Trains each approach preset for a few minutes from the same base config and evaluates every one
# on the same seeds (docs/approaches.md "Measured"). For each NAME it writes the config with
# "approach": NAME (for NAME=vfn-norebalance: vfn with learner.rebalance.crash_share 0; for
# conv3d-a2c: without the base's learner.publish_every and phase_updates, so that the preset's
# hold), runs deploy/run-fleet.sh on it (runs/approaches/NAME/), and then prints one table of the
# trained agents, with and without their prioritizer, beside always-IDLE.
# Usage: bash deploy/compare-approaches.sh [--duration S] [--episodes E] [--base CONFIG] [NAME ...]
# Default: 240 s each, 50 episodes, deploy/config/local.json, conv3d-dqn safe-dqn vfn vfn-p. Names:
# conv2d-dqn conv3d-a2c conv3d-dqn safe-dqn vfn vfn-p vfn-norebalance. For conv3d-a2c the table also
# gives the learner's A2C counters (samples used, stale dropped).
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=240 EPISODES=50 BASE=deploy/config/local.json BIN=build
names=()
while [ $# -gt 0 ]; do
  case $1 in
    --duration) DURATION=$2; shift 2 ;;
    --episodes) EPISODES=$2; shift 2 ;;
    --base) BASE=$2; shift 2 ;;
    -h|--help) sed -n 2,11p "$0"; exit 0 ;;
    -*) echo "compare-approaches: unknown option $1" >&2; exit 2 ;;
    *) names+=("$1"); shift ;;
  esac
done
[ ${#names[@]} -gt 0 ] || names=(conv3d-dqn safe-dqn vfn vfn-p)
for n in "${names[@]}"; do
  case $n in conv2d-dqn|conv3d-a2c|conv3d-dqn|safe-dqn|vfn|vfn-p|vfn-norebalance) ;; *) echo "compare-approaches: unknown approach '$n'" >&2; exit 2 ;; esac
done
mkdir -p runs/approaches
for n in "${names[@]}"; do
  cfg=runs/approaches/$n.json
  python3 - "$BASE" "$n" "$DURATION" "$EPISODES" "$cfg" <<'PY'
import json, sys
base, name, duration, episodes, out = sys.argv[1:]
c = json.load(open(base))
c["approach"] = "vfn" if name == "vfn-norebalance" else name
if name == "vfn-norebalance":
    c["learner"].setdefault("rebalance", {})["crash_share"] = 0.0
if name == "conv3d-a2c":
    # the base's DQN cadence would override the preset's (publish after every update, a phase
    # per update: on-policy data must come from the newest weights, docs/approaches.md)
    for k in ("publish_every", "phase_updates"):
        c["learner"].pop(k, None)
c["learner"]["checkpoint_dir"] = "runs/approaches/%s/checkpoints" % name
c.setdefault("fleet", {})["duration_s"] = float(duration)
c.setdefault("eval", {})["episodes"] = int(episodes)
json.dump(c, open(out, "w"), indent=1)
PY
  rm -rf "runs/approaches/$n/checkpoints" "runs/approaches/$n/episodes.csv"  # a fresh learning curve
  echo "== $n: training ${DURATION}s"
  bash deploy/run-fleet.sh "$cfg" "$BIN" | tee "runs/approaches/$n.log" | grep -E "^fleet|^t=" | tail -4
done
python3 - "${names[@]}" <<'PY'
import json, sys
print("\napproach            policy                 safety  C (%)  AV C (%)  DT (m)  masked/ep   updates")
a2c = []
for n in sys.argv[1:]:
    d = "runs/approaches/%s" % n
    for f in ["eval_checkpoint", "eval_checkpoint_safety_off", "eval_untrained", "eval_idle_safety_off", "eval_idle_safety_on"]:
        try:
            j = json.load(open("%s/%s.json" % (d, f)))
        except OSError:
            continue
        r = j["rows"][0]
        upd = j.get("checkpoint", {}).get("updates", "") if f.startswith("eval_checkpoint") else ""
        print("%-19s %-22s %-6s %6.1f %8.1f %7.1f %10.2f %9s" % (n, f[5:], "on" if r["safety"] else "off", r["crash_percent"],
              r["av_crash_percent"], r["dt_mean"], r["masked_per_episode"], upd))
    try:
        st = json.load(open("%s/learner_stats.json" % d))
    except OSError:
        continue
    if "a2c_used" in st:
        a2c.append("%s: A2C samples used %d (%d updates), stale dropped %d, incomplete %d, overflow %d, received %d steps"
                   % (n, st["a2c_used"], st["updates"], st["a2c_stale_dropped"], st["a2c_incomplete_dropped"],
                      st["a2c_overflow_dropped"], st["steps"]))
for line in a2c:
    print(line)
PY
