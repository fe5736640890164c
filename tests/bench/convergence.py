#!/usr/bin/env python3
"""Accuracy against time: convergence of the direct-lighting strategies of `tress render`.

This script owns the error-versus-cost benchmark of docs/benchmarks.md ("Accuracy against time").
For each scene in scenes/accuracy/ it renders a reference with the `mis` strategy at a high
sample count (`--ref-strategy`; `uniform` at N=256 measured a seed-to-seed RMSE of 0.068 on the
studio scene, larger than the errors to be measured), twice with two seeds: their average is the
reference, and the RMSE between the two divided by 2 estimates the noise left in that average
(independent errors add in quadrature). It then sweeps every strategy (mis, light, bsdf, uniform)
over power-of-two sample counts N (`--light-samples N`: every strategy spends 2N samples per light
and vertex, see shading/integrator.h). Each render is timed with time.perf_counter around the
whole process, and its CPU time (user + system, getrusage) is recorded too: the speed-ups use
CPU time, which swings less than wall time with the load of a shared machine. Errors come from
`tress compare --json` (RMSE, and relMSE as in pbrt: mean of (a - b)^2 / (b^2 + 0.01)). Pixels
that are NaN, infinite or negative are counted from `oiiotool --dumpdata`. A Monte Carlo
estimator with variance ~1/N has RMSE ~N^-1/2, so fitted log-log slopes near -0.5 are expected
(steeper with stratified Sobol points); equal-error speed-ups and equal-time error ratios are
read off the log-log curves by piecewise-linear interpolation (extrapolated along the fitted
line when a curve does not reach the target, and marked so).

Usage: /usr/bin/python3 tests/bench/convergence.py [--quick|--full] [--out DIR] [--tress PATH]
Writes DIR/runs.csv, DIR/references.csv, DIR/<scene>_rmse_vs_{time,cpu_time,samples}.png and
DIR/speedups.md. Needs matplotlib (Debian python3-matplotlib), no numpy.
"""

import argparse
import csv
import json
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENES = ["studio", "sunset", "rect", "studio_rect", "variation"]
STRATEGIES = ["mis", "light", "bsdf", "uniform"]
SWEEP_SEED = 1
REF_SEEDS = (1001, 1002)

MODES = {
    # res, reference N, sweep Ns
    "quick": {"res": "128x128", "ref_n": 128, "sweep": [1, 2, 4, 8, 16]},
    "full": {"res": "256x256", "ref_n": 2048, "sweep": [1, 2, 4, 8, 16, 32, 64, 128]},
}


def run(cmd, check=True, cpu=False):
    """Runs cmd, returns (stdout, seconds of wall time), or with cpu (stdout, wall, CPU seconds:
    user + system of the child, summed over its threads)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    dt = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if check and p.returncode != 0:
        sys.exit(f"command failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr}")
    if cpu:
        return p.stdout, dt, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return p.stdout, dt


def render(tress, scene, out, strategy, n, seed, res):
    cmd = [tress, "render", scene, "-o", out, "--strategy", strategy, "--light-samples", str(n),
           "--seed", str(seed), "--res", res, "--no-progress"]
    _, dt, cpu = run(cmd, cpu=True)
    return dt, cpu


def compare(tress, a, b):
    # compare exits non-zero when the (default, strict) threshold fails: that is expected here.
    out, _ = run([tress, "compare", a, b, "--json"], check=False)
    try:
        return json.loads(out)
    except json.JSONDecodeError:
        sys.exit(f"tress compare {a} {b} printed no JSON:\n{out}")


def bad_pixels(path):
    """Number of pixels with any channel NaN, infinite or negative."""
    out, _ = run(["oiiotool", "--dumpdata:empty=1", path])
    bad = 0
    for line in out.splitlines():
        if ":" not in line or "Pixel" not in line:
            continue
        vals = line.split(":", 1)[1].split()
        for v in vals:
            try:
                x = float(v)
            except ValueError:
                bad += 1
                break
            if not math.isfinite(x) or x < 0.0:
                bad += 1
                break
    return bad


def statistics(path):
    """The "tress:statistics" JSON of an EXR (a dict, empty when missing)."""
    out, _ = run(["oiiotool", "--info", "-v", path], check=False)
    m = re.search(r'tress:statistics: "(\{.*\})"\s*$', out, re.M)
    if not m:
        return {}
    try:
        return json.loads(m.group(1))
    except json.JSONDecodeError:
        return {}


def max_weight(stats):
    for k, v in stats.items():
        if "weight" in k and "max" in k:
            return v
    return ""


def interp_loglog(xs, ys, x):
    """y at x on the piecewise-linear log-log curve through (xs, ys) in order, on its first
    segment that spans x, else on the fitted line; returns (y, extrapolated)."""
    lx = [math.log(v) for v in xs]
    ly = [math.log(v) for v in ys]
    t = math.log(x)
    for i in range(len(lx) - 1):
        lo, hi = min(lx[i], lx[i + 1]), max(lx[i], lx[i + 1])
        if lo <= t <= hi and hi > lo:
            f = (t - lx[i]) / (lx[i + 1] - lx[i])
            return math.exp(ly[i] + f * (ly[i + 1] - ly[i])), False
    slope, icept = fit(xs, ys)
    return math.exp(icept + slope * t), True


def fit(xs, ys):
    """Least-squares slope and intercept of log y against log x."""
    lx = [math.log(v) for v in xs]
    ly = [math.log(v) for v in ys]
    n = len(lx)
    mx, my = sum(lx) / n, sum(ly) / n
    sxx = sum((a - mx) ** 2 for a in lx)
    sxy = sum((a - mx) * (b - my) for a, b in zip(lx, ly))
    slope = sxy / sxx if sxx > 0 else float("nan")
    return slope, my - slope * mx


def plot(scene, rows, ref_noise, out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    for xkey, xlabel, name in (("seconds", "wall time (s)", "time"),
                               ("cpu_seconds", "CPU time, user + system (s)", "cpu_time"),
                               ("samples", "N (--light-samples)", "samples")):
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        for s in STRATEGIES:
            r = sorted((x for x in rows if x["strategy"] == s), key=lambda x: x["samples"])
            ax.plot([x[xkey] for x in r], [x["rmse"] for x in r], "o-", label=s)
        ax.axhline(ref_noise, color="gray", ls="--", lw=1, label="reference noise")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("RMSE vs reference")
        ax.set_title(f"{scene}: RMSE vs {name}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, f"{scene}_rmse_vs_{name}.png"), dpi=100)
        plt.close(fig)


def speedup_table(all_rows, refs):
    lines = ["| scene | strategy | slope RMSE/N | slope RMSE/CPU time "
             "| equal-error speed-up vs uniform | equal-time RMSE ratio uniform/strategy |",
             "|---|---|---|---|---|---|"]
    for scene in SCENES:
        rows = [r for r in all_rows if r["scene"] == scene]
        if not rows:
            continue
        curves = {}
        for s in STRATEGIES:
            r = sorted((x for x in rows if x["strategy"] == s), key=lambda x: x["samples"])
            curves[s] = r
        u = curves["uniform"]
        # Targets: the error uniform reaches at its largest N, in the time it needs for it.
        e_target, t_target = u[-1]["rmse"], u[-1]["cpu_seconds"]
        for s in STRATEGIES:
            r = curves[s]
            ns = [x["samples"] for x in r]
            ts = [x["cpu_seconds"] for x in r]
            es = [x["rmse"] for x in r]
            slope_n, _ = fit(ns, es)
            slope_t, _ = fit(ts, es)
            # Along the curve in order of N: the first segment that crosses the target.
            t_need, ex1 = interp_loglog(es, ts, e_target)
            e_at, ex2 = interp_loglog(ts, es, t_target)
            sp = t_target / t_need
            ratio = e_target / e_at
            lines.append(f"| {scene} | {s} | {slope_n:.2f} | {slope_t:.2f} | "
                         f"{sp:.2f}{' (extrap.)' if ex1 else ''} | "
                         f"{ratio:.2f}{' (extrap.)' if ex2 else ''} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="128x128, reference N=128, N=1..16")
    g.add_argument("--full", action="store_true", help="256x256, reference N=2048, N=1..128")
    ap.add_argument("--out", default=os.path.join(REPO, "build", "convergence"))
    ap.add_argument("--tress", default=os.path.join(REPO, "build", "reyes", "tress"))
    ap.add_argument("--scenes", nargs="*", default=SCENES, help="subset of the scenes")
    ap.add_argument("--ref-strategy", default="mis", choices=STRATEGIES)
    args = ap.parse_args()
    mode = MODES["full" if args.full else "quick"]
    try:
        import matplotlib  # checked before hours of rendering; plot() uses it
        del matplotlib
    except ImportError:
        sys.exit("matplotlib is missing: run with the system python (/usr/bin/python3), which has "
                 "the Debian package python3-matplotlib")
    os.makedirs(args.out, exist_ok=True)
    img_dir = os.path.join(args.out, "images")
    os.makedirs(img_dir, exist_ok=True)
    # A private copy: the shared build may be relinked by someone else during the run.
    tress = os.path.join(args.out, "tress")
    shutil.copy2(args.tress, tress)
    args.tress = tress

    all_rows, refs = [], {}
    t_start = time.perf_counter()
    for scene in args.scenes:
        rib = os.path.join(REPO, "scenes", "accuracy", f"{scene}.rib")
        ref_paths, ref_times = [], []
        for seed in REF_SEEDS:
            p = os.path.join(img_dir, f"{scene}_ref_{seed}.exr")
            ref_times.append(render(args.tress, rib, p, args.ref_strategy, mode["ref_n"], seed,
                                    mode["res"])[0])
            ref_paths.append(p)
        ref = os.path.join(img_dir, f"{scene}_ref.exr")
        run(["oiiotool", ref_paths[0], ref_paths[1], "--add", "--mulc", "0.5", "-o", ref])
        pair = compare(args.tress, ref_paths[0], ref_paths[1])
        # RMSE(r1 - r2) = sqrt(2) sigma; the average has sigma / sqrt(2) = RMSE / 2.
        noise = pair["rmse"] / 2.0
        ref_bad = sum(bad_pixels(p) for p in ref_paths)
        refs[scene] = {"scene": scene, "samples": mode["ref_n"], "seconds": sum(ref_times) / 2,
                       "rmse_between_seeds": pair["rmse"], "reference_noise_rmse": noise,
                       "bad_pixels": ref_bad}
        print(f"{scene}: reference {args.ref_strategy} N={mode['ref_n']} x2 in "
              f"{ref_times[0]:.1f}+{ref_times[1]:.1f} s, RMSE between seeds {pair['rmse']:.5f}, "
              f"noise of the averaged reference ~{noise:.5f}, bad pixels {ref_bad}", flush=True)
        rows = []
        for s in STRATEGIES:
            for n in mode["sweep"]:
                p = os.path.join(img_dir, f"{scene}_{s}_{n}.exr")
                dt, cpu = render(args.tress, rib, p, s, n, SWEEP_SEED, mode["res"])
                c = compare(args.tress, p, ref)
                bad = bad_pixels(p)
                st = statistics(p)
                nonfinite = st.get("integrator/non-finite contributions (bugs)", "")
                row = {"scene": scene, "strategy": s, "samples": n, "seconds": dt,
                       "cpu_seconds": cpu,
                       "rmse": c["rmse"], "relmse": c["relmse"],
                       "nan_inf_negative_pixels": bad, "max_weight": max_weight(st),
                       "nonfinite_contributions": nonfinite}
                rows.append(row)
                flag = "  <-- NaN/Inf/negative pixels!" if bad else ""
                print(f"  {s:8s} N={n:<4d} {dt:6.2f} s wall {cpu:6.2f} s CPU  "
                      f"rmse {c['rmse']:.5f}  relmse {c['relmse']:.5f}{flag}", flush=True)
        plot(scene, rows, noise, args.out)
        all_rows.extend(rows)

    fields = ["scene", "strategy", "samples", "seconds", "cpu_seconds", "rmse", "relmse",
              "nan_inf_negative_pixels", "max_weight", "nonfinite_contributions"]
    with open(os.path.join(args.out, "runs.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(all_rows)
    with open(os.path.join(args.out, "references.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(next(iter(refs.values())).keys()))
        w.writeheader()
        w.writerows(refs.values())
    table = speedup_table(all_rows, refs)
    bad_total = sum(r["nan_inf_negative_pixels"] for r in all_rows)
    with open(os.path.join(args.out, "speedups.md"), "w") as f:
        f.write(f"Mode {'full' if args.full else 'quick'}, resolution {mode['res']}, "
                f"reference {args.ref_strategy} N={mode['ref_n']} (average of seeds {REF_SEEDS}), "
                f"sweep N={mode['sweep']} seed {SWEEP_SEED}.\n\n")
        f.write("Times are CPU seconds (user + system of the render process; wall time is in "
                "runs.csv but swings with the load of the shared machine). Equal-error target: the "
                "RMSE uniform reaches at its largest N; equal-time target: the CPU time uniform "
                "needs for it. Speed-up = time uniform needs / time the strategy "
                "needs (>1: faster); RMSE ratio > 1: the strategy has less error in that time.\n\n")
        f.write(table + "\n\n")
        f.write("| scene | reference noise (RMSE) | RMSE between the two seeds |\n|---|---|---|\n")
        for r in refs.values():
            f.write(f"| {r['scene']} | {r['reference_noise_rmse']:.5f} | "
                    f"{r['rmse_between_seeds']:.5f} |\n")
        f.write(f"\nPixels NaN, infinite or negative over all sweep renders: {bad_total}\n")
    print(table)
    print(f"NaN/Inf/negative pixels over all sweep renders: {bad_total}")
    print(f"total {time.perf_counter() - t_start:.0f} s; wrote {args.out}")


if __name__ == "__main__":
    main()
