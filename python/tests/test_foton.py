"""The Python module against the command line: the same images bitwise, the same errors with
where they are, progress, Ctrl-C and the passes that merge."""

import os
import re
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import foton

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENES = os.path.join(ROOT, "tests", "scenes")
FOTON = os.path.join(ROOT, "target", "release", "foton")


def scene_path(name):
    return os.path.join(SCENES, name, "scene.xml")


def cli_render(tmp_path, scene, *args):
    """The CLI's image of `scene` with `args`, as an array."""
    out = tmp_path / "cli.pfm"
    subprocess.run([FOTON, "render", "-q", scene, "-o", str(out), *args], check=True)
    return foton.read_image(out)


@pytest.mark.parametrize(
    "integrator,spp,params",
    [
        ("path", 4, {}),
        ("sppm", 2, {"photon_count": 20000}),
        ("vcm", 2, {}),
        ("pmpasses", 2, {"photon_count": 20000, "alpha": 0.6}),
    ],
)
def test_an_image_from_python_is_bitwise_the_command_lines(tmp_path, integrator, spp, params):
    scene = foton.load(scene_path("cornell-spheres"))
    image = scene.render(integrator=integrator, spp=spp, seed=3, **params)
    args = ["--integrator", integrator, "--spp", str(spp), "--seed", "3"]
    for k, v in params.items():
        args += ["-p", f"{k}={foton._text(v)}"]
    cli = cli_render(tmp_path, scene_path("cornell-spheres"), *args)
    assert image.shape == (256, 256, 3) and image.dtype == np.float32
    assert np.array_equal(image, cli), f"{integrator}: largest difference {np.abs(image - cli).max()}"


def test_the_scenes_own_integrator_and_defines(tmp_path):
    text = open(scene_path("furnace")).read()
    text = text.replace('<integer name="sample_count" value="64"/>', '<integer name="sample_count" value="$spp"/>')
    text = text.replace("<scene version=\"3.0.0\">", "<scene version=\"3.0.0\">\n<default name=\"spp\" value=\"64\"/>")
    (tmp_path / "defined.xml").write_text(text)
    assert "; 64 spp," in foton.load(tmp_path / "defined.xml").info()
    assert "; 3 spp," in foton.load(tmp_path / "defined.xml", spp=3).info()
    scene = foton.load(scene_path("furnace"))
    assert scene.integrator == "path"
    assert scene.size == (256, 256)
    image = scene.render(spp=2, seed=1, threads=1)
    assert np.array_equal(image, cli_render(tmp_path, scene_path("furnace"), "--spp", "2", "--seed", "1", "-t", "1"))
    # The furnace's radiance is 5 (1 − 0.8^D) for D segments: a parameter reaches the integrator.
    shallow = scene.render(spp=2, seed=1, max_depth=2)
    assert abs(float(shallow.mean()) - 5 * (1 - 0.8**2)) < 0.02


def test_the_same_render_is_the_same_image_on_any_thread_count():
    scene = foton.load(scene_path("cornell-diffuse"))
    one = scene.render(integrator="sppm", spp=2, seed=5, threads=1, photon_count=20000)
    two = scene.render(integrator="sppm", spp=2, seed=5, threads=2, photon_count=20000)
    assert np.array_equal(one, two)


def test_loader_errors_say_where_they_are(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text('<scene version="3.0.0">\n  <shape type="sphere">\n    <float name="radius" value="x"/>\n  </shape>\n</scene>\n')
    with pytest.raises(foton.SceneError) as e:
        foton.load(bad)
    assert (e.value.file, e.value.line) == (str(bad), 3) and e.value.column >= 1
    assert "cannot parse 'x'" in str(e.value)
    with pytest.raises(foton.SceneError) as e:
        foton.load(tmp_path / "missing.xml")
    assert "missing.xml" in str(e.value)
    truncated = tmp_path / "truncated.xml"
    truncated.write_text('<scene version="3.0.0"><shape type="sphere">')
    with pytest.raises(foton.SceneError) as e:
        foton.load(truncated)
    assert e.value.file == str(truncated) and e.value.line == 1


def test_render_requests_foton_cannot_take_are_refused():
    scene = foton.load(scene_path("cornell-diffuse"))
    for kwargs, says in [
        ({"integrator": "pathx"}, "unknown integrator 'pathx'"),
        ({"integrator": "path", "passes": (1, 2)}, "independent"),
        ({"integrator": "vcm", "passes": (2, 1)}, "1 ≤ A ≤ B"),
        ({"spp": 0}, "at least 1"),
        ({"max_dpth": 3}, "max_dpth"),
        ({"time_limit": -1.0}, "time limit"),
    ]:
        with pytest.raises(foton.SceneError, match=says):
            scene.render(**kwargs)
    with pytest.raises(TypeError):
        scene.render(max_depth=[3])
    # An unknown parameter is an error in the scene's integrator element, with its place.
    with pytest.raises(foton.SceneError) as e:
        scene.render(integrator="sppm", photon_cnt=5)
    assert e.value.file is not None and e.value.line is not None


def test_compare_gives_the_command_lines_measures(tmp_path):
    scene = foton.load(scene_path("cornell-diffuse"))
    image = scene.render(spp=2, seed=1)
    ref = os.path.join(SCENES, "cornell-diffuse", "ref.exr")
    foton.write_image(tmp_path / "a.exr", image)
    out = subprocess.run([FOTON, "compare", str(tmp_path / "a.exr"), ref], capture_output=True, text=True, check=True)
    cli = {k: float(v) for k, v in (line.split() for line in out.stdout.splitlines())}
    ours = foton.compare(image, ref)
    assert set(ours) == set(cli)
    for k in cli:
        assert abs(ours[k] - cli[k]) <= 1e-6 * max(1.0, abs(cli[k])), k
    assert foton.compare(ref, ref)["rmse"] == 0.0
    with pytest.raises(ValueError):
        foton.compare(image, image[:10])


def test_info_is_what_foton_info_prints():
    path = scene_path("cornell-spheres")
    out = subprocess.run([FOTON, "info", path], capture_output=True, text=True, check=True)
    assert foton.load(path).info() == out.stdout


def test_progress_is_reported_and_a_failing_callback_stops_the_render():
    scene = foton.load(scene_path("cornell-diffuse"))
    seen = []
    scene.render(integrator="pmpasses", spp=4, seed=1, photon_count=5000, progress=lambda d, t: seen.append((d, t)))
    assert seen and seen[-1] == (4, 4) and all(t == 4 for _, t in seen)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)

    def fail(done, total):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        scene.render(integrator="pmpasses", spp=1000, seed=1, photon_count=5000, progress=fail)


def test_the_gil_is_released_while_rendering():
    scene = foton.load(scene_path("cornell-diffuse"))
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(1)
            time.sleep(0.01)

    t = threading.Thread(target=tick)
    t.start()
    start = time.perf_counter()
    scene.render(integrator="path", spp=16, seed=1)
    elapsed = time.perf_counter() - start
    stop.set()
    t.join()
    # A thread that held the GIL for the whole render would leave the ticker about one tick.
    assert len(ticks) >= 0.25 * elapsed / 0.01, (len(ticks), elapsed)


def test_ctrl_c_returns_the_finished_passes():
    scene = foton.load(scene_path("cornell-diffuse"))
    sent = []

    def interrupt_after_two(done, total):
        # The callback sees the passes finished since its last call, which may be several.
        if done >= 2 and not sent:
            sent.append(done)
            os.kill(os.getpid(), signal.SIGINT)

    # A Python started with SIGINT ignored (as a background job of a non-interactive shell
    # starts it) keeps ignoring it: give it Python's usual handler for this test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.warns(UserWarning, match="interrupted") as w:
            image = scene.render(
                integrator="pmpasses", spp=10000, seed=1, photon_count=5000, progress=interrupt_after_two
            )
    finally:
        signal.signal(signal.SIGINT, previous)
    kept = int(re.search(r"holds the (\d+) passes", str(w[0].message)).group(1))
    assert sent[0] <= kept < 10000
    # Those passes are exactly a render of that many passes.
    assert np.array_equal(image, scene.render(integrator="pmpasses", spp=kept, seed=1, photon_count=5000))


def test_parts_rendered_apart_merge_into_one_run(tmp_path):
    scene = foton.load(scene_path("cornell-diffuse"))
    kw = {"integrator": "vcm", "seed": 2}
    whole = scene.render(spp=3, **kw)
    scene.render(passes=(1, 1), state=tmp_path / "a.exr", **kw)
    scene.render(passes=(2, 3), state=tmp_path / "b.exr", **kw)
    merged, held = foton.merge([tmp_path / "b.exr", tmp_path / "a.exr"], tmp_path / "m.exr")
    assert np.array_equal(merged, whole) and held == "1..3"
    cli = tmp_path / "cli.exr"
    subprocess.run([FOTON, "merge", str(tmp_path / "a.exr"), str(tmp_path / "b.exr"), "-o", str(cli)], check=True)
    assert np.array_equal(foton.read_image(cli), whole)
