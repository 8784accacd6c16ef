"""deploy/learning-curves.sh's JSON and CSV work: each run's fleet config, whether a run is done, the curves' table and the last checkpoints' table."""
import csv, glob, json, os, statistics, sys


def config(argv):
    """RUN APPROACH SCENARIO SEED STEPS EVERY EPISODES: RUN/fleet.json from deploy/config/local.json."""
    run, ap, sc, seed, steps, every, episodes = argv[1:]
    c = json.load(open("deploy/config/local.json"))
    c["approach"], c["scenario"] = ap, sc
    if sc != "highway":
        c.pop("highway", None)
    c["learner"].update({"checkpoint_dir": run + "/checkpoints", "curve_every_env_steps": int(every), "checkpoint_every_s": 60})
    c["fleet"].update({"max_env_steps": int(steps), "duration_s": 7200, "seed": int(seed)})
    c["eval"] = {"episodes": int(episodes)}
    json.dump(c, open(run + "/fleet.json", "w"), indent=1)


def done(argv):
    """RUN STEPS: exit 0 when RUN trained to the budget and its last checkpoint is on the curve."""
    run, steps = argv[1], int(argv[2])
    try:
        trained = json.load(open(run + "/learner_stats.json"))["env_steps"]
        last = max(int(r["env_steps"]) for r in csv.DictReader(open(run + "/greedy_curve.csv")))
    except (OSError, ValueError, KeyError):
        sys.exit(1)
    sys.exit(0 if trained >= steps - 64 and last >= trained - 64 else 1)


def table(argv):
    """OUT STEPS SCENARIO...: each run's C and DT at 0 and at the end."""
    out, steps, scenarios = argv[1], int(argv[2]), argv[3:]
    print("\n| scenario | approach | seed | C at 0 (%) | C at the end (%) [95 % CI] | DT at 0 (m) | DT at the end (m) | AV steps at the end |")
    print("|---|---|---|---|---|---|---|---|")
    for sc in scenarios:
        for path in sorted(glob.glob(os.path.join(out, sc, "*", "greedy_curve.csv"))):
            rows = list(csv.DictReader(open(path)))
            first, last = rows[0], rows[-1]
            name = os.path.basename(os.path.dirname(path))
            ap, seed = name.rsplit("-s", 1)
            print("| %s | %s | %s | %.1f | %.1f [%.1f, %.1f] | %.0f | %.0f | %s |" % (sc, ap, seed, float(first["crash_percent"]),
                  float(last["crash_percent"]), float(last["crash_lo"]), float(last["crash_hi"]), float(first["dt_mean"]),
                  float(last["dt_mean"]), last["env_steps"]))


def final(argv):
    """OUT N APPROACHES SCENARIO...: the last checkpoints beside the references."""
    out, n, approaches, scenarios = argv[1], argv[2], argv[3].split(","), argv[4:]
    def row(path):
        r = json.load(open(path))["rows"][0]
        return r["crash_percent"], r["dt_mean"], r.get("crash_ci95", [r["crash_percent"]] * 2)
    print("\nThe last checkpoints and the references, %s held-out episodes each (seeds 2500000...), prioritizer on"
          " unless said\n" % n)
    print("| scenario | policy | seeds | C (%) mean [min, max] | DT (m) mean [min, max] |")
    print("|---|---|---|---|---|")
    for sc in scenarios:
        for name, f in (("always-IDLE, no prioritizer", "ref_idle_off.json"), ("always-IDLE + prioritizer", "ref_idle_on.json")):
            p = os.path.join(out, sc, f)
            if os.path.exists(p):
                c, d, ci = row(p)
                print("| %s | %s | - | %.1f [%.1f, %.1f] (95 %% CI) | %.1f |" % (sc, name, c, ci[0], ci[1], d))
        for ap in approaches:
            p = os.path.join(out, sc, "ref_untrained_%s.json" % ap)
            if os.path.exists(p):
                c, d, ci = row(p)
                print("| %s | untrained %s + prioritizer | - | %.1f [%.1f, %.1f] (95 %% CI) | %.1f |" % (sc, ap, c, ci[0], ci[1], d))
            rows = [row(f) for f in sorted(glob.glob(os.path.join(out, sc, ap + "-s*", "final_eval.json")))]
            if rows:
                cs, ds = [r[0] for r in rows], [r[1] for r in rows]
                print("| %s | trained %s + prioritizer | %d | %.1f [%.1f, %.1f] | %.1f [%.1f, %.1f] |" % (sc, ap, len(rows),
                      statistics.mean(cs), min(cs), max(cs), statistics.mean(ds), min(ds), max(ds)))


COMMANDS = {"config": config, "done": done, "table": table, "final": final}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        sys.exit("usage: learning_curves.py {config|done|table|final} ARGS..." )
    sys.exit(COMMANDS[sys.argv[1]]([sys.argv[0]] + sys.argv[2:]))
