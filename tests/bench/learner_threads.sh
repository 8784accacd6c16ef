#!/usr/bin/env bash
# Learner updates per second with 1 and 2 intra-op threads while the fleet's actors run: a local
# fleet (deploy/run-fleet.sh --train-only) of APPROACH on the highway, rate-limited
# (samples_per_insert SPI, default 32: high enough that the learner, not the actors, is the
# bottleneck; the learner's own wait for data is printed to show it) to a budget of STEPS AV
# steps, repeated REPS times per thread count in alternation; prints each run and the medians side
# by side with their ratio. Usage: bash tests/bench/learner_threads.sh [BUILD] [APPROACH] [STEPS] [REPS] [SPI]
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${1:-build} APPROACH=${2:-vfn} STEPS=${3:-6000} REPS=${4:-2} SPI=${5:-32}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
results=()
for rep in $(seq 1 "$REPS"); do
  for threads in 1 2; do
    run=$work/t$threads-$rep
    python3 - "$run" "$APPROACH" "$STEPS" "$SPI" <<'PY'
import json, sys
run, approach, steps, spi = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
c = json.load(open("deploy/config/local.json"))
c["approach"] = approach
if approach != "vfn-p":
    c.pop("prediction", None)
c["learner"].update({"checkpoint_dir": run + "/checkpoints", "curve_every_env_steps": 0, "checkpoint_every_s": 1e6,
                     "samples_per_insert": spi})
c["fleet"].update({"max_env_steps": steps, "duration_s": 3600})
json.dump(c, open(run + ".json", "w"))
PY
    FORESIGHT_LEARNER_THREADS=$threads bash deploy/run-fleet.sh "$run.json" "$BUILD" --train-only > "$run.log" 2>&1 ||
      { tail -5 "$run.log" >&2; exit 1; }
    line=$(python3 - "$run/learner_stats.json" "$threads" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print("%s %d %.1f %.3f %.1f" % (sys.argv[2], s["updates"], s["train_s"], s["updates"] / s["train_s"], s.get("rate_wait_s", -1)))
PY
)
    echo "threads $threads, run $rep: $line (updates, seconds, updates/s, learner's wait for data s)"
    results+=("$line")
  done
done
printf '%s\n' "${results[@]}" | python3 -c '
import statistics, sys
by = {}
for l in sys.stdin:
    t, u, s, r, w = l.split()
    by.setdefault(t, []).append(float(r))
m1, m2 = statistics.median(by["1"]), statistics.median(by["2"])
print("median updates/s: 1 thread %.2f, 2 threads %.2f; 2 / 1 = %.2f" % (m1, m2, m2 / m1))
'
