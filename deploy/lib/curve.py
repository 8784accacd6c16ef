"""deploy/curve.sh's JSON and CSV work: the run directory and the prioritizer of a launch plan (foresight-learner --check-config), the kept checkpoints' points, one CSV row from an evaluation."""
import glob, json, os, sys


def run_dir(argv):
    """The launch plan's run directory."""
    print(json.loads(argv[1])["run_dir"])


def safety(argv):
    """on when the launch plan trains with a prioritizer, else off."""
    print("off" if json.loads(argv[1])["safety"] == "off" else "on")


def points(argv):
    """(env_steps, updates) of each kept checkpoint record in DIR, oldest first, one per line."""
    pts = []
    for f in glob.glob(os.path.join(argv[1], "vfn-*.json")):
        try:
            m = json.load(open(f))
        except ValueError:
            print("curve: skipped %s (not JSON)" % f, file=sys.stderr)
            continue
        r = m.get("metrics", m)
        pts.append((int(r.get("env_steps", 0)), int(m.get("updates", r.get("updates", 0)))))
    for s, u in sorted(set(pts)):
        print(s, u)


def row(argv):
    """One greedy_curve.csv line from a foresight-eval JSON: STEPS UPDATES EVAL.json KEY."""
    steps, updates, path, key = argv[1:]
    r = json.load(open(path))["rows"][0]
    c, d = r.get("crash_ci95", [r["crash_percent"]] * 2), r.get("dt_ci95", [r["dt_mean"]] * 2)
    print("%s,%s,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%d,%s" % (steps, updates, r["crash_percent"], c[0], c[1], r["dt_mean"], d[0], d[1],
          r["episodes"], key))


COMMANDS = {"run-dir": run_dir, "safety": safety, "points": points, "row": row}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        sys.exit("usage: curve.py {run-dir|safety|points|row} ARGS..." )
    sys.exit(COMMANDS[sys.argv[1]]([sys.argv[0]] + sys.argv[2:]))
