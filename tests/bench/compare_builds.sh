#!/usr/bin/env bash
# Two builds side by side in one run: the simulator, the environment step, the VFN and VFN+P policy
# steps and the learner's update and replay sampling, interleaved (before, after) for ROUNDS
# rounds, each benchmark 5 repetitions on one pinned core; prints the medians and their ratio.
# Usage: bash tests/bench/compare_builds.sh BEFORE_BUILD_DIR AFTER_BUILD_DIR [ROUNDS=3] [CORE=1]
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 BEFORE_BUILD_DIR AFTER_BUILD_DIR [ROUNDS] [CORE]" >&2; exit 2; }
for d in "$1" "$2"; do [ -d "$d" ] || { echo "compare_builds: no build folder $d" >&2; exit 2; }; done
BEFORE=$(cd "$1" && pwd)
AFTER=$(cd "$2" && pwd)
ROUNDS=${3:-3} CORE=${4:-1}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 FORESIGHT_LOG=error
bench() {  # bench OUT_NAME BINARY FILTER
  [ -x "$2" ] || { echo "compare_builds: no $2 (build the benchmarks: FORESIGHT_BUILD_BENCHMARKS=ON)" >&2; exit 1; }
  taskset -c "$CORE" "$2" --benchmark_filter="$3" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
    --benchmark_format=json > "$out/$1.json" 2> /dev/null
}
for r in $(seq "$ROUNDS"); do
  for side in before after; do
    if [ "$side" = before ]; then b=$BEFORE; else b=$AFTER; fi
    echo "round $r/$ROUNDS: $side" >&2
    bench "sim_${side}_$r" "$b/tests/foresight_bench_sim" 'BM_DenseScene|BM_Scenario/0|BM_EnvStep/0/0|BM_EnvStep/1/0|BM_EnvStep/4/0'
    bench "vfnp_${side}_$r" "$b/tests/foresight_bench_vfnp" 'BM_PolicyStep/0|BM_PolicyStep/3'
    bench "learner_${side}_$r" "$b/tests/learner/foresight_bench_learner" 'BM_DqnUpdate/0/|BM_ReplaySample/0/0/'
  done
done
python3 - "$out" "$BEFORE" "$AFTER" <<'PY'
import collections, glob, json, os, re, statistics, sys
rows, unit = collections.OrderedDict(), {}
for f in sorted(glob.glob(os.path.join(sys.argv[1], "*.json"))):
    side = re.search(r"_(before|after)_\d+\.json$", f).group(1)
    for b in json.load(open(f))["benchmarks"]:
        if b.get("aggregate_name") == "median":
            rows.setdefault(b["run_name"], {"before": [], "after": []})[side].append(b["real_time"])
            unit[b["run_name"]] = b["time_unit"]
print(f"before: {sys.argv[2]}\nafter:  {sys.argv[3]}\n")
print("| benchmark | before | after | after / before |\n|---|---|---|---|")
for name, r in rows.items():
    b, a = statistics.median(r["before"]), statistics.median(r["after"])
    print(f"| `{name}` | {b:.4g} {unit[name]} | {a:.4g} {unit[name]} | {a / b:.3f} |")
PY
