#!/usr/bin/env python3
"""Thread scaling and memory over passes of foton's renders.

Usage (after cargo build --release):
  python3 bench/scaling.py threads [REPEATS] [INTEGRATOR ...]  # each render (or those of these
                                             # integrators) on 1 and 2 threads: speed-up, same image?
  python3 bench/scaling.py idle [REPEATS] [INTEGRATOR ...]  # the share of the two CPUs left idle
                                             # during each render on 2 threads (needs `perf`)
  python3 bench/scaling.py memory    # RSS of sppm and pmpasses runs of 10 and 1000 passes (~13 min)

Times are the render's own ("rendered N spp in X s", loading left out), from REPEATS (default 3)
runs taken by turns on 1 and 2 threads: the least of each (on a shared VM whose hypervisor
steals time, the least is the least disturbed) and the median of the speed-ups of the pairs
run one after the other. The images of the two thread counts are compared with
`foton compare` (RMSE 0 when bitwise the same). The idle share is what `perf record -a`
samples in the kernel's idle task (`swapper`) from 0.5 s after a render starts to 0.5 s before
it ends (the loading and the writing left out): the time one thread waited for the other,
which the code decides (and time the hypervisor took from one of the two virtual CPUs while
the other waited). The memory is what `foton render` prints at its end: the resident set
after the last pass and its peak. FOTON=path runs another build of foton.
"""
import math
import os
import re
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FOTON = os.environ.get("FOTON", os.path.join(ROOT, "target", "release", "foton"))
OUT = os.path.join(ROOT, "bench", "out", "scaling")

RENDERS = [
    ("path", "mirror-caustic", 256, []),
    ("path", "cornell-spheres", 256, []),
    ("photonmapper", "cornell-spheres", 4, []),
    ("sppm", "cornell-spheres", 32, []),
    ("pmpasses", "cornell-spheres", 32, []),
]


last_steal = 0.0


def cpu_ticks():
    """The machine's CPU time so far (/proc/stat's cpu line: user ... steal)."""
    with open("/proc/stat") as f:
        return [int(x) for x in f.readline().split()[1:]]


def render(integrator, scene, spp, params, threads, out):
    cmd = [FOTON, "render", os.path.join(ROOT, "tests", "scenes", scene, "scene.xml"), "--integrator",
           integrator, "--spp", str(spp), "--seed", "1", "-o", out]
    cmd += [x for p in params for x in ("-p", p)]
    if threads:
        cmd += ["-t", str(threads)]
    before = cpu_ticks()
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    after = cpu_ticks()
    global last_steal
    # The share of the machine's CPU time that the hypervisor took while the render ran.
    last_steal = (after[7] - before[7]) / max(1, sum(after[:8]) - sum(before[:8]))
    if status != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{err}")
    secs = float(re.search(r"^rendered \d+ spp in ([0-9.]+) s", err, re.M).group(1))
    rss = re.search(r"^memory: ([0-9.]+) MiB resident after the last pass, at most ([0-9.]+) MiB", err, re.M)
    return secs, (float(rss.group(1)), float(rss.group(2)))


def threads(repeats, only):
    print(f"| integrator | scene | spp | 1 thread s (least of {repeats}) | 2 threads s | speed-up "
          "| median speed-up of the pairs | images | CPU stolen in the least runs |")
    print("|---|---|---:|---:|---:|---:|---:|---|---|")
    for integrator, scene, spp, params in RENDERS:
        if only and integrator not in only:
            continue
        files = [os.path.join(OUT, f"{scene}-{integrator}-t{t}.exr") for t in (1, 2)]
        (t1, s1), (t2, s2) = (math.inf, 0.0), (math.inf, 0.0)
        pairs = []
        for _ in range(repeats):
            a = render(integrator, scene, spp, params, 1, files[0])[0]
            (t1, s1) = min((t1, s1), (a, last_steal))
            b = render(integrator, scene, spp, params, 2, files[1])[0]
            (t2, s2) = min((t2, s2), (b, last_steal))
            pairs.append(a / b)
        cmp = subprocess.run([FOTON, "compare", *files], capture_output=True, text=True, check=True).stdout
        same = float(re.search(r"^rmse\s+(\S+)", cmp, re.M).group(1)) == 0.0
        print(f"| {integrator} | {scene} | {spp} | {t1:.2f} | {t2:.2f} | {t1 / t2:.2f} | {statistics.median(pairs):.2f} | "
              f"{'the same' if same else 'DIFFERENT'} | {100 * s1:.0f} %, {100 * s2:.0f} % |", flush=True)


def idle(repeats, only):
    print(f"| integrator | scene | spp | idle share of the 2 CPUs, {repeats} runs |")
    print("|---|---|---:|---|")
    data = os.path.join(OUT, "idle.data")
    for integrator, scene, spp, params in RENDERS:
        if only and integrator not in only:
            continue
        shares = []
        for _ in range(repeats):
            cmd = ["perf", "record", "-q", "-a", "-F", "999", "-e", "cpu-clock", "-o", data, "--", FOTON, "render",
                   os.path.join(ROOT, "tests", "scenes", scene, "scene.xml"), "--integrator", integrator, "--spp",
                   str(spp), "--seed", "1", "-t", "2", "-q", "-o", os.path.join(OUT, "idle.exr")]
            cmd += [x for p in params for x in ("-p", p)]
            subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
            samples = subprocess.run(["perf", "script", "-i", data, "-F", "comm,time"], capture_output=True,
                                     text=True, check=True).stdout.split("\n")
            samples = [(c, float(t.rstrip(":"))) for c, t in (line.split()[-2:] for line in samples if line.strip())]
            start, end = samples[0][1] + 0.5, samples[-1][1] - 0.5
            inside = [c for c, t in samples if start < t < end]
            shares.append(100 * sum(c == "swapper" for c in inside) / max(1, len(inside)))
        print(f"| {integrator} | {scene} | {spp} | {', '.join(f'{x:.1f} %' for x in shares)} |", flush=True)


def memory():
    print("| integrator | scene | photons per pass | passes | render s | RSS after the last pass, MiB "
          "| peak RSS, MiB |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for photons in (50000, 250000):
        for integrator in ("sppm", "pmpasses"):
            for passes in (10, 1000):
                out = os.path.join(OUT, f"memory-{integrator}-{photons}-{passes}.exr")
                secs, rss = render(integrator, "cornell-spheres", passes, [f"photon_count={photons}"], None, out)
                print(f"| {integrator} | cornell-spheres | {photons} | {passes} | {secs:.1f} | {rss[0]:.1f} "
                      f"| {rss[1]:.1f} |", flush=True)


def main():
    os.makedirs(OUT, exist_ok=True)
    what = sys.argv[1] if len(sys.argv) > 1 else ""
    if what == "threads":
        threads(int(sys.argv[2]) if len(sys.argv) > 2 else 3, sys.argv[3:])
    elif what == "idle":
        idle(int(sys.argv[2]) if len(sys.argv) > 2 else 3, sys.argv[3:])
    elif what == "memory":
        memory()
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
