#!/usr/bin/env python3
"""The library graph in layers (docs/architecture.md, "The library graph"): configures the source
tree into a scratch directory with `cmake --graphviz`, then fails (exit 1, naming the edge) when a
project library links one of a higher layer, or when a project library has no layer here.
Executables and test targets sit above every layer and are not checked.
Usage: check_layers.py SOURCE_DIR"""
import os
import re
import subprocess
import sys
import tempfile

LAYERS = {
    "foresight_common": 0, "foresight_idl": 0, "foresight_plot": 0,
    "foresight_dds": 1, "foresight_prometheus": 1, "foresight_monitor_web": 1,
    "foresight_sim": 2, "foresight_render": 2,
    "foresight_env": 3,
    "foresight_predictor": 4, "foresight_hpn": 4, "foresight_predict_data": 4, "foresight_env_chain": 4,
    "foresight_safety": 5, "foresight_nets": 5, "foresight_decision": 5, "foresight_learn_config": 5,
    "foresight_fleet_config": 6, "foresight_fleet_msg": 6,
    "foresight_learn": 7,
    "foresight_actor_process": 8, "foresight_learner_process": 8,
}
NAMES = ["base", "transport", "simulation", "environment", "prediction", "decision", "configuration",
         "learning", "processes"]


def library_graph(source):
    with tempfile.TemporaryDirectory(prefix="foresight-layers-") as tmp:
        dot = os.path.join(tmp, "deps.dot")
        r = subprocess.run(["cmake", "-S", source, "-B", os.path.join(tmp, "build"), "--graphviz=" + dot,
                            "-DFORESIGHT_BUILD_BENCHMARKS=OFF"], capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit("check_layers: cmake failed:\n" + r.stdout[-2000:] + r.stderr[-2000:])
        text = open(dot).read()
    label = {n: l for n, l in re.findall(r'"(node\d+)" \[ label = "([^"]+)"', text)}
    kind = {n: k for n, k in re.findall(r'"(node\d+)" \[ label = "[^"]+", shape = (\w+)', text)}
    edges = [(label[a], label[b]) for a, b in re.findall(r'"(node\d+)" -> "(node\d+)"', text)]
    # graphviz shapes: executables are "egg", static libraries "octagon", shared "doubleoctagon",
    # interface "pentagon"; the project's libraries are the foresight_* that are not executables
    libraries = {label[n] for n in label if label[n].startswith("foresight_") and kind.get(n) != "egg"}
    return libraries, edges


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    libraries, edges = library_graph(os.path.abspath(sys.argv[1]))
    problems = []
    tests = {l for l in libraries if re.search(r"(test|bench|fuzz)", l)}
    for lib in sorted(libraries - tests - set(LAYERS)):
        problems.append(f"{lib} has no layer (add it to tests/check_layers.py and docs/architecture.md)")
    for a, b in edges:
        if a in LAYERS and b in LAYERS and LAYERS[b] > LAYERS[a]:
            problems.append(f"{a} (layer {LAYERS[a]} {NAMES[LAYERS[a]]}) links {b} (layer {LAYERS[b]} {NAMES[LAYERS[b]]}), above it")
    checked = sum(1 for a, b in edges if a in LAYERS and b in LAYERS)
    for p in problems:
        print("FAIL: " + p)
    print(f"check_layers: {len(LAYERS)} libraries in {len(NAMES)} layers, {checked} links checked, {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
