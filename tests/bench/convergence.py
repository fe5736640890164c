#!/usr/bin/env python3
"""Accuracy against time: convergence of the direct-lighting strategies of `tress render`.

This script owns the error-versus-cost benchmark of docs/benchmarks.md ("Accuracy against time").
For each scene in scenes/accuracy/ it compares renders against a reference made with the
`uniform` strategy (scenes/accuracy/references/make_references.py): K renders at --light-samples
M with seeds 1001.., whose average is the reference and whose spread between seeds estimates the
noise left in that average. Quick mode uses the references stored in the repository (64x64);
full mode makes its own at 128x128 with that script (slow: run it with nice). It then sweeps every
strategy (mis, light, bsdf, uniform) over power-of-two sample counts N (`--light-samples N`: every
strategy spends 2N samples per light and vertex, see shading/integrator.h) with seed 1, disjoint
from the references' seeds (one --seed drives both the pixel samples and the lighting samples).
Each render records wall time, CPU time (user + system, getrusage) and, from `--stats`, the
lighting time `time/integrator` (thread-seconds spent in the integrator, shadow rays included),
`time/shading`, and the largest per-sample weight ("integrator/max sample weight", empty when
the renderer has no such statistic). The equal-time comparisons use the lighting time: at these
image sizes the fixed cost of a render (parsing, BVH, environment table, hiding 16x16 samples
per pixel) is most of the CPU time and would swamp the estimators. Errors come from `tress
compare --json` (RMSE, and relMSE as in pbrt: mean of (a - b)^2 / (b^2 + 0.01)); "rmse_corr" is
sqrt(RMSE^2 - reference noise^2), the error against the expected image (independent errors add in
quadrature). Pixels that are NaN, infinite or negative are counted from `oiiotool --dumpdata`. A
Monte Carlo estimator with variance ~1/N has RMSE ~N^-1/2, so fitted log-log slopes near -0.5
are expected (steeper with stratified Sobol points); equal-error speed-ups and equal-time error
ratios are read off the log-log curves by piecewise-linear interpolation (extrapolated along the
fitted line when a curve does not reach the target, and marked so).

Usage: /usr/bin/python3 tests/bench/convergence.py [--quick|--full] [--out DIR] [--tress PATH]
Writes DIR/runs.csv, DIR/references.csv, DIR/<scene>_rmse_vs_{lighting_time,cpu_time,samples}.png
and DIR/speedups.md. Needs matplotlib and numpy (Debian python3-matplotlib, python3-numpy).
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
REF_DIR = os.path.join(REPO, "scenes", "accuracy", "references")
SCENES = ["studio", "sunset", "rect", "studio_rect", "variation", "white"]
STRATEGIES = ["mis", "light", "bsdf", "uniform"]
SWEEP_SEED = 1

MODES = {
    # res; reference: stored (quick) or made here with M samples and K seeds (full); sweep Ns
    "quick": {"res": "64x64", "ref": "stored", "sweep": [1, 2, 4, 8, 16, 32]},
    "full": {"res": "128x128", "ref": {"samples": 512, "seeds": 8},
             "sweep": [1, 2, 4, 8, 16, 32, 64, 128]},
}
# Columns of the --stats output that runs.csv keeps.
STAT_LINES = {"time/integrator": "lighting_seconds", "time/shading": "shading_seconds",
              "integrator/max sample weight": "max_weight",
              "integrator/non-finite contributions (bugs)": "nonfinite_contributions",
              "integrator/shadow rays cast": "shadow_rays"}


def run(cmd, check=True, cpu=False):
    """Runs cmd, returns (stdout, stderr, seconds of wall time), or with cpu also the CPU seconds
    (user + system of the child, summed over its threads)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    dt = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if check and p.returncode != 0:
        sys.exit(f"command failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr}")
    if cpu:
        return p.stdout, p.stderr, dt, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return p.stdout, p.stderr, dt


def parse_stats(text):
    """The `--stats` lines of tress render's stderr: {name: float} (units dropped: seconds for
    time/*). A line is two spaces, the name, two or more spaces, the value, an optional unit."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"^\s+(\S.*?)\s{2,}([-+]?(?:[0-9.]+(?:e[-+]?\d+)?|inf|nan))(?:\s+(\S+))?\s*$",
                     line, re.I)
        if m:
            out[m.group(1)] = float(m.group(2))
    return out


def render(tress, scene, out, strategy, n, seed, res):
    cmd = [tress, "render", scene, "-o", out, "--strategy", strategy, "--light-samples", str(n),
           "--seed", str(seed), "--res", res, "--no-progress", "--stats"]
    _, err, dt, cpu = run(cmd, cpu=True)
    return dt, cpu, parse_stats(err)


def compare(tress, a, b):
    # compare exits non-zero when the (default, strict) threshold fails: that is expected here.
    out, _, _ = run([tress, "compare", a, b, "--json"], check=False)
    try:
        return json.loads(out)
    except json.JSONDecodeError:
        sys.exit(f"tress compare {a} {b} printed no JSON:\n{out}")


def bad_pixels(path):
    """Number of pixels with any channel NaN, infinite or negative."""
    out, _, _ = run(["oiiotool", "--dumpdata:empty=1", path])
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
    for xkey, xlabel, name in (("lighting_seconds", "lighting time, time/integrator (thread-s)",
                                "lighting_time"),
                               ("cpu_seconds", "CPU time of the process, user + system (s)",
                                "cpu_time"),
                               ("samples", "N (--light-samples; 2N rays per light and vertex)",
                                "samples")):
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        for s in STRATEGIES:
            r = sorted((x for x in rows if x["strategy"] == s and x[xkey] != ""),
                       key=lambda x: x["samples"])
            ax.plot([x[xkey] for x in r], [x["rmse"] for x in r], "o-", label=s)
        ax.axhline(ref_noise, color="gray", ls="--", lw=1, label="reference noise")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("RMSE vs uniform reference")
        ax.set_title(f"{scene}: RMSE vs {name.replace('_', ' ')}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, f"{scene}_rmse_vs_{name}.png"), dpi=100)
        plt.close(fig)


def speedup_table(all_rows, time_key):
    lines = ["| scene | strategy | slope RMSE/N | slope RMSE/lighting time | RMSE ratio uniform/"
             "strategy at equal N (largest N) | equal-error speed-up vs uniform | equal-time RMSE "
             "ratio uniform/strategy | max sample weight |",
             "|---|---|---|---|---|---|---|---|"]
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
        e_target, t_target = u[-1]["rmse_corr"], u[-1][time_key]
        for s in STRATEGIES:
            # Points whose error is below the reference noise (rmse_corr 0) have no log.
            r = [x for x in curves[s] if x["rmse_corr"] > 0 and x[time_key] > 0]
            ns = [x["samples"] for x in r]
            ts = [x[time_key] for x in r]
            es = [x["rmse_corr"] for x in r]
            slope_n, _ = fit(ns, es)
            slope_t, _ = fit(ts, es)
            t_need, ex1 = interp_loglog(es, ts, e_target)
            e_at, ex2 = interp_loglog(ts, es, t_target)
            last = curves[s][-1]["rmse_corr"]
            equal_n = f"{e_target / last:.2f}" if last > 0 else "below ref. noise"
            weights = [x["max_weight"] for x in curves[s] if x["max_weight"] != ""]
            lines.append(f"| {scene} | {s} | {slope_n:.2f} | {slope_t:.2f} | {equal_n} | "
                         f"{t_target / t_need:.2f}{' (extrap.)' if ex1 else ''} | "
                         f"{e_target / e_at:.2f}{' (extrap.)' if ex2 else ''} | "
                         f"{max(weights) if weights else ''} |")
    return "\n".join(lines)


def reference(args, mode, scene, img_dir):
    """(path of the averaged reference, its noise RMSE, manifest entry) for one scene."""
    if mode["ref"] == "stored":
        ref_dir = REF_DIR
    else:
        ref_dir = os.path.join(args.out, "references")
        manifest = os.path.join(ref_dir, "manifest.json")
        have = {}
        if os.path.exists(manifest):
            with open(manifest) as f:
                have = json.load(f).get("scenes", {})
        if scene not in have:
            run([sys.executable, os.path.join(REF_DIR, "make_references.py"), "--tress",
                 args.tress, "--out", ref_dir, "--res", mode["res"], "--samples",
                 str(mode["ref"]["samples"]), "--seeds", str(mode["ref"]["seeds"]),
                 "--scenes", scene])
    with open(os.path.join(ref_dir, "manifest.json")) as f:
        manifest = json.load(f)
    if manifest["res"] != mode["res"]:
        sys.exit(f"{ref_dir}: references are {manifest['res']}, this mode renders {mode['res']}")
    entry = manifest["scenes"][scene]
    paths = [os.path.join(ref_dir, p) for p in entry["images"]]
    ref = os.path.join(img_dir, f"{scene}_ref.exr")
    # The average of the K seeds, in float.
    cmd = ["oiiotool"] + [paths[0]] + sum(([p, "--add"] for p in paths[1:]), []) + \
        ["--mulc", str(1.0 / len(paths)), "-d", "float", "-o", ref]
    run(cmd)
    return ref, entry["pixel_rmse_of_mean"], entry


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="64x64, stored references, N=1..32")
    g.add_argument("--full", action="store_true",
                   help="128x128, references made here (uniform N=512 x 8 seeds), N=1..128")
    ap.add_argument("--out", default=os.path.join(REPO, "build", "convergence"))
    ap.add_argument("--tress", default=os.path.join(REPO, "build", "reyes", "tress"))
    ap.add_argument("--scenes", nargs="*", default=SCENES, help="subset of the scenes")
    ap.add_argument("--table-only", action="store_true",
                    help="no renders: rewrite DIR/speedups.md from DIR/runs.csv and references.csv")
    args = ap.parse_args()
    mode_name = "full" if args.full else "quick"
    mode = MODES[mode_name]
    try:
        import matplotlib  # checked before hours of rendering; plot() uses it
        import numpy  # make_references.py uses it
        del matplotlib, numpy
    except ImportError:
        sys.exit("matplotlib or numpy is missing: run with the system python (/usr/bin/python3), "
                 "which has the Debian packages python3-matplotlib and python3-numpy")
    os.makedirs(args.out, exist_ok=True)
    img_dir = os.path.join(args.out, "images")
    os.makedirs(img_dir, exist_ok=True)
    # A private copy: the shared build may be relinked by someone else during the run.
    tress = os.path.join(args.out, "tress")
    shutil.copy2(args.tress, tress)
    args.tress = tress

    all_rows, refs = [], {}
    t_start = time.perf_counter()
    if args.table_only:
        def number(v):
            try:
                return int(v)
            except ValueError:
                try:
                    return float(v)
                except ValueError:
                    return v
        with open(os.path.join(args.out, "runs.csv")) as f:
            all_rows = [{k: number(v) for k, v in r.items()} for r in csv.DictReader(f)]
        with open(os.path.join(args.out, "references.csv")) as f:
            refs = {r["scene"]: {k: number(v) for k, v in r.items()} for r in csv.DictReader(f)}
    for scene in [] if args.table_only else args.scenes:
        rib = os.path.join(REPO, "scenes", "accuracy", f"{scene}.rib")
        ref, noise, entry = reference(args, mode, scene, img_dir)
        refs[scene] = {"scene": scene, "samples": "uniform N=%s x %d seeds" % (
                           "stored" if mode["ref"] == "stored" else mode["ref"]["samples"],
                           len(entry["images"])),
                       "reference_noise_rmse": noise,
                       "one_render_rmse": entry["pixel_rmse_one_render"],
                       "bad_pixels": entry["bad_pixels"],
                       "cpu_seconds": sum(entry["cpu_seconds"])}
        print(f"{scene}: reference noise (RMSE of the {len(entry['images'])}-seed mean) "
              f"{noise:.5f}, bad pixels {entry['bad_pixels']}", flush=True)
        rows = []
        for s in STRATEGIES:
            for n in mode["sweep"]:
                p = os.path.join(img_dir, f"{scene}_{s}_{n}.exr")
                dt, cpu, st = render(args.tress, rib, p, s, n, SWEEP_SEED, mode["res"])
                c = compare(args.tress, p, ref)
                bad = bad_pixels(p)
                row = {"scene": scene, "strategy": s, "samples": n, "seconds": dt,
                       "cpu_seconds": cpu, "rmse": c["rmse"],
                       "rmse_corr": math.sqrt(max(c["rmse"] ** 2 - noise ** 2, 0.0)),
                       "relmse": c["relmse"], "nan_inf_negative_pixels": bad}
                for line, key in STAT_LINES.items():
                    row[key] = st.get(line, "")
                rows.append(row)
                flag = "  <-- NaN/Inf/negative pixels!" if bad else ""
                print(f"  {s:8s} N={n:<4d} {dt:6.2f} s wall {cpu:6.2f} s CPU "
                      f"{row['lighting_seconds'] or 0:6.3f} s lighting  rmse {c['rmse']:.5f}  "
                      f"relmse {c['relmse']:.5f}  max weight {row['max_weight']}{flag}",
                      flush=True)
        plot(scene, rows, noise, args.out)
        all_rows.extend(rows)

    fields = ["scene", "strategy", "samples", "seconds", "cpu_seconds"] + \
        list(STAT_LINES.values()) + ["rmse", "rmse_corr", "relmse", "nan_inf_negative_pixels"]
    if not args.table_only:
        with open(os.path.join(args.out, "runs.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(all_rows)
        with open(os.path.join(args.out, "references.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(next(iter(refs.values())).keys()))
            w.writeheader()
            w.writerows(refs.values())
    time_key = "lighting_seconds"
    if any(r[time_key] == "" or r[time_key] <= 0 for r in all_rows):
        time_key = "cpu_seconds"  # an old renderer without time/integrator
    table = speedup_table(all_rows, time_key)
    bad_total = sum(r["nan_inf_negative_pixels"] for r in all_rows)
    with open(os.path.join(args.out, "speedups.md"), "w") as f:
        f.write(f"Mode {mode_name}, resolution {mode['res']}, uniform references "
                f"({'stored' if mode['ref'] == 'stored' else mode['ref']}), sweep "
                f"N={mode['sweep']} seed {SWEEP_SEED}.\n\n")
        f.write(f"Time axis: {time_key} ({'the integrator thread-seconds from --stats' if time_key == 'lighting_seconds' else 'CPU seconds of the process'}). "
                "Errors are RMSE against the uniform reference with its noise removed in "
                "quadrature. Equal-error target: the RMSE uniform reaches at its largest N; "
                "equal-time target: the time uniform needs for it. Speed-up = time uniform needs "
                "/ time the strategy needs (>1: faster); RMSE ratio > 1: the strategy has less "
                "error.\n\n")
        f.write(table + "\n\n")
        f.write("| scene | reference noise (RMSE of the mean) | RMSE of one reference render |\n"
                "|---|---|---|\n")
        for r in refs.values():
            f.write(f"| {r['scene']} | {r['reference_noise_rmse']:.5f} | "
                    f"{r['one_render_rmse']:.5f} |\n")
        f.write(f"\nPixels NaN, infinite or negative over all sweep renders: {bad_total}\n")
    print(table)
    print(f"NaN/Inf/negative pixels over all sweep renders: {bad_total}")
    print(f"total {time.perf_counter() - t_start:.0f} s; wrote {args.out}")


if __name__ == "__main__":
    main()
