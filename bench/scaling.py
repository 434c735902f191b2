#!/usr/bin/env python3
"""Thread scaling and memory over passes of foton's renders.

Usage (after cargo build --release):
  python3 bench/scaling.py threads   # each render on 1 and on 2 threads: speed-up, same image?
  python3 bench/scaling.py memory    # peak RSS of sppm and pmpasses runs of 10 and 1000 passes

Times are the render's own ("rendered N spp in X s", loading left out); the images of the two
thread counts are compared with `foton compare` (RMSE 0 when bitwise the same). Peak RSS is
the child's ru_maxrss from wait4.
"""
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FOTON = os.path.join(ROOT, "target", "release", "foton")
OUT = os.path.join(ROOT, "bench", "out", "scaling")

RENDERS = [
    ("path", "mirror-caustic", 256, []),
    ("path", "cornell-spheres", 256, []),
    ("photonmapper", "cornell-spheres", 4, []),
    ("sppm", "cornell-spheres", 32, []),
    ("pmpasses", "cornell-spheres", 32, []),
]


def render(integrator, scene, spp, params, threads, out):
    cmd = [FOTON, "render", os.path.join(ROOT, "tests", "scenes", scene, "scene.xml"), "--integrator",
           integrator, "--spp", str(spp), "--seed", "1", "-o", out]
    cmd += [x for p in params for x in ("-p", p)]
    if threads:
        cmd += ["-t", str(threads)]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    if status != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{err}")
    secs = float(re.search(r"^rendered \d+ spp in ([0-9.]+) s", err, re.M).group(1))
    return secs, usage.ru_maxrss


def threads():
    print("| integrator | scene | spp | 1 thread s | 2 threads s | speed-up | images |")
    print("|---|---|---:|---:|---:|---:|---|")
    for integrator, scene, spp, params in RENDERS:
        files = [os.path.join(OUT, f"{scene}-{integrator}-t{t}.exr") for t in (1, 2)]
        t1, _ = render(integrator, scene, spp, params, 1, files[0])
        t2, _ = render(integrator, scene, spp, params, 2, files[1])
        cmp = subprocess.run([FOTON, "compare", *files], capture_output=True, text=True, check=True).stdout
        same = float(re.search(r"^rmse\s+(\S+)", cmp, re.M).group(1)) == 0.0
        print(f"| {integrator} | {scene} | {spp} | {t1:.2f} | {t2:.2f} | {t1 / t2:.2f} | "
              f"{'the same' if same else 'DIFFERENT'} |", flush=True)


def memory():
    print("| integrator | scene | passes | render s | peak RSS MiB |")
    print("|---|---|---:|---:|---:|")
    for integrator in ("sppm", "pmpasses"):
        for passes in (10, 1000):
            out = os.path.join(OUT, f"memory-{integrator}-{passes}.exr")
            secs, rss = render(integrator, "cornell-spheres", passes, ["photon_count=50000"], None, out)
            print(f"| {integrator} | cornell-spheres | {passes} | {secs:.1f} | {rss / 1024:.1f} |", flush=True)


def main():
    os.makedirs(OUT, exist_ok=True)
    what = sys.argv[1] if len(sys.argv) > 1 else ""
    if what == "threads":
        threads()
    elif what == "memory":
        memory()
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
