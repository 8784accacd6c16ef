#!/usr/bin/env python3
"""The bookkeeping of deploy/experiment.sh: which cells a budget has, each cell's fleet config and
hash, what a cell has done so far (from its directory), the merged evaluation and the cell record.

A cell is one approach x scenario x behaviour x training seed (fleet.seed; the ID names the seed
when it is not 0). Its directory OUT/cells/ID holds:
  cell.json       the fleet config the cell trains with (the budget's fleet.max_env_steps or
                  fleet.duration_s)
  cell_hash       the hash of cell.json and of the evaluation settings: the cell's identity
  run.json        the config of the current training run (duration_s: what is left of the budget)
  checkpoints/    the learner's; a killed run resumes from the newest (train_s, episodes add up)
  segments.jsonl  one line per training run: start, end (null: killed), the learner's exit
  trained.json    written when training is done
  curve/, greedy_curve.csv  the checkpoints kept every train.curve_every_env_steps AV steps and
                  their greedy evaluations (deploy/curve.sh)
  eval_w*.json    the evaluation workers' foresight-eval --json; eval.json merged
  record.json     written last: the cell is finished
OUT/references/SCENARIO__BEHAVIOUR/ holds the references on the same evaluation seeds: always-IDLE
under each prioritizer of the approaches (idle_LOOKAHEAD) and each approach's untrained network
under its prioritizer (untrained_APPROACH); OUT/baselines/SCENARIO__BEHAVIOUR is always-IDLE
without a prioritizer.
Subcommands print what the shell needs on stdout; errors are one line on stderr and exit 2.
"""
import copy
import glob
import hashlib
import json
import math
import os
import subprocess
import sys
import time

# The approaches, scenarios and behaviours come from the one table the learner prints
# (foresight-learner --list-approaches; experiment.sh writes it to OUT/approaches.json first).
APPROACHES, SCENARIOS, BEHAVIOURS = [], [], []
SINGULAR = {"approaches": "approach", "scenarios": "scenario", "behaviours": "behaviour"}
BUDGET_KEYS = {"description", "base", "approaches", "scenarios", "behaviours", "sweep", "train", "eval", "config",
               "approach_config", "scenario_config", "measured_cell_s"}
TRAIN_KEYS = {"duration_s", "max_episodes", "max_env_steps", "actors", "seeds", "curve_every_env_steps", "curve_episodes"}
EVAL_KEYS = {"episodes", "seed", "workers"}


def fail(msg):
    print("experiment: " + msg, file=sys.stderr)
    sys.exit(2)


def use_table(out):
    """Reads OUT/approaches.json (foresight-learner --list-approaches) into the lists above."""
    path = os.path.join(out, "approaches.json")
    t = load_json(path, "approach table (foresight-learner --list-approaches)")
    try:
        APPROACHES[:] = [a["name"] for a in t["approaches"]]
        SCENARIOS[:] = list(t["scenarios"])
        BEHAVIOURS[:] = list(t["behaviours"])
    except (KeyError, TypeError) as e:
        fail("%s is not foresight-learner --list-approaches' table (%s)" % (path, e))
    return t


def load_json(path, what):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        fail("cannot read %s %s: %s" % (what, path, e.strerror))
    except ValueError as e:
        fail("%s %s is not valid JSON: %s" % (what, path, e))


def write_atomic(path, obj):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1, sort_keys=True)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def merge_patch(target, patch):
    """RFC 7386: objects merge key by key, null deletes, anything else replaces."""
    if not isinstance(patch, dict):
        return copy.deepcopy(patch)
    out = copy.deepcopy(target) if isinstance(target, dict) else {}
    for k, v in patch.items():
        if v is None:
            out.pop(k, None)
        else:
            out[k] = merge_patch(out.get(k), v)
    return out


def check_list(name, values, allowed, where):
    if not isinstance(values, list) or not values:
        fail("%s: '%s' must be a non-empty list" % (where, name))
    for v in values:
        if v not in allowed:
            fail("%s: unknown %s '%s' (allowed: %s)" % (where, SINGULAR.get(name, name), v, ", ".join(allowed)))


def read_budget(path):
    b = load_json(path, "budget")
    if not isinstance(b, dict):
        fail("budget %s: must be a JSON object" % path)
    for k in b:
        if k not in BUDGET_KEYS:
            fail("budget %s: unknown key '%s' (allowed: %s)" % (path, k, ", ".join(sorted(BUDGET_KEYS))))
    for k in ("base", "approaches", "scenarios", "behaviours", "train", "eval"):
        if k not in b:
            fail("budget %s: missing key '%s'" % (path, k))
    check_list("approaches", b["approaches"], APPROACHES, "budget " + path)
    check_list("scenarios", b["scenarios"], SCENARIOS, "budget " + path)
    check_list("behaviours", b["behaviours"], BEHAVIOURS, "budget " + path)
    for section, keys in (("train", TRAIN_KEYS), ("eval", EVAL_KEYS)):
        if not isinstance(b[section], dict):
            fail("budget %s: '%s' must be an object" % (path, section))
        for k in b[section]:
            if k not in keys:
                fail("budget %s: unknown key '%s.%s' (allowed: %s)" % (path, section, k, ", ".join(sorted(keys))))
    t, e = b["train"], b["eval"]
    if not (t.get("duration_s", 0) > 0 or t.get("max_episodes", 0) > 0 or t.get("max_env_steps", 0) > 0):
        fail("budget %s: train needs max_env_steps > 0, duration_s > 0 or max_episodes > 0" % path)
    for k in ("max_env_steps", "curve_every_env_steps", "curve_episodes"):
        if k in t and (not isinstance(t[k], int) or isinstance(t[k], bool) or t[k] < 1):
            fail("budget %s: train.%s must be a positive integer" % (path, k))
    if "curve_every_env_steps" in t and "max_env_steps" not in t:
        fail("budget %s: train.curve_every_env_steps needs train.max_env_steps (the curve's axis)" % path)
    seeds_of(b, APPROACHES[0], path)  # checks train.seeds
    if e.get("episodes", 0) < 1 or e.get("workers", 1) < 1 or e.get("workers", 1) > e.get("episodes", 0):
        fail("budget %s: eval.episodes must be >= 1 and eval.workers in [1, episodes]" % path)
    sweep = b.get("sweep")
    if sweep is not None:
        if not isinstance(sweep, dict) or set(sweep) != {"scenario", "behaviours"}:
            fail("budget %s: 'sweep' must be {\"scenario\": S, \"behaviours\": [...]}" % path)
        check_list("scenarios", [sweep["scenario"]], SCENARIOS, "budget %s sweep" % path)
        check_list("behaviours", sweep["behaviours"], BEHAVIOURS, "budget %s sweep" % path)
    for k in ("approach_config", "scenario_config"):
        for name in b.get(k, {}):
            if name not in (APPROACHES if k == "approach_config" else SCENARIOS):
                fail("budget %s: %s names unknown '%s'" % (path, k, name))
    return b


def seeds_of(b, approach, where="budget"):
    """The training seeds (fleet.seed) of an approach's cells: train.seeds is a list for every
    approach, or {"default": [...], APPROACH: [...]}; [0] when absent."""
    seeds = b["train"].get("seeds", [0])
    if isinstance(seeds, dict):
        for k in seeds:
            if k != "default" and k not in APPROACHES:
                fail("%s: train.seeds names unknown approach '%s'" % (where, k))
        seeds = seeds.get(approach, seeds.get("default", [0]))
    if (not isinstance(seeds, list) or not seeds or len(set(seeds)) != len(seeds) or
            any(not isinstance(x, int) or isinstance(x, bool) or not 0 <= x <= 1000000 for x in seeds)):
        fail("%s: train.seeds must be a non-empty list of distinct integers in [0, 1000000] "
             "(or an object of such lists by approach)" % where)
    return seeds


def plan_cells(b, approaches, scenarios, behaviours):
    """Scenario by scenario (scenarios x behaviours, then the sweep's behaviours on its scenario when
    the behaviours were not given on the command line), each with every approach and its seeds: a
    run cut short leaves whole scenarios. No cell twice."""
    blocks = [(s, h) for s in scenarios for h in behaviours]
    sweep = b.get("sweep")
    if sweep and behaviours == b["behaviours"] and sweep["scenario"] in scenarios:
        blocks += [(sweep["scenario"], h) for h in sweep["behaviours"]]
    cells = [(a, s, h, seed) for s, h in blocks for a in approaches for seed in seeds_of(b, a)]
    seen, out = set(), []
    for c in cells:
        if c not in seen:
            seen.add(c)
            out.append(c)
    return out


def cell_id(a, s, h, seed=0):
    return "%s__%s__%s" % (a, s, h) + ("__seed%d" % seed if seed else "")


def parse_cell_id(cid):
    """(approach, scenario, behaviour, seed) of a cell ID."""
    parts = cid.split("__")
    seed = 0
    if len(parts) == 4 and parts[3].startswith("seed") and parts[3][4:].isdigit():
        seed = int(parts[3][4:])
        parts = parts[:3]
    if len(parts) != 3:
        fail("not a cell ID: '%s'" % cid)
    return parts[0], parts[1], parts[2], seed


def cell_config(b, base, a, s, h, cell_dir, seed=0):
    c = merge_patch(base, b.get("config", {}))
    c = merge_patch(c, b.get("scenario_config", {}).get(s, {}))
    c = merge_patch(c, b.get("approach_config", {}).get(a, {}))
    for other in SCENARIOS:  # only the cell's scenario section: editing another one leaves this cell alone
        if other != s:
            c.pop(other, None)
    c["approach"] = a
    c["scenario"] = s
    c[s] = dict(c.get(s, {}))
    c[s]["behaviour"] = h
    c.setdefault("learner", {})["checkpoint_dir"] = os.path.join(cell_dir, "checkpoints")
    t = b["train"]
    fleet = c.setdefault("fleet", {})
    fleet["actors"] = t.get("actors", fleet.get("actors", 2))
    # an episodes or steps budget still needs a time limit for the launcher: a day per cell at most
    fleet["duration_s"] = float(t.get("duration_s", 0)) or 86400.0
    if t.get("max_episodes", 0) > 0:
        fleet["max_episodes"] = int(t["max_episodes"])
    if t.get("max_env_steps", 0) > 0:  # the same AV steps for every cell, rate-limited (samples_per_insert)
        fleet["max_env_steps"] = int(t["max_env_steps"])
    else:
        fleet.pop("max_env_steps", None)
    if "seeds" in t or seed:
        fleet["seed"] = int(seed)
    if t.get("curve_every_env_steps", 0) > 0:
        c["learner"]["curve_every_env_steps"] = int(t["curve_every_env_steps"])
    c["eval"] = {"episodes": int(b["eval"]["episodes"]), "scenarios": [s]}
    return c


def cell_hash(config, b):
    identity = {"config": config, "eval": {"episodes": b["eval"]["episodes"], "seed": b["eval"].get("seed", 990000000)}}
    if "curve_episodes" in b["train"]:  # the greedy curve's evaluations (a budget without one keeps its old hashes)
        identity["curve_episodes"] = b["train"]["curve_episodes"]
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"))
    # the checkpoint directory moves with --out and does not change what is trained
    text = text.replace(json.dumps(config["learner"]["checkpoint_dir"]), '"<cell>/checkpoints"')
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def newest_checkpoint(cell_dir):
    best = None
    for path in glob.glob(os.path.join(cell_dir, "checkpoints", "*.json")):
        try:
            with open(path) as f:
                j = json.load(f)
        except (OSError, ValueError):
            continue
        if not os.path.exists(os.path.join(os.path.dirname(path), j.get("checkpoint_file", ""))):
            continue
        if best is None or j.get("updates", -1) > best.get("updates", -1):
            best = j
    return best


def code_version(root):
    try:
        head = subprocess.run(["git", "-C", root, "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, check=True).stdout.strip()
        return head + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def segments(cell_dir):
    out = []
    try:
        with open(os.path.join(cell_dir, "segments.jsonl")) as f:
            for line in f:
                line = line.strip()
                if not line:
                    continue
                j = json.loads(line)
                if "start" in j:
                    out.append({"start": j["start"], "end": None, "rc": None})
                elif out:
                    out[-1]["end"], out[-1]["rc"] = j.get("end"), j.get("rc")
    except OSError:
        pass
    return out


def segment_wall(cell_dir, segs):
    """Seconds of the training runs; a killed run (no end) counts up to the newest checkpoint or
    log it left."""
    total = 0.0
    for i, s in enumerate(segs):
        end = s["end"]
        if end is None:
            later = segs[i + 1]["start"] if i + 1 < len(segs) else time.time()
            stamps = [os.path.getmtime(p) for p in glob.glob(os.path.join(cell_dir, "checkpoints", "*")) +
                      glob.glob(os.path.join(cell_dir, "*.log"))]
            stamps = [t for t in stamps if s["start"] <= t <= later]
            end = max(stamps) if stamps else s["start"]
        total += max(0.0, end - s["start"])
    return total


# ---- subcommands ------------------------------------------------------------------------------

def read_base(b, root):
    """The budget's base fleet config (its path from the repository root, or absolute)."""
    return load_json(b["base"] if os.path.isabs(b["base"]) else os.path.join(root, b["base"]), "base config")


def pick(given, default, allowed, what):
    """A command-line list (comma-separated, each checked) or the budget's."""
    if not given:
        return default
    values = given.split(",")
    check_list(what, values, allowed, "--" + what)
    return values


def cmd_plan(args):
    """plan BUDGET OUT APPROACHES SCENARIOS BEHAVIOURS ROOT: writes OUT/experiment.json; prints one
    line per cell: index, id, approach, scenario, behaviour, hash, state (new, changed, done,
    trained, partial)."""
    budget_path, out, approaches, scenarios, behaviours, root = args
    table = use_table(out)
    b = read_budget(budget_path)
    base = read_base(b, root)
    approaches = pick(approaches, b["approaches"], APPROACHES, "approaches")
    scenarios = pick(scenarios, b["scenarios"], SCENARIOS, "scenarios")
    behaviours = pick(behaviours, b["behaviours"], BEHAVIOURS, "behaviours")
    cells = plan_cells(b, approaches, scenarios, behaviours)
    os.makedirs(os.path.join(out, "cells"), exist_ok=True)
    lines = []
    for i, (a, s, h, seed) in enumerate(cells):
        cid = cell_id(a, s, h, seed)
        d = os.path.join(out, "cells", cid)
        cfg = cell_config(b, base, a, s, h, d, seed)
        hsh = cell_hash(cfg, b)
        state = "new"
        old = None
        if os.path.exists(os.path.join(d, "cell_hash")):
            old = open(os.path.join(d, "cell_hash")).read().strip()
        if old is not None and old != hsh:
            state = "changed"
        elif os.path.exists(os.path.join(d, "record.json")):
            state = "done"
        elif os.path.exists(os.path.join(d, "trained.json")):
            state = "trained"
        elif newest_checkpoint(d) is not None:
            state = "partial"
        lines.append("%d %s %s %s %s %s %s %d" % (i + 1, cid, a, s, h, hsh, state, seed))
    write_atomic(os.path.join(out, "experiment.json"), {
        "budget": os.path.relpath(budget_path, root) if not os.path.isabs(budget_path) else budget_path,
        "budget_contents": b, "base": b["base"], "approaches": approaches, "scenarios": scenarios,
        "behaviours": behaviours, "cells": [cell_id(*c) for c in cells],
        "seeds": {a: seeds_of(b, a) for a in approaches}, "approach_table": table, "planned_unix": time.time()})
    print("\n".join(lines))


def cmd_prepare(args):
    """prepare BUDGET OUT ID ROOT: (re)writes the cell's cell.json and cell_hash, and run.json with
    what is left of the training budget; prints 'train WHAT IS LEFT' or 'trained'."""
    budget_path, out, cid, root = args
    use_table(out)
    b = read_budget(budget_path)
    base = read_base(b, root)
    a, s, h, seed = parse_cell_id(cid)
    d = os.path.join(out, "cells", cid)
    cfg = cell_config(b, base, a, s, h, d, seed)
    hsh = cell_hash(cfg, b)
    os.makedirs(d, exist_ok=True)
    write_atomic(os.path.join(d, "cell.json"), cfg)
    with open(os.path.join(d, "cell_hash"), "w") as f:
        f.write(hsh + "\n")
    ck = newest_checkpoint(d)
    done_s = ck["metrics"].get("train_s", 0.0) if ck else 0.0
    done_episodes = ck["metrics"].get("episodes", 0) if ck else 0
    done_steps = (ck["metrics"].get("env_steps", 0) or 0) if ck else 0
    t = b["train"]
    left = cfg["fleet"]["duration_s"] - done_s
    # a steps budget ends a few AV steps short at most: the actors step all their AVs at once
    slack = cfg["fleet"]["actors"] * cfg.get("actor", {}).get("envs", 1) * cfg.get(s, {}).get("n_avs", 3)
    steps_done = t.get("max_env_steps", 0) > 0 and done_steps >= t["max_env_steps"] - max(slack, 64)
    # a run that ended cleanly without a step more (a learner resumed at its budget) is the end too
    segs = segments(d)
    seen_path = os.path.join(d, "prepared_steps")
    if ck and segs and segs[-1]["rc"] == 0 and os.path.exists(seen_path) and open(seen_path).read().strip() == str(done_steps):
        steps_done = steps_done or t.get("max_env_steps", 0) > 0
    with open(seen_path, "w") as f:
        f.write("%d\n" % done_steps)
    if (t.get("max_episodes", 0) > 0 and done_episodes >= t["max_episodes"]) or left < 1.0 or steps_done:
        print("trained")
        return
    run = copy.deepcopy(cfg)
    run["fleet"]["duration_s"] = round(left, 3)  # (the learner resumes its AV steps from the checkpoint)
    write_atomic(os.path.join(d, "run.json"), run)
    if t.get("max_env_steps", 0) > 0:
        print("train to %d AV steps (%d, %.0f s and %d episodes in its checkpoint)" % (t["max_env_steps"], done_steps, done_s,
                                                                                      done_episodes))
    else:
        print("train %.1f s (%.1f s and %d episodes in its checkpoint)" % (left, done_s, done_episodes))


def cmd_ref_configs(args):
    """ref-configs BUDGET OUT SCENARIO BEHAVIOUR ROOT APPROACHES: writes the config of each approach's
    first-seed cell as OUT/references/SCENARIO__BEHAVIOUR/APPROACH.json (for the references on the
    cells' evaluation seeds); prints the directory."""
    budget_path, out, s, h, root, approaches = args
    use_table(out)
    b = read_budget(budget_path)
    base = read_base(b, root)
    d = os.path.join(out, "references", "%s__%s" % (s, h))
    os.makedirs(d, exist_ok=True)
    for a in approaches.split(","):
        cfg = cell_config(b, base, a, s, h, os.path.join(d, a), seeds_of(b, a)[0])
        write_atomic(os.path.join(d, a + ".json"), cfg)
    print(d)


def cmd_segment(args):
    """segment DIR start | DIR end RC: one line of segments.jsonl."""
    d, what = args[0], args[1]
    line = {"start": time.time()} if what == "start" else {"end": time.time(), "rc": int(args[2])}
    with open(os.path.join(d, "segments.jsonl"), "a") as f:
        f.write(json.dumps(line) + "\n")


def cmd_trained(args):
    """trained DIR: writes trained.json from the newest checkpoint and the runs."""
    d = args[0]
    ck = newest_checkpoint(d)
    if ck is None:
        fail("cell %s: training left no checkpoint (see its learner.log)" % d)
    segs = segments(d)
    m = ck["metrics"]
    write_atomic(os.path.join(d, "trained.json"), {
        "updates": ck.get("updates"), "version": ck.get("version"), "episodes": m.get("episodes", 0),
        "transitions": m.get("transitions", 0), "train_s": m.get("train_s", 0.0), "env_steps": m.get("env_steps"),
        "hpn_updates": m.get("hpn_updates"), "runs": len(segs), "killed_runs": sum(1 for s in segs if s["end"] is None),
        "train_wall_s": segment_wall(d, segs), "checkpoint": ck.get("checkpoint_file")})


def cmd_merge_eval(args):
    """merge-eval DIR WALL_S FILE...: eval.json from the workers' files (episodes in seed order)."""
    d, wall, files = args[0], float(args[1]), args[2:]
    parts = [load_json(f, "evaluation") for f in files]
    episodes = sorted((e for p in parts for e in p["episodes"]), key=lambda e: e["seed"])
    n = len(episodes)
    crashed = sum(1 for e in episodes if e["crashed"])
    dt = [e["dt_av"] for e in episodes]
    merged = {"policy": parts[0]["policy"], "approach": parts[0]["approach"], "safety": parts[0]["safety"],
              "checkpoint_updates": (parts[0].get("checkpoint") or {}).get("updates"),
              "look_ahead": (parts[0].get("safety_config") or {}).get("look_ahead") if parts[0].get("safety") else "off",
              "seed": min(p["seed"] for p in parts), "workers": len(parts), "eval_wall_s": wall,
              "episodes": episodes, "n": n, "crash_percent": 100.0 * crashed / n if n else 0.0,
              "dt_mean": sum(dt) / n if n else 0.0}
    write_atomic(os.path.join(d, "eval.json"), merged)
    print("%d episodes: C %.1f %%, DT %.1f m" % (n, merged["crash_percent"], merged["dt_mean"]))


def cmd_record(args):
    """record OUT ID ROOT: record.json, the cell's line in the report."""
    out, cid, root = args
    d = os.path.join(out, "cells", cid)
    a, s, h, seed = parse_cell_id(cid)
    tr = load_json(os.path.join(d, "trained.json"), "training summary")
    ev = load_json(os.path.join(d, "eval.json"), "evaluation")
    cfg = load_json(os.path.join(d, "cell.json"), "cell config")
    record = {"cell": cid, "approach": a, "scenario": s, "behaviour": h, "seed": seed,
              "cell_hash": open(os.path.join(d, "cell_hash")).read().strip(), "code_version": code_version(root),
              "finished_unix": time.time(), "wall_s": tr["train_wall_s"] + ev["eval_wall_s"], "train": tr,
              "eval": {k: v for k, v in ev.items() if k != "episodes"}, "episodes_file": "eval.json",
              "fleet": cfg["fleet"], "observation": cfg.get("observation", {}), "scenario_section": cfg.get(s, {})}
    if os.path.exists(os.path.join(d, "greedy_curve.csv")):
        record["curve_file"] = "greedy_curve.csv"
        record["curve_wall_s"] = float(open(os.path.join(d, "curve_wall_s")).read()) if os.path.exists(
            os.path.join(d, "curve_wall_s")) else None
    problem = record_problem(record, load_json(os.path.join(root, RECORD_SCHEMA), "record schema"))
    if problem:  # the writer drifted from the schema the report reads with: nothing is written
        fail("cell %s: its record does not fit %s: %s" % (cid, RECORD_SCHEMA, problem))
    write_atomic(os.path.join(d, "record.json"), record)
    print("%.0f" % record["wall_s"])


RECORD_SCHEMA = "deploy/config/experiment/record.schema.json"
JSON_TYPES = {"string": (str,), "number": (int, float), "boolean": (bool,), "object": (dict,), "array": (list,),
              "null": (type(None),)}


def fits(value, types):
    """Whether `value` has one of the schema's types ('a|b'); integer: a number without a fraction."""
    for t in types.split("|"):
        if isinstance(value, bool):  # (a bool is an int in Python, not a number in JSON)
            if t == "boolean":
                return True
        elif t == "integer":
            if isinstance(value, int):
                return True
        elif isinstance(value, JSON_TYPES[t]):
            return True
    return False


def record_problem(record, schema):
    """The first way `record` misses the schema (record.schema.json), or "" when it fits."""
    for name, obj in (("record", record), ("train", record.get("train")), ("eval", record.get("eval"))):
        spec = schema["objects"][name]
        if not isinstance(obj, dict):
            return "%s is not an object" % name
        for key, types in spec["required"].items():
            if key not in obj:
                return "%s.%s is missing" % (name, key)
            if not fits(obj[key], types):
                return "%s.%s is %s, not %s" % (name, key, json.dumps(obj[key])[:40], types)
        for key, types in spec.get("optional", {}).items():
            if key in obj and not fits(obj[key], types):
                return "%s.%s is %s, not %s" % (name, key, json.dumps(obj[key])[:40], types)
    return ""


def cmd_check_records(args):
    """check-records ROOT RECORD...: each record against the schema; prints the problems, exit 1 if any."""
    root, paths = args[0], args[1:]
    schema = load_json(os.path.join(root, RECORD_SCHEMA), "record schema")
    bad = 0
    for p in paths:
        problem = record_problem(load_json(p, "record"), schema)
        if problem:
            print("%s: %s" % (p, problem))
            bad += 1
    sys.exit(1 if bad else 0)


def cmd_eta(args):
    """eta LEFT FALLBACK_S WALL...: estimated seconds for LEFT cells (median of the finished ones)."""
    left, fallback = int(args[0]), float(args[1])
    walls = sorted(float(w) for w in args[2:])
    per = walls[len(walls) // 2] if walls else fallback
    s = int(round(left * per))
    print("%dh%02dm" % (s // 3600, (s % 3600) // 60) if s >= 3600 else "%dm%02ds" % (s // 60, s % 60))


def group_members(pgid):
    """The live processes of process group PGID: [(pid, cwd or None, [args])]."""
    out = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open("/proc/%s/stat" % name) as f:
                stat = f.read()
            # after the command name (in parentheses, which may hold anything): state ppid pgrp
            if int(stat[stat.rindex(")") + 2:].split()[2]) != pgid:
                continue
            with open("/proc/%s/cmdline" % name, "rb") as f:
                args = [a.decode("utf-8", "replace") for a in f.read().split(b"\0") if a]
        except (OSError, ValueError, IndexError):
            continue  # gone meanwhile, or not ours to read
        try:
            cwd = os.readlink("/proc/%s/cwd" % name)
        except OSError:
            cwd = None
        out.append((int(name), cwd, args))
    return out


def cmd_own_fleet(args):
    """own-fleet PGID OUT: exit 0 if process group PGID is alive and is this experiment's fleet (a
    process of it names a file under OUT/cells/, resolved from its own working directory), else 1
    with the reason: a recorded group is killed only after this check."""
    text, out = args[0].strip(), args[1]
    if not text.isdigit() or int(text) <= 1:
        print("not a process group id: %r" % text[:40])
        sys.exit(1)
    pgid = int(text)
    if pgid in (os.getpgrp(), os.getpgid(os.getppid())):
        print("process group %d is this experiment's own" % pgid)
        sys.exit(1)
    members = group_members(pgid)
    if not members:
        print("process group %d is gone" % pgid)
        sys.exit(1)
    cells = os.path.join(os.path.realpath(out), "cells") + os.sep
    for _, cwd, argv in members:
        for a in argv[1:]:
            if cwd is None and not a.startswith("/"):
                continue
            if os.path.realpath(os.path.join(cwd or "/", a)).startswith(cells):
                sys.exit(0)
    print("process group %d (%s) names no file under %s" % (pgid, " ".join(members[0][2])[:80], cells))
    sys.exit(1)


def cmd_settings(args):
    """settings BUDGET OUT: the run's settings for experiment.sh, one line: eval episodes, eval seed,
    eval workers, the fallback seconds per cell, curve episodes (0: no curves), the approaches of
    the plan (OUT/experiment.json, comma-separated)."""
    b = load_json(args[0], "budget")
    e, t = b["eval"], b["train"]
    plan = load_json(os.path.join(args[1], "experiment.json"), "plan")
    print(e["episodes"], e.get("seed", 990000000), e.get("workers", 1), b.get("measured_cell_s", t.get("duration_s", 600) + 60),
          t.get("curve_episodes", 0) if t.get("curve_every_env_steps") else 0, ",".join(plan["approaches"]))


def cmd_safety_of(args):
    """safety-of CHECK_CONFIG_JSON: the prioritizer's look-ahead ("off" without one) of a config, from
    the JSON foresight-learner --check-config prints."""
    print(json.loads(args[0])["safety"])


def cmd_look_ahead_of(args):
    """look-ahead-of EVAL_JSON: the prioritizer's look-ahead a cell was evaluated with ("off" without
    one), from its merged eval.json (merge-eval keeps the workers' look_ahead)."""
    e = load_json(args[0], "evaluation")
    print(e.get("look_ahead", "?") if e.get("safety") else "off")


def cmd_hosts_for_cell(args):
    """hosts-for-cell HOSTS RUN_JSON OUT: the hosts file HOSTS with the cell's config RUN_JSON, to OUT."""
    h = load_json(args[0], "hosts file")
    h["config"] = os.path.abspath(args[1])
    write_atomic(args[2], h)


def main():
    if len(sys.argv) < 2:
        fail("usage: experiment.py check-records|plan|prepare|ref-configs|segment|trained|merge-eval|record|eta|own-fleet|"
             "settings|safety-of|look-ahead-of|hosts-for-cell ARGS")
    cmds = {"check-records": cmd_check_records, "plan": cmd_plan, "prepare": cmd_prepare, "ref-configs": cmd_ref_configs, "segment": cmd_segment, "trained": cmd_trained,
            "merge-eval": cmd_merge_eval, "record": cmd_record, "eta": cmd_eta, "own-fleet": cmd_own_fleet,
            "settings": cmd_settings, "safety-of": cmd_safety_of, "look-ahead-of": cmd_look_ahead_of,
            "hosts-for-cell": cmd_hosts_for_cell}
    if sys.argv[1] not in cmds:
        fail("unknown subcommand '%s'" % sys.argv[1])
    try:
        cmds[sys.argv[1]](sys.argv[2:])
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as e:
        # a record or file with a missing or mistyped field: one line, no traceback
        fail("%s: a file it read is not what it should be (%s: %s)" % (sys.argv[1], type(e).__name__, e))


if __name__ == "__main__":
    main()
