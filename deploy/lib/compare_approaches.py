"""deploy/compare-approaches.sh's JSON work: each approach's fleet config and the summary table."""
import json, sys


def config(argv):
    """BASE NAME DURATION EPISODES OUT: the approach's fleet config."""
    base, name, duration, episodes, out = argv[1:]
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


def summary(argv):
    """NAME...: each approach's evaluations and the A2C counters."""
    print("\napproach            policy                 safety  C (%)  AV C (%)  DT (m)  masked/ep   updates")
    a2c = []
    for n in argv[1:]:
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


COMMANDS = {"config": config, "summary": summary}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        sys.exit("usage: compare_approaches.py {config|summary} ARGS..." )
    sys.exit(COMMANDS[sys.argv[1]]([sys.argv[0]] + sys.argv[2:]))
