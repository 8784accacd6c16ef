"""deploy/run-fleet.sh's JSON work: the launch plan's values, the progress line from the monitor's JSON, the evaluations' summary table."""
import json, sys


def plan(argv):
    """The launch plan's actors, duration, run directory, approach, prioritizer, AV-step budget and learner threads."""
    c = json.loads(argv[1])
    print(c["actors"], c["duration_s"], c["run_dir"], c["approach"], c["safety"], c.get("max_env_steps", 0), c.get("threads", 0))


def progress(argv):
    """The monitor's JSON lines (stdin) as one progress line each."""
    for line in sys.stdin:
        try:
            snap = json.loads(line)
        except ValueError:
            continue
        ps = snap["processes"]
        l = [p for p in ps if p["role"] == "learner" and p["age_s"] < 5]
        a = [p for p in ps if p["role"] == "actor" and p["age_s"] < 5]
        if not l:
            print("t=%4.0fs  waiting for the learner (%d actor(s) up)" % (snap["time"], len(a)), flush=True)
            continue
        l = l[0]
        lag = [p["policy_lag"] for p in a if "policy_lag" in p]  # absent: no learner version known yet
        print("t=%4.0fs  actors %d: %6.0f env steps/s  learner: %5.1f updates/s  AV steps %d  replay %5d/%d  loss %.4f  eps %.2f  v%d  lag %s  C %.0f%%  DT %.0f m  masked/ep %.1f"
              % (snap["time"], len(a), sum(p["env_steps_per_s"] for p in a), l["updates_per_s"], l.get("env_steps", 0),
                 l["replay_size"], l["replay_capacity"], l["loss"], l["epsilon"], l["version"], max(lag) if lag else "-",
                 l["recent_crash_percent"], l["recent_dt"], l.get("recent_masked_per_episode", 0)), end="", flush=True)
        if l.get("samples_per_insert", 0) > 0:  # the rate limiter: the ratio it holds, and who waited how long
            print("  spi %.2f  waits: learner %.0fs actors %.0fs" % (l["samples_per_insert"], l.get("rate_wait_s", 0),
                  sum(p.get("rate_wait_s", 0) for p in a)), end="")
        if l.get("hpn_version", -1) >= 0:  # VFN+P: the HPN the learner trains, and the one each actor predicts with
            val = l.get("hpn_validation_loss", -1)
            print("  HPN v%d (val %s) actors %s" % (l["hpn_version"], "%.4f" % val if val >= 0 else "-",
                  "/".join("v%d" % p.get("hpn_version", -1) for p in sorted(a, key=lambda p: p["actor"]))), end="")
        print(flush=True)


def summary(argv):
    """RUN NAME...: the evaluations eval_NAME.json as one table."""
    run, names = argv[1], argv[2:]
    print("\nfleet: summary on the same seeds (C: episodes with any crash; AV C: with a crash involving an AV)")
    print("%-22s %-11s %-7s %6s %8s %9s %8s %8s %9s" % ("policy", "approach", "safety", "C (%)", "AV C (%)", "HV-only %", "DT (m)", "DT all", "masked/ep"))
    for n in names:
        j = json.load(open("%s/eval_%s.json" % (run, n)))
        for r in j["rows"]:
            print("%-22s %-11s %-7s %6.1f %8.1f %9.1f %8.1f %8.1f %9.2f" % (n, r["approach"], "on" if r["safety"] else "off",
                  r["crash_percent"], r["av_crash_percent"], r["hv_only_crash_percent"], r["dt_mean"], r["dt_all"], r["masked_per_episode"]))


COMMANDS = {"plan": plan, "progress": progress, "summary": summary}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        sys.exit("usage: run_fleet.py {plan|progress|summary} ARGS..." )
    sys.exit(COMMANDS[sys.argv[1]]([sys.argv[0]] + sys.argv[2:]))
