#!/usr/bin/env python3
"""Time foton's `path` integrator against Mitsuba 3 (`llvm_ad_rgb`) on the shared test scenes.

Usage (from anywhere; paths are resolved against the repository root):
  bench/.venv/bin/python bench/compare_mitsuba.py [--spp 64] [--repeats 3]
      [--scenes cornell-diffuse cornell-spheres ...] [--out bench/out] [--threads N]
  (or: bash bench/run_mitsuba_comparison.sh [same options], which also sets up and builds)

For every scene and repeat, foton and then Mitsuba render it, one after the other (never at the
same time), at the same spp and resolution, with all cores (or --threads N for both).

  foton s        wall clock of the whole `foton render SCENE --spp N -q -o OUT.exr` process
                 (start-up, scene load, BVH build, render, EXR write), median of the repeats.
  Mitsuba 1st s  `render_s` printed by bench/mitsuba_render.py: the first mi.render() call only
                 (includes Dr.Jit's trace + JIT compile, or a kernel-cache lookup), no Python
                 start-up or scene load; median of the repeats.
  Mitsuba 2nd s  `render2_s` (--second): a second render in the same process, kernels cached.
  Mitsuba proc s wall clock of the whole mitsuba_render.py process, for context only.
  ratio          Mitsuba render time / foton wall time; > 1 means foton is faster.
  RMSE           `foton compare IMG ref.exr` (rmse line) of the image from the last repeat.

The scene's own integrator is used for both renderers (every scene here uses `path`, with its
max_depth); the script checks that and refuses scenes whose integrator is something else.
The table goes to stdout and to OUT/mitsuba_comparison.md; raw per-run data to
OUT/mitsuba_comparison.json.
"""
import argparse
import datetime
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

BENCH = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(BENCH)
SCENES_DIR = os.path.normpath(os.path.join(ROOT, "..", "shared", "scenes"))
VENV_PY = os.path.join(BENCH, ".venv", "bin", "python")
FOTON = os.path.join(ROOT, "target", "release", "foton")
MI_RENDER = os.path.join(BENCH, "mitsuba_render.py")
ENV_FILE = os.path.join(BENCH, "mitsuba_env.sh")

# name -> (scene path relative to SCENES_DIR, defines)
SCENES = {
    "cornell-diffuse": ("cornell-diffuse/scene.xml", []),
    "cornell-spheres": ("cornell-spheres/scene.xml", []),
    "bitterli-cornell-box": ("bitterli-cornell-box/scene_v3.xml", ["resx=256", "resy=256"]),
    "mitsuba-cbox": ("mitsuba-cbox/cbox.xml", []),
}


class BenchError(Exception):
    pass


def die(msg):
    print(f"compare_mitsuba: error: {msg}", file=sys.stderr)
    sys.exit(2)


def run(cmd, env=None, what=None):
    """Run cmd, return (stdout, wall seconds). Raise BenchError with stderr on failure."""
    t0 = time.perf_counter()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        tail = "\n".join((p.stderr or p.stdout).strip().splitlines()[-15:])
        raise BenchError(f"{what or cmd[0]} failed (exit {p.returncode}):\n  $ "
                         + " ".join(cmd) + "\n" + tail)
    return p.stdout, wall


def check_prereqs():
    if not os.path.isfile(VENV_PY) or not os.access(VENV_PY, os.X_OK):
        die(f"Mitsuba venv not found ({VENV_PY}).\n  Run: bash bench/setup_mitsuba.sh")
    p = subprocess.run([VENV_PY, "-c", "import mitsuba, drjit"], capture_output=True, text=True)
    if p.returncode != 0:
        die(f"the venv {VENV_PY} cannot import mitsuba/drjit:\n{p.stderr.strip()}\n"
            "  Run: bash bench/setup_mitsuba.sh")
    if not os.path.isfile(FOTON) or not os.access(FOTON, os.X_OK):
        die(f"foton binary not found ({FOTON}).\n  Build it: cargo build --release "
            "(or use bench/run_mitsuba_comparison.sh)")
    if not os.path.isfile(MI_RENDER):
        die(f"{MI_RENDER} is missing")
    if not os.path.isdir(SCENES_DIR):
        die(f"scene directory not found: {SCENES_DIR}")


def mitsuba_env():
    env = dict(os.environ)
    if "DRJIT_LIBLLVM_PATH" not in env and os.path.isfile(ENV_FILE):
        m = re.search(r'DRJIT_LIBLLVM_PATH="?([^"\n]+)"?', open(ENV_FILE).read())
        if m and os.path.exists(m.group(1)):
            env["DRJIT_LIBLLVM_PATH"] = m.group(1)
    return env


def scene_integrator(path, defines):
    """The integrator type of a Mitsuba XML scene, with <default>/-D substitution."""
    root = ET.parse(path).getroot()
    vals = {d.get("name"): d.get("value") for d in root.iter("default")}
    vals.update(dict(d.split("=", 1) for d in defines))
    integ = root.find("integrator")
    if integ is None:
        return "path (none given; Mitsuba default)"
    t = integ.get("type", "")
    return re.sub(r"\$(\w+)", lambda m: vals.get(m.group(1), m.group(0)), t)


def machine_info():
    model = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "cpu": model, "kernel": platform.release()}


def versions(env, foton_bin):
    v = {}
    v["foton"] = subprocess.run([foton_bin, "--version"], capture_output=True,
                                text=True).stdout.strip()
    try:
        rev = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--", "src"],
                               capture_output=True, text=True).stdout.strip()
        mtime = datetime.datetime.fromtimestamp(os.path.getmtime(FOTON)).isoformat(
            sep=" ", timespec="seconds")
        v["foton"] += f" (git {rev}{', src/ has uncommitted changes' if dirty else ''}; binary built {mtime})"
    except Exception:
        pass
    out = subprocess.run([VENV_PY, "-c",
                          "import mitsuba, drjit; print(mitsuba.__version__, drjit.__version__)"],
                         capture_output=True, text=True, env=env).stdout.split()
    v["mitsuba"] = out[0] if out else "?"
    v["drjit"] = out[1] if len(out) > 1 else "?"
    v["libllvm"] = env.get("DRJIT_LIBLLVM_PATH", "(found by mitsuba_render.py)")
    try:
        llvm = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "libllvm19"],
                              capture_output=True, text=True).stdout.strip()
        if llvm:
            v["libllvm"] += f" (libllvm19 {llvm})"
    except OSError:
        pass
    v["python"] = platform.python_version()
    return v


def rmse(foton_bin, img, ref):
    out, _ = run([foton_bin, "compare", img, ref], what="foton compare")
    m = re.search(r"^rmse\s+(\S+)", out, re.M)
    if not m:
        raise BenchError(f"no 'rmse' line in foton compare output:\n{out}")
    return float(m.group(1))


def fmt(x, nd=3):
    return "n/a" if x is None else f"{x:.{nd}f}"


def median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spp", type=int, default=64, help="samples per pixel (default 64)")
    ap.add_argument("--repeats", type=int, default=3, help="repeats per renderer (default 3)")
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES),
                    metavar="SCENE", help="subset of: " + ", ".join(SCENES))
    ap.add_argument("--out", default=os.path.join(BENCH, "out"),
                    help="output directory (default bench/out)")
    ap.add_argument("--threads", type=int, default=None,
                    help="threads for both renderers (default: all cores)")
    a = ap.parse_args()
    if a.spp < 1 or a.repeats < 1:
        die("--spp and --repeats must be >= 1")

    check_prereqs()
    out_dir = os.path.abspath(a.out)
    os.makedirs(out_dir, exist_ok=True)
    env = mitsuba_env()

    # Snapshot the binary, so that a rebuild during the run cannot mix two versions.
    tmp = tempfile.mkdtemp(prefix="foton-bench-")
    foton_bin = os.path.join(tmp, "foton")
    shutil.copy2(FOTON, foton_bin)

    mach = machine_info()
    vers = versions(env, foton_bin)
    threads = a.threads if a.threads else mach["nproc"]
    header = [
        f"Machine: {mach['cpu']}, nproc {mach['nproc']}, Linux {mach['kernel']}",
        f"Threads: {threads} ({'--threads' if a.threads else 'all cores'}) for both renderers",
        f"foton: {vers['foton']}",
        f"Mitsuba {vers['mitsuba']}, Dr.Jit {vers['drjit']}, variant llvm_ad_rgb, "
        f"LLVM {vers['libllvm']}, Python {vers['python']}",
        f"spp {a.spp}, repeats {a.repeats} (medians), date "
        f"{datetime.datetime.now().isoformat(sep=' ', timespec='seconds')}",
    ]
    for h in header:
        print(h, flush=True)

    rows, raw = [], []
    try:
        for name in a.scenes:
            rel, defines = SCENES[name]
            scene = os.path.join(SCENES_DIR, rel)
            ref = os.path.join(os.path.dirname(scene), "ref.exr")
            for f in (scene, ref):
                if not os.path.isfile(f):
                    raise BenchError(f"missing {f}")
            integ = scene_integrator(scene, defines)
            if not integ.startswith("path"):
                raise BenchError(f"{name}: scene integrator is {integ!r}, not path")
            dflags = [x for d in defines for x in ("-D", d)]
            f_img = os.path.join(out_dir, f"{name}-foton-{a.spp}spp.exr")
            m_img = os.path.join(out_dir, f"{name}-mitsuba-{a.spp}spp.exr")
            f_cmd = [foton_bin, "render", scene, "--spp", str(a.spp), "-q", "-o", f_img] + dflags
            m_cmd = [VENV_PY, MI_RENDER, scene, "--spp", str(a.spp), "--second",
                     "-o", m_img] + dflags
            if a.threads:
                f_cmd += ["-t", str(a.threads)]
                m_cmd += ["--threads", str(a.threads)]
            f_t, m_1, m_2, m_p = [], [], [], []
            for r in range(a.repeats):
                # Alternate the two renderers, so slow drift of the machine hits both alike.
                _, wall = run(f_cmd, what=f"foton render ({name})")
                f_t.append(wall)
                out, mwall = run(m_cmd, env=env, what=f"mitsuba_render.py ({name})")
                js = json.loads(out.strip().splitlines()[-1])
                m_1.append(js["render_s"])
                m_2.append(js.get("render2_s"))
                m_p.append(mwall)
                raw.append({"scene": name, "repeat": r, "foton_wall_s": round(wall, 4),
                            "mitsuba_proc_wall_s": round(mwall, 4), "mitsuba": js})
                print(f"  {name} repeat {r + 1}/{a.repeats}: foton {wall:.3f} s, Mitsuba "
                      f"render {js['render_s']:.3f} s / 2nd {fmt(js.get('render2_s'))} s "
                      f"(process {mwall:.3f} s)", file=sys.stderr, flush=True)
            row = {"scene": name + (" (" + " ".join("-D " + d for d in defines) + ")"
                                    if defines else ""),
                   "spp": a.spp, "foton_s": median(f_t), "mi1_s": median(m_1),
                   "mi2_s": median(m_2), "mi_proc_s": median(m_p),
                   "foton_rmse": rmse(foton_bin, f_img, ref),
                   "mi_rmse": rmse(foton_bin, m_img, ref)}
            row["ratio1"] = row["mi1_s"] / row["foton_s"]
            row["ratio2"] = row["mi2_s"] / row["foton_s"] if row["mi2_s"] else None
            rows.append(row)
    except BenchError as e:
        die(str(e))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    table = [
        "| scene | spp | foton s | Mitsuba 1st s | Mitsuba 2nd s | ratio 1st | ratio 2nd "
        "| foton RMSE | Mitsuba RMSE | Mitsuba proc s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        table.append(f"| {r['scene']} | {r['spp']} | {fmt(r['foton_s'])} | {fmt(r['mi1_s'])} | "
                     f"{fmt(r['mi2_s'])} | {fmt(r['ratio1'], 2)} | {fmt(r['ratio2'], 2)} | "
                     f"{fmt(r['foton_rmse'], 4)} | {fmt(r['mi_rmse'], 4)} | "
                     f"{fmt(r['mi_proc_s'])} |")
    notes = [
        "",
        "foton s: wall clock of the whole `foton render` process (start-up, load, BVH, render, "
        "EXR write). Mitsuba 1st/2nd s: `mi.render()` only (1st includes the JIT trace/compile "
        "or kernel-cache lookup; 2nd reuses cached kernels), no Python start-up or scene load. "
        "ratio = Mitsuba / foton (> 1: foton faster); the comparison favours Mitsuba. "
        "Mitsuba proc s: whole mitsuba_render.py process (import, load, both renders, write), "
        "for context. RMSE against the scene's ref.exr (`foton compare`).",
    ]
    print()
    print("\n".join(table + notes))
    md_path = os.path.join(out_dir, "mitsuba_comparison.md")
    with open(md_path, "w") as f:
        f.write("# foton vs Mitsuba 3\n\n" + "\n".join("- " + h for h in header) + "\n\n"
                + "\n".join(table + notes) + "\n\nCommand: `" + " ".join(
                    [os.path.relpath(sys.executable, ROOT) if sys.executable.startswith(ROOT)
                     else sys.executable, os.path.relpath(__file__, ROOT)] + sys.argv[1:])
                + "`\n")
    with open(os.path.join(out_dir, "mitsuba_comparison.json"), "w") as f:
        json.dump({"machine": mach, "versions": vers, "spp": a.spp, "repeats": a.repeats,
                   "threads": a.threads, "rows": rows, "runs": raw}, f, indent=1)
    print(f"\nwrote {md_path}", file=sys.stderr)


if __name__ == "__main__":
    main()
