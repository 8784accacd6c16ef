#!/usr/bin/python3
"""GP-indirect against scikit-learn's GaussianProcessRegressor on the same kinematic windows.

Cuts windows (H observed + F future samples at 5 Hz) from highway-env v1.7.1 scenes
(shared/reference/highway_env format) and/or from a `foresight-predict record` dataset
(kinematics.npy), then predicts each window's position at the horizon with
  - scikit-learn: speed and heading regressed by ConstantKernel*DotProduct + ConstantKernel*RBF
    + WhiteKernel (normalize_y=True, n_restarts_optimizer=1), positions integrated from the last
    observation (forward Euler, as ours, or trapezoidal with --integration trapezoid);
  - ours: `foresight-predict kinematics --method gp-indirect` (and `--method cs`) on one CSV per
    window;
and prints the position error at the horizon (mean, median) and the time per vehicle.
Ours runs all windows in one process (foresight_predictor_windows: the CLI's code path, timed
in-process, since a foresight-predict process start costs far more than a fit); the first
--cli-windows windows also go through `foresight-predict kinematics` and must give the same CSV.
Run with Debian's interpreter (python3-sklearn) from the repository root, after
`cmake --build build --target foresight-predict foresight_predictor_windows`:

  OMP_NUM_THREADS=1 /usr/bin/python3 tests/bench/gp_sklearn_compare.py --scenes \
      ../shared/reference/highway_env/s1_free_4lane_16veh.json \
      ../shared/reference/highway_env/s3_dense_idm_only_20veh.json \
      tests/data/highway_env_extra/d1_dense_51veh.json --record highway
"""
import argparse
import atexit
import glob
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np


def highway_env_tracks(path, every):
    """Each vehicle's (t, x, y, v, psi) rows, every `every`-th 15 Hz frame, cut at a crash."""
    with open(path) as f:
        doc = json.load(f)
    dt, steps = doc["dt"], doc["steps"]
    tracks = []
    for i in range(len(steps[0])):
        rows = []
        for k in range(0, len(steps), every):
            s = steps[k][i]
            if s.get("crashed", False):
                break
            rows.append((k * dt, s["x"], s["y"], s["speed"], s["heading"]))
        tracks.append(np.array(rows))
    return tracks


def recorded_tracks(directory, split):
    """Human-driven vehicles' tracks from a `foresight-predict record` dataset's kinematics.npy."""
    tracks = []
    for path in sorted(glob.glob(os.path.join(directory, split, "episode_*", "kinematics.npy"))):
        k = np.load(path)
        for vid in np.unique(k[:, 0]):
            rows = k[(k[:, 0] == vid) & (k[:, 6] == 0)][:, 1:6]
            if len(rows):
                tracks.append(rows[np.argsort(rows[:, 0])])
    return tracks


def windows_of(tracks, history, future, stride):
    out = []
    for tr in tracks:
        for s in range(0, len(tr) - history - future + 1, stride):
            out.append((tr[s:s + history], tr[s + history:s + history + future]))
    return out


def integrate(last, times, v, psi, scheme):
    """Positions at `times` from the last observation and predicted v, psi at those times."""
    x, y, tp, vp, pp = last[1], last[2], last[0], last[3], last[4]
    xs, ys = [], []
    for t, vk, pk in zip(times, v, psi):
        h = t - tp
        if scheme == "euler":
            x += vp * math.cos(pp) * h
            y += vp * math.sin(pp) * h
        else:  # trapezoid
            x += 0.5 * (vp * math.cos(pp) + vk * math.cos(pk)) * h
            y += 0.5 * (vp * math.sin(pp) + vk * math.sin(pk)) * h
        xs.append(x)
        ys.append(y)
        tp, vp, pp = t, vk, pk
    return np.array(xs), np.array(ys)


def sklearn_gp(t, y, t_star, args):
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, DotProduct, WhiteKernel
    kernel = ConstantKernel() * DotProduct() + ConstantKernel() * RBF() + WhiteKernel()
    offset = {"absolute": 0.0, "centred": t.mean(), "last": t[-1]}[args.time]
    gp = GaussianProcessRegressor(kernel=kernel, normalize_y=True, n_restarts_optimizer=args.restarts,
                                  random_state=args.seed)
    gp.fit((t - offset)[:, None], y)
    return gp.predict((t_star - offset)[:, None])


def run_sklearn(windows, args):
    errors, seconds = [], 0.0
    for hist, fut in windows:
        psi = np.unwrap(hist[:, 4])
        psi += hist[-1, 4] - psi[-1]
        start = time.perf_counter()
        v = sklearn_gp(hist[:, 0], hist[:, 3], fut[:, 0], args)
        p = sklearn_gp(hist[:, 0], psi, fut[:, 0], args)
        seconds += time.perf_counter() - start
        x, y = integrate(hist[-1], fut[:, 0], v, p, args.integration)
        errors.append(math.hypot(x[-1] - fut[-1, 1], y[-1] - fut[-1, 2]))
    return np.array(errors), seconds / len(windows)


def write_windows(windows, workdir):
    paths = []
    for i, (hist, _) in enumerate(windows):
        p = os.path.join(workdir, f"w{i}.csv")
        with open(p, "w") as f:
            f.write("t,x,y,v,psi\n")
            for r in hist:
                f.write(",".join(repr(float(c)) for c in r) + "\n")
        paths.append(p)
    return paths


def error_at_horizon(path, fut):
    pred = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return math.hypot(pred[-1, 1] - fut[-1, 1], pred[-1, 2] - fut[-1, 2])


def run_ours(windows, args, workdir):
    """All windows in one foresight_predictor_windows process: errors and in-process time per vehicle."""
    paths = write_windows(windows, workdir)
    horizon = windows[0][1][-1, 0] - windows[0][0][-1, 0] + 1e-6
    cmd = [args.windows_tool, "--method", "gp-indirect", "--horizon", repr(horizon)]
    if args.config:
        cmd += ["--config", args.config]
    out = subprocess.run(cmd + paths, check=True, capture_output=True, text=True).stdout
    us = float(out.split()[0])
    errors = [error_at_horizon(p[:-4] + ".gp-indirect.pred.csv", fut) for p, (_, fut) in zip(paths, windows)]
    # The CLI on the first windows must give the same predictions (same code, same defaults).
    worst = 0.0
    for p, _ in list(zip(paths, windows))[:args.cli_windows]:
        out_cli = p[:-4] + ".cli.csv"
        c = [args.cli, "kinematics", "--method", "gp-indirect", "--in", p, "--horizon", repr(horizon), "--out", out_cli]
        if args.config:
            c += ["--config", args.config]
        subprocess.run(c, check=True)
        a = np.loadtxt(out_cli, delimiter=",", skiprows=1, ndmin=2)
        b = np.loadtxt(p[:-4] + ".gp-indirect.pred.csv", delimiter=",", skiprows=1, ndmin=2)
        worst = max(worst, float(np.abs(a - b).max()))
    return np.array(errors), us * 1e-6, worst


def constant_speed(windows):
    errors = []
    for hist, fut in windows:
        l, tau = hist[-1], fut[-1, 0] - hist[-1, 0]
        errors.append(math.hypot(l[1] + l[3] * tau * math.cos(l[4]) - fut[-1, 1],
                                 l[2] + l[3] * tau * math.sin(l[4]) - fut[-1, 2]))
    return np.array(errors)


def compare(name, windows, args):
    horizon = windows[0][1][-1, 0] - windows[0][0][-1, 0]
    print(f"\n{name}: {len(windows)} windows ({args.history} observed, {args.future} predicted samples, "
          f"{horizon:.2f} s horizon)")
    print(f"  {'method':34s} {'mean PE':>8s} {'median':>8s}   time per vehicle")
    cs = constant_speed(windows)
    print(f"  {'constant speed':34s} {cs.mean():8.3f} {np.median(cs):8.3f}")
    rows = {"cs": cs.mean()}
    if not args.no_sklearn:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # ConvergenceWarning at the bounds
            e, s = run_sklearn(windows, args)
        label = f"scikit-learn GP-indirect ({args.integration})"
        print(f"  {label:34s} {e.mean():8.3f} {np.median(e):8.3f}   {s * 1e3:.1f} ms (fit + predict v and psi)")
        rows["sklearn"], rows["sklearn_s"] = e.mean(), s
    if args.windows_tool:
        with tempfile.TemporaryDirectory() as d:
            e, s_ours, worst = run_ours(windows, args, d)
        print(f"  {'ours, gp-indirect':34s} {e.mean():8.3f} {np.median(e):8.3f}   {s_ours * 1e6:.0f} us "
              f"(in-process; `foresight-predict kinematics` on the first {min(args.cli_windows, len(windows))} "
              f"windows: max difference {worst:.1e})")
        rows["ours"], rows["ours_s"] = e.mean(), s_ours
        if "sklearn" in rows:
            print(f"  ours / scikit-learn: error {rows['ours'] / rows['sklearn']:.3f}, "
                  f"speed {rows['sklearn_s'] / s_ours:.0f}x")
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", default="build/predictor/foresight-predict", help="foresight-predict executable")
    ap.add_argument("--windows-tool", default="build/tests/predictor/foresight_predictor_windows",
                    help="foresight_predictor_windows executable ('' to run scikit-learn only)")
    ap.add_argument("--cli-windows", type=int, default=5, help="windows also run through the CLI as a check")
    ap.add_argument("--config", help="--config JSON passed to our gp-indirect")
    ap.add_argument("--scenes", nargs="*", default=[], help="highway-env scene JSON files")
    ap.add_argument("--record", metavar="SCENARIO", help="record SCENARIO with `foresight-predict record` and "
                    "compare on its human drivers' tracks too")
    ap.add_argument("--episodes", type=int, default=1)
    ap.add_argument("--max-steps", type=int, default=40, help="policy steps recorded per episode")
    ap.add_argument("--history", type=int, default=10)
    ap.add_argument("--future", type=int, default=20)
    ap.add_argument("--stride", type=int, default=10, help="samples between window starts")
    ap.add_argument("--max-windows", type=int, default=0, help="first N windows of each set (0: all)")
    ap.add_argument("--integration", choices=["euler", "trapezoid"], default="euler")
    ap.add_argument("--time", choices=["absolute", "centred", "last"], default="absolute",
                    help="scikit-learn's input: the track's t, t minus the window mean, t minus the last t")
    ap.add_argument("--restarts", type=int, default=1, help="scikit-learn's n_restarts_optimizer")
    ap.add_argument("--seed", type=int, default=0, help="scikit-learn's random_state")
    ap.add_argument("--no-sklearn", action="store_true")
    ap.add_argument("--assert-ratio", type=float, default=0.0,
                    help="exit 1 unless ours <= RATIO x scikit-learn's mean error on every set")
    args = ap.parse_args()
    sets = []
    if args.scenes:
        tracks = [t for s in args.scenes for t in highway_env_tracks(s, 3)]  # 15 Hz -> 5 Hz
        sets.append(("highway-env v1.7.1 scenes", windows_of(tracks, args.history, args.future, args.stride)))
    if args.record:
        d = tempfile.mkdtemp(prefix="gp_compare_")
        atexit.register(shutil.rmtree, d, ignore_errors=True)
        subprocess.run([args.cli, "record", "--scenario", args.record, "--episodes", str(args.episodes), "--seed",
                        "9", "--out", d, "--max-steps", str(args.max_steps)], check=True, stdout=subprocess.DEVNULL)
        sets.append((f"foresight-sim '{args.record}', seeds 9..{8 + args.episodes}",
                     windows_of(recorded_tracks(d, "test"), args.history, args.future, args.stride)))
    ok = True
    for name, w in sets:
        if args.max_windows > 0:
            w = w[:args.max_windows]
        if not w:
            print(f"{name}: no windows", file=sys.stderr)
            return 1
        rows = compare(name, w, args)
        if args.assert_ratio > 0 and "ours" in rows and "sklearn" in rows:
            if rows["ours"] > args.assert_ratio * rows["sklearn"]:
                print(f"FAIL {name}: ours {rows['ours']:.3f} m > {args.assert_ratio} x scikit-learn's "
                      f"{rows['sklearn']:.3f} m", file=sys.stderr)
                ok = False
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
