#!/usr/bin/env python3
"""Makes the stored uniform-sampling references of the accuracy scenes (scenes/accuracy/*.rib).

This script owns the reference images that tests/accuracy/ and tests/bench/convergence.py compare
against (docs/benchmarks.md, "Accuracy against time"). A reference is K renders of one scene with
the `uniform` strategy (stratified uniform sphere sampling, the ISHair paper's baseline) at
`--light-samples M` (2M directions per light and vertex), each with its own seed. They are kept
as K separate images, not averaged, so that a test can estimate the variance of the reference
itself from the spread between seeds and put it into its z-test next to the variance of the image
under test (Welch's t-test; an average alone would hide its own noise). The seeds (1001...) are
disjoint from the seeds the tests render with, because one `--seed` drives both the pixel
samples and the lighting samples (reyes/render.cpp) and the uniform stream at N samples is a
prefix of the stream at M > N (Owen-scrambled Sobol): a shared seed would correlate a uniform
test render with its reference. Images are written as half-float EXR (relative rounding 2^-11,
far below the noise) with zip compression to keep the repository small. The images are never
edited: rerun this script after a change to a scene or to the renderer, and commit the
directory. manifest.json records the settings, the tress commit, the CPU time of every render
and the measured noise of the reference (RMSE between seeds per pixel, and of the K-seed mean).

Usage: /usr/bin/python3 scenes/accuracy/references/make_references.py [--tress PATH]
       [--out DIR] [--res 64x64] [--samples 256] [--seeds 8] [--scenes studio ...] [--threads 2]
       [--resume]
Run it with `nice` on a shared machine. Needs oiiotool (Debian openimageio-tools) and numpy.
"""

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
SCENES = ["studio", "sunset", "rect", "studio_rect", "variation", "white"]
FIRST_SEED = 1001


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"command failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr}")
    return p.stdout


def read_rgba(path):
    """The pixels of an image as a float64 numpy array (height, width, channels), parsed from
    `oiiotool --dumpdata` (lines "Pixel (x, y): v v v v")."""
    import numpy as np
    rows = {}
    for line in run(["oiiotool", "--dumpdata", path]).splitlines():
        m = re.match(r"\s*Pixel \((\d+), (\d+)\):(.*)$", line)
        if m:
            rows[(int(m.group(2)), int(m.group(1)))] = [float(v) for v in m.group(3).split()]
    h = 1 + max(k[0] for k in rows)
    w = 1 + max(k[1] for k in rows)
    img = np.zeros((h, w, len(next(iter(rows.values())))))
    for (y, x), v in rows.items():
        img[y, x] = v
    return img


def scene_reference(tress, scene, out_dir, res, samples, seeds, threads, args_resume=False,
                    previous_cpu=None):
    rib = os.path.join(REPO, "scenes", "accuracy", f"{scene}.rib")
    paths, cpu = [], []
    for k in range(seeds):
        seed = FIRST_SEED + k
        tmp = os.path.join(out_dir, f"{scene}_s{seed}.float.exr")
        final = os.path.join(out_dir, f"{scene}_s{seed}.exr")
        paths.append(final)
        if args_resume and os.path.exists(final):
            cpu.append(previous_cpu.get(os.path.basename(final), 0.0))
            print(f"  {scene} seed {seed}: kept (--resume)", flush=True)
            continue
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        run([tress, "render", rib, "-o", tmp, "--strategy", "uniform", "--light-samples",
             str(samples), "--seed", str(seed), "--res", res, "--threads", str(threads),
             "--no-progress"])
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append((r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
        run(["oiiotool", tmp, "-d", "half", "--compression", "zip", "-o", final])
        os.remove(tmp)
        print(f"  {scene} seed {seed}: {cpu[-1]:.1f} CPU s", flush=True)
    import numpy as np
    imgs = np.stack([read_rgba(p)[..., :3] for p in paths])
    mean = imgs.mean(axis=0)
    var = imgs.var(axis=0, ddof=1)  # of one render, per pixel and channel
    bad = int((~np.isfinite(imgs) | (imgs < 0)).any(axis=-1).sum())
    # Noise of one render and of the K-seed mean, per pixel, and of 8x8-pixel block means.
    h, w = mean.shape[:2]
    blocks = imgs[:, : h - h % 8, : w - w % 8].reshape(seeds, h // 8, 8, w // 8, 8, 3)
    block_means = blocks.mean(axis=(2, 4))
    block_var = block_means.var(axis=0, ddof=1)
    return {
        "scene": scene,
        "images": [os.path.basename(p) for p in paths],
        "seeds": [FIRST_SEED + k for k in range(seeds)],
        "cpu_seconds": [round(c, 2) for c in cpu],
        "mean_pixel_value": float(mean.mean()),
        "pixel_rmse_one_render": float(np.sqrt(var.mean())),
        "pixel_rmse_of_mean": float(np.sqrt(var.mean() / seeds)),
        "block8_rmse_of_mean": float(np.sqrt(block_var.mean() / seeds)),
        "bad_pixels": bad,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tress", default=os.path.join(REPO, "build", "reyes", "tress"))
    ap.add_argument("--out", default=HERE)
    ap.add_argument("--res", default="64x64")
    ap.add_argument("--samples", type=int, default=256, help="--light-samples M of each render")
    ap.add_argument("--seeds", type=int, default=8, help="K renders per scene")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--scenes", nargs="*", default=SCENES)
    ap.add_argument("--resume", action="store_true",
                    help="keep images already in --out (same settings; after an interrupted run)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    # A private copy: the shared build may be relinked by someone else during the run.
    tress = os.path.join(args.out, ".tress_for_references")
    shutil.copy2(args.tress, tress)
    commit = subprocess.run(["git", "-C", REPO, "rev-parse", "HEAD"], stdout=subprocess.PIPE,
                            text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", REPO, "status", "--porcelain", "--", "reyes", "shading",
                            "lights", "scenes/accuracy/*.rib"], stdout=subprocess.PIPE,
                           text=True).stdout.strip()
    manifest_path = os.path.join(args.out, "manifest.json")
    manifest = {}
    if os.path.exists(manifest_path):
        with open(manifest_path) as f:
            manifest = json.load(f)
    manifest.update({
        "strategy": "uniform", "light_samples": args.samples, "res": args.res,
        "seeds_per_scene": args.seeds,
        "command": "make_references.py " + " ".join(sys.argv[1:]),
        "tress_commit": commit + (" (with local changes in reyes/shading/lights)" if dirty else ""),
        "made": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    })
    manifest.setdefault("scenes", {})
    t0 = time.perf_counter()
    for scene in args.scenes:
        old = manifest["scenes"].get(scene, {})
        previous_cpu = dict(zip(old.get("images", []), old.get("cpu_seconds", [])))
        manifest["scenes"][scene] = scene_reference(tress, scene, args.out, args.res,
                                                    args.samples, args.seeds, args.threads,
                                                    args.resume, previous_cpu)
        with open(manifest_path, "w") as f:
            json.dump(manifest, f, indent=2)
            f.write("\n")
        print(json.dumps(manifest["scenes"][scene]), flush=True)
    os.remove(tress)
    print(f"total {time.perf_counter() - t0:.0f} s wall; wrote {manifest_path}")


if __name__ == "__main__":
    main()
