"""Embree 4 (embreex) on the mesh and rays that foton's `big_mesh` example traced, one core.

    bash bench/setup_embree.sh && cargo build --release --example big_mesh
    taskset -c 0 target/release/examples/big_mesh 1000000 bench/out/big-mesh-1m
    taskset -c 0 bench/.venv-embree/bin/python bench/embree_rays.py bench/out/big-mesh-1m

Prints Embree's build time and ray rate (closest hits, one ray at a time through
rtcIntersect1, as foton's example traces them; the best of three runs), and how many of
the rays both find at the same distance (relative difference below 1e-4) or both miss.
"""

import os
import sys
import time

import numpy as np
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh


def main():
    d = sys.argv[1]
    raw = lambda name, dtype: np.fromfile(os.path.join(d, name), dtype=dtype)  # noqa: E731
    vertices = raw("vertices.f32", "<f4").reshape(-1, 3)
    triangles = raw("triangles.u32", "<u4").reshape(-1, 3)
    rays = raw("rays.f32", "<f4").reshape(-1, 6)
    foton_t = raw("hits.f32", "<f4")
    origins, directions = np.ascontiguousarray(rays[:, :3]), np.ascontiguousarray(rays[:, 3:])
    t = time.perf_counter()
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, vertices, triangles)
    # The first query commits the scene, which builds the BVH.
    scene.run(origins[:1], directions[:1])
    build = time.perf_counter() - t
    # The best of three runs over the same rays, as foton's example takes.
    secs = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        result = scene.run(origins, directions, output=1)
        secs = min(secs, time.perf_counter() - t)
    embree_t = np.where(result["geomID"] >= 0, result["tfar"], np.inf).astype(np.float32)
    both_miss = np.isinf(embree_t) & np.isinf(foton_t)
    both_hit = np.isfinite(embree_t) & np.isfinite(foton_t)
    with np.errstate(invalid="ignore"):
        same = both_hit & (np.abs(embree_t - foton_t) <= 1e-4 * np.maximum(1.0, np.abs(foton_t)))
    n = len(rays)
    print(f"Embree: {len(triangles)} triangles, BVH built in {build:.2f} s; {n} rays in {secs:.2f} s "
          f"({n / secs / 1e6:.2f} Mrays/s), {int(np.isfinite(embree_t).sum())} hits")
    print(f"agreement with foton: {int(same.sum() + both_miss.sum())} of {n} rays "
          f"({int(same.sum())} same hits, {int(both_miss.sum())} both miss)")


if __name__ == "__main__":
    main()
