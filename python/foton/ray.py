"""Independent passes rendered on many machines with Ray.

    import ray, foton.ray
    ray.init()                          # or ray.init(address="auto") on a cluster
    image = foton.ray.render("scene.xml", passes=256, chunk=16, integrator="pmpasses")

The passes 1..passes are cut into ranges of ``chunk`` passes; each range is a Ray task that
loads the scene and renders its passes with foton's Rust core, returning their exact sums
(the EXR that ``foton render --passes A..B`` writes). The sums are merged as ``foton merge``
merges them, so the image is bitwise that of one local run of the same passes, whatever
the chunks and wherever they ran. A task whose worker dies is run again by Ray
(``max_retries``); a pass depends only on (seed, pass), so the rerun gives the same sums.

Every worker reads ``scene_path`` and the files the scene refers to: on one machine that is
the local file; on a cluster, a shared file system or Ray's ``runtime_env`` ("working_dir")
ships them (``docs/ray.md``).
"""

from __future__ import annotations

import os
import tempfile
from typing import Callable, List, Mapping, Optional, Tuple

import numpy as np

import foton


def ranges(passes: int, chunk: int) -> List[Tuple[int, int]]:
    """Passes 1..``passes`` as ranges (first, last) of at most ``chunk`` passes."""
    if passes < 1 or chunk < 1:
        raise ValueError(f"passes and chunk must be at least 1 (not {passes} and {chunk})")
    return [(a, min(a + chunk - 1, passes)) for a in range(1, passes + 1, chunk)]


def render_range(
    scene_path: str,
    first: int,
    last: int,
    integrator: Optional[str],
    seed: Optional[int],
    defines: Mapping[str, object],
    threads: int,
    params: Mapping[str, object],
) -> bytes:
    """Renders passes ``first``..``last`` of the scene and returns their EXR (exact sums)."""
    scene = foton.load(scene_path, **defines)
    with tempfile.TemporaryDirectory(prefix="foton-ray-") as d:
        part = os.path.join(d, "part.exr")
        scene.render(integrator=integrator, passes=(first, last), seed=seed, threads=threads, state=part, **params)
        with open(part, "rb") as f:
            return f.read()


def render(
    scene_path: foton.PathLike,
    passes: int,
    chunk: int = 8,
    integrator: Optional[str] = None,
    seed: Optional[int] = None,
    defines: Optional[Mapping[str, object]] = None,
    threads: int = 1,
    max_retries: int = 3,
    output: Optional[foton.PathLike] = None,
    progress: Optional[Callable[[int, int], object]] = None,
    **params: object,
) -> np.ndarray:
    """Renders passes 1..``passes`` of an integrator with independent passes (``pmpasses``,
    ``bdpt``, ``vcm``) as Ray tasks of ``chunk`` passes and returns the merged image
    ((height, width, 3) float32), bitwise what ``Scene.render(passes=(1, passes))`` gives.

    integrator, seed, defines, params: as for :func:`foton.load` and ``Scene.render``.
    threads: threads each task renders on, and the CPUs it asks Ray for.
    max_retries: how often Ray runs a task again whose worker died.
    output: an EXR to write the merged passes' sums to (``foton merge`` takes it further).
    progress: called as ``progress(done, total)`` in passes as ranges come back.

    Starts a local Ray (``ray.init()``) when none is running.
    """
    import ray

    scene_path = os.fspath(scene_path)
    defines = dict(defines or {})
    # Refuse a request the tasks would refuse (passes of an integrator whose passes depend on
    # each other, an unknown parameter) before sending any.
    local = foton.load(scene_path, **defines)
    local._native.check(integrator, (1, passes), [(k, foton._text(v)) for k, v in params.items()])
    if not ray.is_initialized():
        ray.init()
    task = ray.remote(render_range).options(num_cpus=threads, max_retries=max_retries, retry_exceptions=False)
    pending = {
        task.remote(scene_path, a, b, integrator, seed, defines, threads, params): (a, b) for a, b in ranges(passes, chunk)
    }
    parts, done = [], 0
    with tempfile.TemporaryDirectory(prefix="foton-ray-") as d:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            a, b = pending.pop(ready[0])
            path = os.path.join(d, f"passes-{a}-{b}.exr")
            with open(path, "wb") as f:
                f.write(ray.get(ready[0]))
            parts.append(path)
            done += b - a + 1
            if progress is not None:
                progress(done, passes)
        image, _held = foton.merge(parts, output)
    return image
