"""Passes per second of foton.ray.render on a local Ray cluster of 1 and 2 workers (one CPU
and one render thread each), against one local render on as many threads.

    bash python/setup.sh && python/.venv/bin/python python/bench/ray_workers.py [PASSES] [CHUNK]

Each figure is the least of three runs (the VM's noise); Ray's start is left out, the
scene's loading in every task is counted.
"""

import os
import sys
import time

import numpy as np
import ray

import foton
import foton.ray

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENE = os.path.join(ROOT, "tests", "scenes", "cornell-spheres", "scene.xml")
SETTINGS = {"integrator": "pmpasses", "seed": 1}


def least(f, runs=3):
    best, out = float("inf"), None
    for _ in range(runs):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def main():
    passes = int(sys.argv[1]) if len(sys.argv) > 1 else 32
    chunk = int(sys.argv[2]) if len(sys.argv) > 2 else 4
    scene = foton.load(SCENE)
    print(f"cornell-spheres, pmpasses (250 000 photons per pass), {passes} passes, chunks of {chunk}")
    print("| run | workers or threads | s (least of 3) | passes/s | image |")
    print("|---|---:|---:|---:|---|")
    reference = None
    for n in (1, 2):
        secs, image = least(lambda: scene.render(spp=passes, threads=n, **SETTINGS))
        reference = image if reference is None else reference
        print(f"| local `Scene.render` | {n} | {secs:.2f} | {passes / secs:.2f} | "
              f"{'the same' if np.array_equal(image, reference) else 'DIFFERENT'} |", flush=True)
    for n in (1, 2):
        ray.init(num_cpus=n, include_dashboard=False, log_to_driver=False, configure_logging=False)
        secs, image = least(lambda: foton.ray.render(SCENE, passes=passes, chunk=chunk, threads=1, **SETTINGS))
        ray.shutdown()
        print(f"| `foton.ray.render` | {n} | {secs:.2f} | {passes / secs:.2f} | "
              f"{'the same' if np.array_equal(image, reference) else 'DIFFERENT'} |", flush=True)


if __name__ == "__main__":
    main()
