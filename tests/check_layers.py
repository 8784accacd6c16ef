#!/usr/bin/env python3
"""The modules in layers (docs/architecture.md, "Modules in layers").

Configures the source tree into a scratch directory with `cmake --graphviz` and the CMake file API,
then fails (exit 1, naming what is wrong) when
  - a project library links a library of a higher layer, or has no layer here;
  - a project target's folder is not one of the modules below, or a library sits in a module of a
    lower layer than its own;
  - a module links a module of a higher layer, or the module graph has a cycle;
  - a module's target has another module's folder other than its include/ on its include path, or a
    module's source includes a file by a relative path that leaves its folder;
  - a module folder lacks its CMakeLists.txt, src/ or README.md, or its README lacks one of the
    sections Purpose, Inputs, Outputs, Config, Limits, Tests, or names a test file that is not there.
Executables and test targets (tests/ and the modules' tests/ folders) are checked only for their
module (tests are not modules). Every library module has a tests/ folder of its own (its unit
tests; TESTS_ELSEWHERE names the exceptions and where their tests are).

Usage: check_layers.py SOURCE_DIR            check the tree
       check_layers.py --back-edge SOURCE_DIR  copy the tree, add a link from the simulation to the
                                              environment and an include of learning's src/ from
                                              the environment, and succeed only if both are caught
"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

LAYERS = {
    "foresight_common": 0, "foresight_plot": 0,
    "foresight_idl": 1, "foresight_dds": 1, "foresight_prometheus": 1, "foresight_monitor_web": 1,
    "foresight_sim": 2, "foresight_render": 2,
    "foresight_env": 3,
    "foresight_predictor": 4, "foresight_hpn": 4, "foresight_predict_data": 4, "foresight_env_chain": 4,
    "foresight_safety": 5, "foresight_nets": 5, "foresight_decision": 5,
    "foresight_learn_config": 6, "foresight_learn": 6,
    "foresight_fleet_config": 7, "foresight_fleet_msg": 7,
    "foresight_actor_process": 8, "foresight_learner_process": 8,
}
NAMES = ["base", "transport", "simulation", "environment", "prediction", "decision", "learning",
         "configuration", "applications"]
# module folder -> layer. Application modules (layer 8) may hold libraries of lower layers that only
# they use (the monitor's exposition); no other module may link an application module.
MODULES = {
    "common/base": 0, "idl": 1, "common/transport": 1,
    "actors/simulation": 2, "actors/environment": 3, "predictor": 4,
    "actors/decision": 5, "learner/nets": 5, "learner/learning": 6, "learner/fleet": 7,
    "actors/actor": 8, "learner/app": 8, "actors/monitor": 8, "actors/eval": 8, "actors/tools": 8,
}
APPLICATIONS = 8
README_SECTIONS = ["Purpose", "Inputs", "Outputs", "Config", "Limits", "Tests"]
# Library modules without a tests/ folder of their own, and where their tests are instead.
TESTS_ELSEWHERE = {
    "idl": "generated types: their round trips are common/transport/tests/test_dds_types.cpp",
    "learner/nets": "its tests share learner/learning/tests' fixtures (learner_test_util.hpp) and run there",
    "learner/fleet": "FleetConfig.* and LearnerChoice.* are in tests/unit/test_process_parts.cpp with the applications' parts",
}


def configure(source, tmp):
    build = os.path.join(tmp, "build")
    query = os.path.join(build, ".cmake", "api", "v1", "query")
    os.makedirs(query)
    open(os.path.join(query, "codemodel-v2"), "w").close()
    dot = os.path.join(tmp, "deps.dot")
    r = subprocess.run(["cmake", "-S", source, "-B", build, "--graphviz=" + dot,
                        "-DFORESIGHT_BUILD_BENCHMARKS=OFF"], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("check_layers: cmake failed:\n" + r.stdout[-2000:] + r.stderr[-2000:])
    return build, open(dot).read()


def library_graph(text):
    label = {n: l for n, l in re.findall(r'"(node\d+)" \[ label = "([^"]+)"', text)}
    kind = {n: k for n, k in re.findall(r'"(node\d+)" \[ label = "[^"]+", shape = (\w+)', text)}
    edges = [(label[a], label[b]) for a, b in re.findall(r'"(node\d+)" -> "(node\d+)"', text)]
    # graphviz shapes: executables are "egg", static libraries "octagon", shared "doubleoctagon",
    # interface "pentagon"; the project's libraries are the foresight_* that are not executables
    libraries = {label[n] for n in label if label[n].startswith("foresight_") and kind.get(n) != "egg"}
    return libraries, edges


def targets_of(build):
    """name -> (source folder relative to the top, [include paths], [source files])"""
    reply = os.path.join(build, ".cmake", "api", "v1", "reply")
    index = json.load(open(os.path.join(reply, sorted(f for f in os.listdir(reply) if f.startswith("index-"))[-1])))
    codemodel = json.load(open(os.path.join(reply, index["reply"]["codemodel-v2"]["jsonFile"])))
    out = {}
    for t in codemodel["configurations"][0]["targets"]:
        target = json.load(open(os.path.join(reply, t["jsonFile"])))
        includes = [i["path"] for g in target.get("compileGroups", []) for i in g.get("includes", [])]
        sources = [s["path"] for s in target.get("sources", []) if not s.get("isGenerated")]
        out[target["name"]] = (target["paths"]["source"], includes, sources)
    return out


def module_of(folder):
    best = None
    for m in MODULES:
        if folder == m or folder.startswith(m + "/"):
            if best is None or len(m) > len(best):
                best = m
    return best


def check_readme(source, module, problems):
    path = os.path.join(source, module, "README.md")
    if not os.path.isfile(path):
        problems.append(f"module {module} has no README.md")
        return
    text = open(path).read()
    # a heading may name several sections ("## Inputs / outputs", "## Config (parameters)")
    words = {w.lower() for h in re.findall(r"^## +(.*)$", text, re.M) for w in re.findall(r"[A-Za-z]+", h)}
    for s in README_SECTIONS:
        if s.lower() not in words:
            problems.append(f"{module}/README.md lacks a section '## {s}'")
    tests = re.search(r"^## +Tests\b(.*?)(?=^## |\Z)", text, re.M | re.S)
    for t in re.findall(r"`((?:[\w-]+/)*tests/[\w./-]+)`", tests.group(1) if tests else ""):
        if not os.path.exists(os.path.join(source, t)):
            problems.append(f"{module}/README.md names {t}, which is not there")


def check(source):
    problems = []
    with tempfile.TemporaryDirectory(prefix="foresight-layers-") as tmp:
        build, dot = configure(source, tmp)
        libraries, edges = library_graph(dot)
        targets = targets_of(build)
    tests = {l for l in libraries if re.search(r"(test|bench|fuzz)", l)}
    for lib in sorted(libraries - tests - set(LAYERS)):
        problems.append(f"{lib} has no layer (add it to tests/check_layers.py and docs/architecture.md)")
    for a, b in edges:
        if a in LAYERS and b in LAYERS and LAYERS[b] > LAYERS[a]:
            problems.append(f"{a} (layer {LAYERS[a]} {NAMES[LAYERS[a]]}) links {b} (layer {LAYERS[b]} {NAMES[LAYERS[b]]}), above it")

    # modules: every project target in one, libraries no higher than their module
    module = {}
    for name, (folder, _, _) in targets.items():
        if folder == "tests" or folder.startswith("tests/"):
            continue
        m = module_of(folder)
        if m is None:
            problems.append(f"target {name} is in {folder}, which is not a module (tests/check_layers.py MODULES)")
            continue
        module[name] = m
        if name in LAYERS and LAYERS[name] > MODULES[m]:
            problems.append(f"{name} (layer {LAYERS[name]}) sits in module {m} (layer {MODULES[m]}), below it")
    module_edges = set()
    for a, b in edges:
        ma, mb = module.get(a), module.get(b)
        if ma and mb and ma != mb:
            module_edges.add((ma, mb))
    for ma, mb in sorted(module_edges):
        if MODULES[mb] > MODULES[ma] or MODULES[mb] == APPLICATIONS:
            problems.append(f"module {ma} (layer {MODULES[ma]} {NAMES[MODULES[ma]]}) links module {mb} "
                            f"(layer {MODULES[mb]} {NAMES[MODULES[mb]]})")
    cycle = find_cycle(module_edges)
    if cycle:
        problems.append("the modules form a cycle: " + " -> ".join(cycle))

    # include paths and relative includes
    src_root = os.path.realpath(source)
    for name, (folder, includes, sources) in targets.items():
        m = module.get(name)
        if m is None:
            continue
        for inc in includes:
            rel = os.path.relpath(os.path.realpath(inc), src_root)
            other = module_of(rel)
            if other and other != m and not (rel == other + "/include" or rel.startswith(other + "/include/")):
                problems.append(f"{name} (module {m}) has {rel} on its include path: another module's inside")
        for s in sources:
            path = os.path.join(source, s)
            if not os.path.isfile(path):
                continue
            for inc in re.findall(r'^\s*#\s*include\s+"([^"]+)"', open(path, errors="replace").read(), re.M):
                if ".." in inc.split("/"):
                    problems.append(f"{s} includes \"{inc}\": a relative path out of its folder")

    for m in sorted(MODULES):
        for part in ("CMakeLists.txt", "src"):
            if m != "idl" and not os.path.exists(os.path.join(source, m, part)):
                problems.append(f"module {m} has no {part}")
        check_readme(source, m, problems)
        if MODULES[m] != APPLICATIONS and m not in TESTS_ELSEWHERE and not os.path.isfile(os.path.join(source, m, "tests", "CMakeLists.txt")):
            problems.append(f"module {m} has no tests/ folder of its own (tests/check_layers.py TESTS_ELSEWHERE says where, if elsewhere)")

    checked = sum(1 for a, b in edges if a in LAYERS and b in LAYERS)
    for p in problems:
        print("FAIL: " + p)
    print(f"check_layers: {len(LAYERS)} libraries in {len(NAMES)} layers, {len(MODULES)} modules, "
          f"{checked} library links and {len(module_edges)} module links checked, {len(problems)} problem(s)")
    return problems


def find_cycle(edges):
    graph = {}
    for a, b in edges:
        graph.setdefault(a, []).append(b)
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for nxt in sorted(graph.get(n, [])):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if state.get(nxt) is None:
                c = visit(nxt)
                if c:
                    return c
        state[n] = 2
        stack.pop()
        return None

    for n in sorted(graph):
        if state.get(n) is None:
            c = visit(n)
            if c:
                return c
    return None


def back_edge(source):
    """A copy of the tree with two deliberate violations; both must be reported."""
    r = subprocess.run(["git", "-C", source, "ls-files", "--cached", "--others", "--exclude-standard"], capture_output=True, text=True)
    if r.returncode == 0:
        files = r.stdout.split()
    else:  # not a git checkout: the tree without build folders
        files = []
        for d, dirs, fs in os.walk(source):
            dirs[:] = [x for x in dirs if not x.startswith(("build", ".", "runs"))]
            files += [os.path.relpath(os.path.join(d, f), source) for f in fs]
    with tempfile.TemporaryDirectory(prefix="foresight-backedge-") as tmp:
        for f in files:
            if f.startswith(("docs/", "tests/data/")) or not os.path.isfile(os.path.join(source, f)):
                continue
            os.makedirs(os.path.dirname(os.path.join(tmp, f)) or tmp, exist_ok=True)
            shutil.copy2(os.path.join(source, f), os.path.join(tmp, f))
        os.makedirs(os.path.join(tmp, "tests", "data"), exist_ok=True)
        with open(os.path.join(tmp, "actors", "environment", "CMakeLists.txt"), "a") as f:
            f.write("\ntarget_link_libraries(foresight_sim PUBLIC foresight_env)  # deliberate back-edge\n"
                    "target_include_directories(foresight_env PRIVATE ${CMAKE_SOURCE_DIR}/learner/learning/src)\n")
        problems = check(tmp)
    want = ["foresight_sim (layer 2 simulation) links foresight_env (layer 3 environment), above it",
            "module actors/simulation (layer 2 simulation) links module actors/environment",
            "the modules form a cycle",
            "foresight_env (module actors/environment) has learner/learning/src on its include path"]
    missing = [w for w in want if not any(w in p for p in problems)]
    for w in missing:
        print("NOT CAUGHT: " + w)
    print(f"check_layers --back-edge: {len(want) - len(missing)} of {len(want)} deliberate violations caught")
    return 1 if missing else 0


def main():
    args = sys.argv[1:]
    if len(args) == 2 and args[0] == "--back-edge":
        return back_edge(os.path.abspath(args[1]))
    if len(args) != 1:
        sys.exit(__doc__)
    return 1 if check(os.path.abspath(args[0])) else 0


if __name__ == "__main__":
    sys.exit(main())
