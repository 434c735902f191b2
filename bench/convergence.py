#!/usr/bin/env python3
"""RMSE against time of every foton integrator and of Mitsuba 3's path and ptracer.

Usage (after bash bench/setup_mitsuba.sh and cargo build --release):
  bench/.venv/bin/python bench/convergence.py run      [--seconds 120] [--every 7.5] [--scenes ...]
  bench/.venv/bin/python bench/convergence.py analyse  [--plot docs/convergence.png]

`run` renders each scene (a test scene, or one of ../shared/scenes at the resolution its
reference was rendered at) with each integrator for --seconds of wall time on all cores and
keeps the image as it was every --every seconds:
  - foton: one `foton render --integrator NAME --time-limit T --write-every E` per integrator
    (default settings), except that `path` on a scene whose own integrator is `path` renders
    with the scene's own settings (its max_depth, as Mitsuba 3's path and the reference do:
    bitterli-veach-mis's is 3); each file it writes (whole, by a rename) is copied as it
    appears, and its time is the file's modification time from the process's start (loading
    included).
  - Mitsuba 3 (llvm_ad_rgb): the scene with its integrator replaced (path: the scene's own,
    max_depth 16 and rr_depth 5; ptracer: the same depths), rendered in chunks of the power of
    4 samples per pixel nearest (in log) to E seconds, with seeds SEED_BASE + 1, + 2, ...; the
    image after k chunks is their mean, its time the sum of the chunks' render times (scene
    loading and the first, compiling render left out). The references were rendered by Mitsuba 3
    in chunks seeded 0, 1, ... and 1000000, 1000001, ...; a chunk with one of those seeds and
    the same sample count is that chunk of the reference, and its error against the reference
    is smaller than its error against the truth, so these seeds stay far from them.
`analyse` computes each image's RMSE against the scene's reference (`foton compare`), prints
the Markdown tables (RMSE at the first image at or after 30 s and 120 s; the slope of the
excess MSE, MSE - the reference's own, against time, fitted over the images from 15 s on) and
draws the log-log plot.
"""
import argparse
import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FOTON = os.path.join(ROOT, "target", "release", "foton")
SCENES = ["cornell-diffuse", "cornell-spheres", "mirror-caustic", "caustic-point-floor"]
FOTON_INTEGRATORS = ["path", "photonmapper", "ptracer", "sppm", "pmpasses", "bdpt", "vcm"]
MITSUBA_INTEGRATORS = ["path", "ptracer"]
SEED_BASE = 2_000_000_000


def scene_dir(scene):
    """The test scene's folder, or the shared scene's (../shared/scenes, not in the repository)."""
    own = os.path.join(ROOT, "tests", "scenes", scene)
    return own if os.path.isdir(own) else os.path.join(os.path.dirname(ROOT), "shared", "scenes", scene)


def ref_facts(scene):
    return json.load(open(os.path.join(scene_dir(scene), "ref.json")))


def scene_xml(scene):
    return os.path.join(scene_dir(scene), ref_facts(scene).get("scene", "scene.xml"))


def defines(scene):
    """The scene parameters the reference was rendered with (its resolution, integrator)."""
    return ref_facts(scene).get("defines", {})


def own_integrator(scene):
    """The type of the scene's own integrator as its reference was rendered: the `integrator`
    define where it has one, else the first <integrator> of its file."""
    if "integrator" in defines(scene):
        return defines(scene)["integrator"]
    m = re.search(r'<integrator\s+type="([^"]+)"', open(scene_xml(scene)).read())
    return m.group(1) if m else None


def run_foton(scene, integrator, seconds, every, out):
    d = os.path.join(out, f"{scene}-{integrator}")
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    target = os.path.join(d, "live.exr")
    own = integrator == "path" and own_integrator(scene) == "path"
    cmd = [FOTON, "render", scene_xml(scene)] + ([] if own else ["--integrator", integrator])
    cmd += ["--spp", "1000000000", "--time-limit", str(seconds), "--write-every", str(every), "-q", "-o", target]
    cmd += [a for k, v in defines(scene).items() for a in ("-D", f"{k}={v}")]
    t0 = time.time()
    proc = subprocess.Popen(cmd)
    last = None
    while True:
        done = proc.poll() is not None
        try:
            m = os.stat(target).st_mtime
        except FileNotFoundError:
            m = None
        if m is not None and m != last:
            last = m
            shutil.copyfile(target, os.path.join(d, f"t{m - t0:08.2f}.exr"))
        if done:
            break
        time.sleep(0.1)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed with {proc.returncode}")
    os.remove(target)
    print(f"foton {integrator} on {scene}: {len(os.listdir(d))} images", flush=True)


def run_mitsuba(scene, integrator, seconds, every, out):
    sys.path.insert(0, os.path.join(ROOT, "bench"))
    import mitsuba_render  # noqa: F401  (sets DRJIT_LIBLLVM_PATH)
    import mitsuba as mi
    import numpy as np
    mi.set_variant("llvm_ad_rgb")
    d = os.path.join(out, f"{scene}-mitsuba_{integrator}")
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    params = {k: v for k, v in defines(scene).items() if k != "integrator"}
    if "integrator" in defines(scene):
        params["integrator"] = integrator
    if integrator == "path" or "integrator" in params:
        sc = mi.load_file(scene_xml(scene), **params)
    elif not scene_dir(scene).startswith(os.path.join(ROOT, "tests")):
        sys.exit(f"{scene}: Mitsuba 3 {integrator} needs its integrator in a define (shared scenes stay unedited)")
    else:
        xml = open(scene_xml(scene)).read()
        block = ('<integrator type="ptracer"><integer name="max_depth" value="16"/>'
                 '<integer name="rr_depth" value="5"/></integrator>')
        xml = re.sub(r"<integrator.*?</integrator>", block, xml, count=1, flags=re.S)
        # In the scene's folder, so that its relative paths hold.
        path = os.path.join(os.path.dirname(scene_xml(scene)), f".convergence-{integrator}.xml")
        open(path, "w").write(xml)
        try:
            sc = mi.load_file(path, **params)
        finally:
            os.remove(path)

    def render(spp, seed):
        t = time.perf_counter()
        img = np.array(mi.render(sc, spp=spp, seed=seed), dtype=np.float64)
        return img, time.perf_counter() - t

    render(4, 0)  # compiles the kernels
    _, t16 = render(16, 0)
    # A power of 4: Mitsuba's ldsampler rounds its count to one.
    spp = 4 ** max(0, round(math.log(max(every * 16 / t16, 1), 4)))
    total, spent, k = None, 0.0, 0
    while spent < seconds:
        k += 1
        img, t = render(spp, SEED_BASE + k)
        total = img if total is None else total + img
        spent += t
        mean = (total / k).astype(np.float32)
        mi.Bitmap(mean[:, :, :3]).write(os.path.join(d, f"t{spent:08.2f}.exr"))
    print(f"mitsuba {integrator} on {scene}: {k} chunks of {spp} spp", flush=True)


def rmse(image, ref):
    out = subprocess.run([FOTON, "compare", image, ref], capture_output=True, text=True, check=True).stdout
    return float(re.search(r"^rmse\s+(\S+)", out, re.M).group(1))


def analyse(out, plot):
    rows = []
    for entry in sorted(os.listdir(out)):
        d = os.path.join(out, entry)
        if not os.path.isdir(d):
            continue
        integrator = next(i for i in [f"mitsuba_{m}" for m in MITSUBA_INTEGRATORS] + FOTON_INTEGRATORS
                          if entry.endswith("-" + i))
        scene = entry[:-len(integrator) - 1]
        ref = os.path.join(scene_dir(scene), "ref.exr")
        for f in sorted(os.listdir(d)):
            t = float(f[1:-4])
            rows.append((scene, integrator, t, rmse(os.path.join(d, f), ref)))
    with open(os.path.join(out, "rmse.csv"), "w", newline="") as f:
        csv.writer(f).writerows([("scene", "integrator", "seconds", "rmse")] + rows)
    by = {}
    for scene, integrator, t, e in rows:
        by.setdefault((scene, integrator), []).append((t, e))
    names = [f"foton {i}" for i in FOTON_INTEGRATORS] + [f"Mitsuba 3 {i}" for i in MITSUBA_INTEGRATORS]
    key = {f"foton {i}": i for i in FOTON_INTEGRATORS} | {f"Mitsuba 3 {i}": f"mitsuba_{i}" for i in MITSUBA_INTEGRATORS}

    def at(series, t):
        later = [p for p in series if p[0] >= t - 1e-9]
        return min(later) if later else None

    def noise(scene):
        facts = ref_facts(scene)
        # The mean of two independent halves has half the RMS difference between them.
        return facts["est_rmse_of_ref"] if "est_rmse_of_ref" in facts else facts["rmse_between_halves"] / 2

    def slope(series, floor):
        pts = [(math.log(t), math.log(e * e - floor * floor)) for t, e in series if t >= 15 and e > floor * 1.05]
        if len(pts) < 3:
            return None
        mx = sum(p[0] for p in pts) / len(pts)
        my = sum(p[1] for p in pts) / len(pts)
        return sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)

    print("| scene | integrator | RMSE at 30 s (s) | RMSE at 120 s (s) | slope of excess MSE |")
    print("|---|---|---:|---:|---:|")
    scenes = sorted({scene for scene, _ in by})
    for scene in scenes:
        for n in names:
            series = sorted(by.get((scene, key[n]), []))
            if not series:
                continue
            cells = []
            for t in (30, 120):
                p = at(series, t)
                cells.append(f"{p[1]:.4g} ({p[0]:.1f})" if p else "–")
            s = slope(series, noise(scene))
            print(f"| {scene} | {n} | {cells[0]} | {cells[1]} | {'–' if s is None else f'{s:.2f}'} |")
    print()
    print("| scene | best foton at 30 s | best Mitsuba 3 at 30 s | ratio | best foton at 120 s | best Mitsuba 3 at 120 s | ratio |")
    print("|---|---|---|---:|---|---|---:|")
    for scene in scenes:
        cells = []
        for t in (30, 120):
            best = {}
            for side in ("foton", "Mitsuba 3"):
                cands = [(at(sorted(by[(scene, key[n])]), t), n) for n in names
                         if n.startswith(side) and (scene, key[n]) in by]
                cands = [(p[1], n) for p, n in cands if p]
                best[side] = min(cands) if cands else None
            f, m = best["foton"], best["Mitsuba 3"]
            if f and m:
                cells += [f"{f[1]} {f[0]:.4g}", f"{m[1]} {m[0]:.4g}", f"{f[0] / m[0]:.2f}"]
            else:
                cells += ["–", "–", "–"]
        print(f"| {scene} | " + " | ".join(cells) + " |")
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        rows_ = math.ceil(len(scenes) / 2)
        fig, axes = plt.subplots(rows_, 2, figsize=(11, 4.25 * rows_), squeeze=False)
        for ax, scene in zip(axes.flat, scenes):
            for n in names:
                series = sorted(by.get((scene, key[n]), []))
                if series:
                    style = "--" if n.startswith("Mitsuba") else "-"
                    ax.loglog([p[0] for p in series], [p[1] for p in series], style, marker=".", label=n)
            ax.axhline(noise(scene), color="grey", lw=0.8, ls=":", label="the reference's own error")
            ax.set_title(scene)
            ax.set_xlabel("seconds (2 cores)")
            ax.set_ylabel("RMSE against the reference")
            ax.grid(True, which="both", lw=0.3)
        axes.flat[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(plot, dpi=90)
        print(f"\nplot: {plot}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["run", "analyse"])
    ap.add_argument("--seconds", type=float, default=120)
    ap.add_argument("--every", type=float, default=7.5)
    ap.add_argument("--scenes", nargs="*", default=SCENES)
    ap.add_argument("--foton", nargs="*", default=FOTON_INTEGRATORS)
    ap.add_argument("--mitsuba", nargs="*", default=MITSUBA_INTEGRATORS)
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "out", "convergence"))
    ap.add_argument("--plot", default=None)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    if a.what == "run":
        for scene in a.scenes:
            for i in a.foton:
                run_foton(scene, i, a.seconds, a.every, a.out)
            for i in a.mitsuba:
                run_mitsuba(scene, i, a.seconds, a.every, a.out)
    else:
        analyse(a.out, a.plot)


if __name__ == "__main__":
    main()
