"""Renders cornell-spheres with three integrators for growing time budgets, compares each image
with the scene's reference and plots the RMSE against time on log-log axes.

    bash python/setup.sh && python/.venv/bin/pip install matplotlib
    python/.venv/bin/python python/examples/rmse_against_time.py [OUT.png]
"""

import json
import os
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import foton  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENE = os.path.join(ROOT, "tests", "scenes", "cornell-spheres")
BUDGETS = [1, 2, 4, 8, 16]  # seconds


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "docs", "python-rmse-against-time.png")
    scene = foton.load(os.path.join(SCENE, "scene.xml"))
    reference = foton.read_image(os.path.join(SCENE, "ref.exr"))
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for integrator in ("path", "sppm", "vcm"):
        times, errors = [], []
        for budget in BUDGETS:
            t0 = time.perf_counter()
            # A sample count no budget reaches: the time limit ends the render.
            image = scene.render(integrator=integrator, spp=1_000_000, seed=1, time_limit=budget)
            times.append(time.perf_counter() - t0)
            errors.append(foton.compare(image, reference)["rmse"])
            print(f"{integrator:5s} {times[-1]:6.2f} s  RMSE {errors[-1]:.5f}", flush=True)
        ax.loglog(times, errors, "o-", label=integrator)
    # The reference has noise of its own, which every RMSE above includes.
    with open(os.path.join(SCENE, "ref.json")) as f:
        own = json.load(f)["est_rmse_of_ref"]
    ax.axhline(own, color="grey", linestyle=":", label="the reference's own error")
    ax.set_xlabel("render time (s, 2 cores)")
    ax.set_ylabel("RMSE against the reference")
    ax.set_title("cornell-spheres from Python")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
