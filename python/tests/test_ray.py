"""Passes rendered as Ray tasks on a local cluster that the tests start: the merged image is
bitwise one local run, also when a worker is killed in the middle of its range."""

import os
import signal
import threading
import time

import numpy as np
import pytest
import ray

import foton
import foton.ray

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENE = os.path.join(ROOT, "tests", "scenes", "cornell-diffuse", "scene.xml")
SETTINGS = {"integrator": "pmpasses", "seed": 4, "photon_count": 40000}


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def local():
    """Passes 1..16 in one local run."""
    return foton.load(SCENE).render(spp=16, threads=1, **SETTINGS)


def test_ranges_cover_the_passes_once():
    assert foton.ray.ranges(7, 3) == [(1, 3), (4, 6), (7, 7)]
    assert foton.ray.ranges(2, 8) == [(1, 2)]
    with pytest.raises(ValueError):
        foton.ray.ranges(0, 1)


def test_passes_on_ray_merge_into_one_local_run(cluster, local, tmp_path):
    seen = []
    image = foton.ray.render(
        SCENE, passes=16, chunk=6, output=tmp_path / "all.exr", progress=lambda d, t: seen.append((d, t)), **SETTINGS
    )
    assert np.array_equal(image, local)
    assert seen[-1] == (16, 16) and len(seen) == 3
    # The merged sums merge on: with nothing more they give the same image.
    again, held = foton.merge([tmp_path / "all.exr"])
    assert np.array_equal(again, local) and held == "1..16"


def ray_task_pids(name):
    """The processes now running a Ray task of function `name` (Ray titles them ray::NAME)."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    title = f.read().split(b"\0")[0]
            except OSError:
                continue
            if title.startswith(f"ray::{name}".encode()):
                pids.append(int(entry))
    return pids


def test_a_worker_killed_mid_run_has_its_range_rendered_again(cluster, local):
    killed = []

    def kill_one():
        deadline = time.time() + 60
        while time.time() < deadline and not killed:
            pids = ray_task_pids("render_range")
            if pids:
                # Let it get into its passes (a range takes about a second), then kill it
                # without warning, if it is still rendering.
                time.sleep(0.3)
                if pids[0] not in ray_task_pids("render_range"):
                    continue
                try:
                    os.kill(pids[0], signal.SIGKILL)
                    killed.append(pids[0])
                except ProcessLookupError:
                    continue
            time.sleep(0.02)

    killer = threading.Thread(target=kill_one)
    killer.start()
    image = foton.ray.render(SCENE, passes=16, chunk=8, **SETTINGS)
    killer.join()
    assert killed, "no task was seen running to be killed"
    assert np.array_equal(image, local)


def test_an_integrator_whose_passes_depend_on_each_other_is_refused(cluster):
    with pytest.raises(foton.SceneError, match="independent"):
        foton.ray.render(SCENE, passes=4, integrator="sppm")
    with pytest.raises(foton.SceneError, match="independent"):
        foton.ray.render(SCENE, passes=4)
