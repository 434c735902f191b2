#!/usr/bin/env python3
"""Render a Mitsuba 3 XML scene and print timing as one JSON line.

Usage:
  bench/.venv/bin/python bench/mitsuba_render.py SCENE.xml --spp N [-D name=value ...]
      [-o out.exr] [--variant llvm_ad_rgb] [--threads T] [--second] [--cold] [--seed S]

render_s is the wall time of the first mi.render() call (includes Dr.Jit's JIT
compilation, unless the kernel is already in ~/.drjit's on-disk cache: pass
--cold to start from an empty cache). With --second, a second render (seed+1, same spp) is timed as
render2_s; its kernels come from Dr.Jit's cache, so it measures rendering alone.
"""
import argparse
import glob
import json
import os
import sys
import time


def find_libllvm():
    """Locate libLLVM 19 (Dr.Jit refuses Debian's default LLVM 14; 15 crashes)."""
    for pat in ("/usr/lib/x86_64-linux-gnu/libLLVM.so.19*",
                "/usr/lib/x86_64-linux-gnu/libLLVM-19.so*",
                "/usr/lib/llvm-19/lib/libLLVM*.so*",
                "/usr/lib/*/libLLVM.so.19*"):
        hits = sorted(glob.glob(pat))
        if hits:
            return hits[0]
    return None


if "DRJIT_LIBLLVM_PATH" not in os.environ:
    so = find_libllvm()
    if so:
        os.environ["DRJIT_LIBLLVM_PATH"] = so


def parse_define(s):
    if "=" not in s:
        raise argparse.ArgumentTypeError(f"-D expects name=value, got {s!r}")
    k, v = s.split("=", 1)
    return k, v


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--spp", type=int, required=True)
    ap.add_argument("-D", dest="defines", action="append", type=parse_define, default=[])
    ap.add_argument("-o", "--output", default=None, help="output EXR path")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--second", action="store_true",
                    help="also time a second render (JIT kernels cached)")
    ap.add_argument("--cold", action="store_true",
                    help="use an empty Dr.Jit kernel cache (HOME=fresh temp dir), so "
                         "render_s includes the full LLVM compile")
    a = ap.parse_args()

    if a.cold:
        import tempfile
        os.environ["HOME"] = tempfile.mkdtemp(prefix="drjit-cold-")

    import drjit as dr
    import mitsuba as mi

    mi.set_variant(a.variant)
    if a.threads is not None:
        dr.set_thread_count(a.threads)
    try:
        threads = dr.thread_count()
    except Exception:
        threads = a.threads if a.threads is not None else os.cpu_count()

    t0 = time.perf_counter()
    scene = mi.load_file(a.scene, **dict(a.defines))
    load_s = time.perf_counter() - t0

    def render(seed):
        t = time.perf_counter()
        img = mi.render(scene, spp=a.spp, seed=seed)
        dr.eval(img)
        dr.sync_thread()
        return img, time.perf_counter() - t

    img, render_s = render(a.seed)
    out = {"scene": a.scene, "spp": a.spp, "variant": a.variant,
           "defines": dict(a.defines), "load_s": round(load_s, 4),
           "render_s": round(render_s, 4), "threads": threads, "cold_cache": a.cold}
    if a.second:
        _, r2 = render(a.seed + 1)
        out["render2_s"] = round(r2, 4)
        out["s_per_spp_second"] = round(r2 / a.spp, 6)
    out["s_per_spp_first"] = round(render_s / a.spp, 6)

    if a.output:
        os.makedirs(os.path.dirname(os.path.abspath(a.output)), exist_ok=True)
        mi.Bitmap(img).write(a.output)
        out["output"] = a.output
    print(json.dumps(out))


if __name__ == "__main__":
    sys.exit(main())
