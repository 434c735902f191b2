#!/usr/bin/env python3
"""Extract facts from Mitsuba 3 that foton must match.

Usage:  bench/.venv/bin/python bench/extract_mitsuba_facts.py
Writes: bench/notes/mitsuba_facts.json, bench/notes/cie1931_1nm.csv

Uses the scalar_rgb variant (no JIT) unless noted. Everything here is read from
the installed Mitsuba (mi.traverse, mi.load_dict/load_string, the Python
bindings of the colour helpers), plus a NumPy re-implementation of
spectrum_list_to_srgb that is checked against Mitsuba's own.
"""
import json
import os
import re
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
NOTES = os.path.join(HERE, "notes")
CBOX = "/work/shared/scenes/mitsuba-cbox/cbox.xml"

import mitsuba as mi  # noqa: E402
import drjit as dr  # noqa: E402

mi.set_variant("scalar_rgb")


def tolist(v):
    if not mi.variant().startswith("scalar"):
        a = np.array(v, dtype=np.float64).ravel()
        return a.tolist() if a.size != 1 else float(a[0])
    try:
        return [float(x) for x in v]
    except TypeError:
        return float(v)


def traverse(obj):
    p = mi.traverse(obj)
    return {k: tolist(p[k]) for k in p.keys()}


facts = {"mitsuba_version": mi.__version__, "drjit_version": dr.__version__,
         "variant": mi.variant()}

# ---------------------------------------------------------------------------
# b. CIE tables, constants, matrices
# ---------------------------------------------------------------------------
lam = np.arange(360, 831, 1)
cie = np.array([tolist(mi.cie1931_xyz(float(l))) for l in lam])
with open(os.path.join(NOTES, "cie1931_1nm.csv"), "w") as f:
    f.write("lambda,x,y,z\n")
    for l, (x, y, z) in zip(lam, cie):
        f.write(f"{int(l)},{float(x)!r},{float(y)!r},{float(z)!r}\n")
# the underlying 95-entry table (5 nm nodes)
nodes = np.linspace(360, 830, 95)
tbl = np.array([tolist(mi.cie1931_xyz(float(l))) for l in nodes])
d65_nodes = np.array([float(mi.cie_d65(float(l))) for l in nodes])

def unit(i):
    v = [0.0, 0.0, 0.0]; v[i] = 1.0; return mi.Color3f(*v)

M_xyz2srgb = np.array([tolist(mi.xyz_to_srgb(unit(i))) for i in range(3)]).T
M_srgb2xyz = np.array([tolist(mi.srgb_to_xyz(unit(i))) for i in range(3)]).T
facts["cie"] = {
    "MI_CIE_MIN": float(mi.MI_CIE_MIN), "MI_CIE_MAX": float(mi.MI_CIE_MAX),
    "MI_CIE_SAMPLES": 95,
    "MI_CIE_Y_NORMALIZATION": float(mi.MI_CIE_Y_NORMALIZATION),
    "CIE_Y_INTEGRAL (1/MI_CIE_Y_NORMALIZATION)": 1.0 / float(mi.MI_CIE_Y_NORMALIZATION),
    "MI_CIE_D65_NORMALIZATION": float(mi.MI_CIE_D65_NORMALIZATION),
    "table_5nm_x": tbl[:, 0].tolist(), "table_5nm_y": tbl[:, 1].tolist(),
    "table_5nm_z": tbl[:, 2].tolist(),
    "cie_d65_normalized_5nm": d65_nodes.tolist(),
    "xyz_to_srgb": M_xyz2srgb.tolist(), "srgb_to_xyz": M_srgb2xyz.tolist(),
    "cie1931_xyz(550)": tolist(mi.cie1931_xyz(550.0)),
    "cie1931_xyz(552.5) (interp check)": tolist(mi.cie1931_xyz(552.5)),
    "trapezoid_integrals_1nm_xyz": np.trapezoid(cie, lam, axis=0).tolist(),
    "luminance_weights": [float(mi.luminance(unit(i))) for i in range(3)],
}
# check 1 nm values are linear interpolation of the 5 nm table
interp = np.stack([np.interp(lam, nodes, tbl[:, i]) for i in range(3)], 1)
facts["cie"]["max_abs_diff_1nm_vs_linear_interp_of_5nm"] = float(np.abs(interp - cie).max())

# ---------------------------------------------------------------------------
# a. spectrum -> RGB
# ---------------------------------------------------------------------------
def refl_rgb(value):
    b = mi.load_string(f'<bsdf version="3.0.0" type="diffuse">'
                       f'<spectrum name="reflectance" value="{value}"/></bsdf>')
    t = traverse(b)
    return t["reflectance.value"], str(b).split("reflectance = ")[1].split("[")[0]


def emit_rgb(value, variant=None):
    e = mi.load_string(f'<emitter version="3.0.0" type="area">'
                       f'<spectrum name="radiance" value="{value}"/></emitter>')
    t = traverse(e)
    return t["radiance.value"], str(e).split("radiance = ")[1].split("[")[0]


cbox_xml = open(CBOX).read()
cbox_bsdf = dict(re.findall(r'<bsdf type="diffuse" id="(\w+)">\s*<spectrum name="reflectance" value="([^"]+)"', cbox_xml))
cbox_emit = re.findall(r'<spectrum name="radiance" value="([^"]+)"', cbox_xml)

spectra = {"reflectance": {}, "emitter_radiance": {}}
for name, v in cbox_bsdf.items():
    rgb, cls = refl_rgb(v)
    spectra["reflectance"][f"cbox:{name}"] = {"value": v, "rgb": rgb, "texture": cls}
for v in cbox_emit:
    rgb, cls = emit_rgb(v)
    spectra["emitter_radiance"]["cbox:light"] = {"value": v, "rgb": rgb, "texture": cls}
for v in ["400:1, 700:1", "500:1, 600:1", "360:1, 830:1", "400:0.5, 700:0.5", "0.5", "1",
          "550:1, 560:1"]:
    rgb, cls = refl_rgb(v)
    spectra["reflectance"][v] = {"value": v, "rgb": rgb, "texture": cls}
for v in ["400:1, 700:1", "360:1, 830:1", "550:1, 560:1", "2", "1", "20", "0.5",
          "400:0.5, 700:0.5", "500:1, 600:1"]:
    rgb, cls = emit_rgb(v)
    spectra["emitter_radiance"][v] = {"value": v, "rgb": rgb, "texture": cls}

# other emitter kinds: does a constant/point/envmap also use the non-D65 path?
def try_emitter(xml):
    try:
        e = mi.load_string(xml)
        return traverse(e)
    except Exception as ex:
        return "ERROR: " + str(ex)
spectra["other_emitters"] = {
    "point intensity=400:1,700:1": try_emitter('<emitter version="3.0.0" type="point"><spectrum name="intensity" value="400:1, 700:1"/></emitter>'),
    "point intensity=1": try_emitter('<emitter version="3.0.0" type="point"><spectrum name="intensity" value="1"/></emitter>'),
    "constant radiance=1": try_emitter('<emitter version="3.0.0" type="constant"><spectrum name="radiance" value="1"/></emitter>'),
    "constant radiance=400:1,700:1": try_emitter('<emitter version="3.0.0" type="constant"><spectrum name="radiance" value="400:1, 700:1"/></emitter>'),
    "area radiance rgb 1,1,1": try_emitter('<emitter version="3.0.0" type="area"><rgb name="radiance" value="1, 1, 1"/></emitter>'),
    "area radiance float 2 (<float>)": try_emitter('<emitter version="3.0.0" type="area"><float name="radiance" value="2"/></emitter>'),
}
spectra["other_reflectances"] = {
    "diffuse rgb 0.5,0.5,0.5": traverse(mi.load_string('<bsdf version="3.0.0" type="diffuse"><rgb name="reflectance" value="0.5, 0.5, 0.5"/></bsdf>')),
    "diffuse rgb 1.5,0.5,0.5 (out of range)": try_emitter('<bsdf version="3.0.0" type="diffuse"><rgb name="reflectance" value="1.5, 0.5, 0.5"/></bsdf>'),
    "diffuse spectrum 0,2000:1 (out of range list)": try_emitter('<bsdf version="3.0.0" type="diffuse"><spectrum name="reflectance" value="600:2, 700:2"/></bsdf>'),
}

# direct calls to the binding
direct = {}
for label, w, v in [("unit 360-830", [360, 830], [1, 1]), ("unit 400-700", [400, 700], [1, 1]),
                    ("unit 500-600", [500, 600], [1, 1]), ("unit 550-560", [550, 560], [1, 1])]:
    direct[label] = {f"bounded={b},d65={d}": tolist(mi.spectrum_list_to_srgb(w, v, b, d))
                     for b in (False, True) for d in (False, True)}
spectra["spectrum_list_to_srgb_direct"] = direct
spectra["xyz_to_srgb(1,1,1)"] = tolist(mi.xyz_to_srgb(mi.Color3f(1, 1, 1)))


# NumPy re-implementation of spectrum_list_to_srgb (Mitsuba src/core/spectrum.cpp)
def my_list_to_srgb(w, v, bounded, d65, dtype=np.float32):
    w = np.asarray(w, dtype); v = np.asarray(v, dtype)
    steps = 1000
    xyz = np.zeros(3, dtype)
    for i in range(steps):
        x = dtype(360) + (dtype(i) / dtype(steps - 1)) * (dtype(830) - dtype(360))
        if x < w[0] or x > w[-1]:
            continue
        idx = int(np.clip(np.searchsorted(w, x, side="right") - 1, 0, len(w) - 2))
        w0, w1, v0, v1 = w[idx], w[idx + 1], v[idx], v[idx + 1]
        val = ((x - w1) * v0 + (w0 - x) * v1) / (w0 - w1)
        c = np.array(tolist(mi.cie1931_xyz(float(x))), dtype)
        if d65:
            c = c * dtype(float(mi.cie_d65(float(x))))
        xyz += c * val
    xyz *= dtype((830 - 360) / steps) * dtype(float(mi.MI_CIE_Y_NORMALIZATION))
    rgb = M_xyz2srgb.astype(dtype) @ xyz
    if bounded:
        rgb = np.clip(rgb, 0, 1)
    else:
        rgb = np.maximum(rgb, 0)
    return xyz, rgb


def parse_list(s):
    pairs = [p.split(":") for p in s.replace(" ", "").split(",")]
    return [float(a) for a, _ in pairs], [float(b) for _, b in pairs]


reimpl = {}
for label, s, d65, bounded in [("cbox:white refl", cbox_bsdf["white"], True, True),
                               ("cbox:red refl", cbox_bsdf["red"], True, True),
                               ("cbox:green refl", cbox_bsdf["green"], True, True),
                               ("cbox:light emit", cbox_emit[0], False, False),
                               ("400:1,700:1 refl", "400:1, 700:1", True, True),
                               ("400:1,700:1 emit", "400:1, 700:1", False, False),
                               ("360:1,830:1 emit", "360:1, 830:1", False, False),
                               ("550:1,560:1 emit", "550:1, 560:1", False, False)]:
    w, v = parse_list(s)
    xyz, rgb = my_list_to_srgb(w, v, bounded, d65)
    ref = tolist(mi.spectrum_list_to_srgb(w, v, bounded, d65))
    reimpl[label] = {"bounded": bounded, "d65": d65, "mitsuba": ref,
                     "reimpl_xyz": xyz.tolist(), "reimpl_rgb": rgb.tolist(),
                     "max_abs_diff": float(np.abs(np.array(ref) - rgb).max())}
spectra["reimplementation_check"] = reimpl
facts["spectra"] = spectra

# ---------------------------------------------------------------------------
# c. conductors
# ---------------------------------------------------------------------------
def normal_incidence_weight(bsdf, cos_theta=1.0):
    si = dr.zeros(mi.SurfaceInteraction3f)
    s = float(np.sqrt(max(0.0, 1 - cos_theta ** 2)))
    si.wi = mi.Vector3f(s, 0, cos_theta)
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    si.n = mi.Vector3f(0, 0, 1)
    bs, w = bsdf.sample(mi.BSDFContext(), si, 0.5, mi.Point2f(0.5, 0.5))
    return tolist(w)


materials = ["a-C", "Ag", "Al", "AlAs", "AlSb", "Au", "Be", "Cr", "CsI", "Cu", "Cu2O", "CuO",
             "d-C", "Hg", "HgTe", "Ir", "K", "Li", "MgO", "Mo", "Na_palik", "Nb", "Ni_palik",
             "Rh", "Se", "SiC", "SnTe", "Ta", "Te", "ThF4", "TiC", "TiN", "TiO2", "VC",
             "V_palik", "VN", "W", "none"]
ior_dir = os.path.join(os.path.dirname(mi.__file__), "data", "ior")
on_disk = sorted({re.sub(r"\.(eta|k)\.spd$", "", f) for f in os.listdir(ior_dir)})
cond = {}
for m in materials + [x for x in on_disk if x not in materials]:
    try:
        b = mi.load_dict({"type": "conductor", "material": m})
        t = traverse(b)
        cond[m] = {"eta": t["eta.value"], "k": t["k.value"],
                   "specular_reflectance": t["specular_reflectance.value"],
                   "R_normal_incidence": normal_incidence_weight(b, 1.0),
                   "R_cos60": normal_incidence_weight(b, 0.5),
                   "in_brief_list": m in materials}
    except Exception as ex:
        cond[m] = {"error": str(ex)}
b = mi.load_dict({"type": "conductor"})
t = traverse(b)
cond_default = {"eta": t["eta.value"], "k": t["k.value"],
                "specular_reflectance": t["specular_reflectance.value"],
                "R_normal_incidence": normal_incidence_weight(b, 1.0),
                "R_cos60": normal_incidence_weight(b, 0.5),
                "R_cos10deg": normal_incidence_weight(b, float(np.cos(np.radians(80))))}
try:
    mi.load_dict({"type": "conductor", "material": "Unobtainium"})
    bad = "accepted"
except Exception as ex:
    bad = str(ex)
# check: conductor eta/k = spectrum_list_to_srgb(file, bounded=False, d65=?)
au = {}
for comp in ("eta", "k"):
    w, v = [], []
    for line in open(os.path.join(ior_dir, f"Au.{comp}.spd")):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        a, bb = line.split()[:2]
        w.append(float(a)); v.append(float(bb))
    au[comp] = {"d65=False": tolist(mi.spectrum_list_to_srgb(w, v, False, False)),
                "d65=True": tolist(mi.spectrum_list_to_srgb(w, v, False, True)),
                "file_range_nm": [w[0], w[-1]], "n_samples": len(w)}
rough = traverse(mi.load_dict({"type": "roughconductor", "material": "Au"}))
facts["conductor"] = {"materials": cond, "default": cond_default,
                      "unknown_material_error": bad,
                      "Au_from_spd_via_spectrum_list_to_srgb": au,
                      "roughconductor_Au_traverse": rough,
                      "roughconductor_default": str(mi.load_dict({"type": "roughconductor"}))}

# ---------------------------------------------------------------------------
# d. dielectrics
# ---------------------------------------------------------------------------
ior_names = ["vacuum", "helium", "hydrogen", "air", "carbon dioxide", "water", "acetone",
             "ethanol", "carbon tetrachloride", "glycerol", "benzene", "silicone oil",
             "bromine", "water ice", "fused quartz", "pyrex", "acrylic glass", "polypropylene",
             "bk7", "sodium chloride", "amber", "pet", "diamond"]
diel = {}
for n in ior_names:
    try:
        b = mi.load_dict({"type": "dielectric", "int_ior": n, "ext_ior": 1.0})
        diel[n] = traverse(b)["eta"]
    except Exception as ex:
        diel[n] = "ERROR: " + str(ex)
d_default = traverse(mi.load_dict({"type": "dielectric"}))
try:
    mi.load_dict({"type": "dielectric", "int_ior": "unobtainium"})
    bad = "accepted"
except Exception as ex:
    bad = str(ex)
diel_extra = {
    "default_eta(int=bk7/ext=air)": d_default["eta"],
    "bk7/air float32": float(np.float32(1.5046) / np.float32(1.000277)),
    "water/air": traverse(mi.load_dict({"type": "dielectric", "int_ior": "water", "ext_ior": "air"}))["eta"],
    "upper-case 'Water' accepted": traverse(mi.load_dict({"type": "dielectric", "int_ior": "Water", "ext_ior": 1.0}))["eta"],
    "default_full_traverse": d_default,
    "default_repr": str(mi.load_dict({"type": "dielectric"})),
    "thindielectric_default": str(mi.load_dict({"type": "thindielectric"})),
    "roughdielectric_default": str(mi.load_dict({"type": "roughdielectric"})),
    "unknown_name_error": bad,
}
facts["dielectric"] = {"named_ior_eta_vs_vacuum": diel, **diel_extra}

# ---------------------------------------------------------------------------
# e. parser behaviour
# ---------------------------------------------------------------------------
parser = {}
try:
    s = mi.load_dict({"type": "perspective", "focus_distance": 1000.0})
    parser["perspective_focus_distance"] = "accepted (no unreferenced-property error)"
except Exception as ex:
    parser["perspective_focus_distance"] = "ERROR: " + str(ex)
parser["perspective_default_repr"] = str(mi.load_dict({"type": "perspective"}))
for label, xml in [
    ("diffuse + float bogus", '<bsdf version="3.0.0" type="diffuse"><float name="bogus" value="1"/></bsdf>'),
    ("perspective + float bogus", '<sensor version="3.0.0" type="perspective"><float name="bogus" value="1"/></sensor>'),
    ("area + float bogus", '<emitter version="3.0.0" type="area"><float name="bogus" value="1"/></emitter>'),
    ("diffuse reflectance given as string", '<bsdf version="3.0.0" type="diffuse"><string name="reflectance" value="abc"/></bsdf>'),
    ("unknown plugin type", '<bsdf version="3.0.0" type="nosuchbsdf"/>'),
    ("scene without version attribute", '<scene><shape type="sphere"/></scene>'),
    ("scene version 0.6.0 (old dialect)", '<scene version="0.6.0"><shape type="sphere"/></scene>'),
]:
    try:
        o = mi.load_string(xml)
        parser[label] = "accepted: " + str(o).splitlines()[0]
    except Exception as ex:
        parser[label] = "ERROR: " + str(ex)
try:
    sc = mi.load_file(CBOX)
    parser["cbox.xml loads"] = "ok: " + str(sc.sensors()[0]).splitlines()[0]
except Exception as ex:
    parser["cbox.xml loads"] = "ERROR: " + str(ex)
facts["parser"] = parser

# ---------------------------------------------------------------------------
# f. film / rfilter
# ---------------------------------------------------------------------------
film = mi.load_dict({"type": "hdrfilm"})
g = mi.load_dict({"type": "gaussian"})
tent = mi.load_dict({"type": "tent"})
box = mi.load_dict({"type": "box"})
def feval(f, xs):
    return [float(f.eval(float(x))) for x in xs]
xs = [0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 2.5]
facts["rfilter"] = {
    "hdrfilm_default_repr": str(film),
    "gaussian_repr": str(g), "gaussian_radius": float(g.radius()),
    "tent_repr": str(tent), "tent_radius": float(tent.radius()),
    "box_repr": str(box), "box_radius": float(box.radius()),
    "gaussian_eval_at": dict(zip(map(str, xs), feval(g, xs))),
    "tent_eval_at": dict(zip(map(str, xs), feval(tent, xs))),
    "gaussian_stddev_2_repr": str(mi.load_dict({"type": "gaussian", "stddev": 1.0})),
}

# ---------------------------------------------------------------------------
# g. area lights on rectangle / sphere
# ---------------------------------------------------------------------------
def view_mean(shape, origin, target, up=(0, 1, 0), fov=20.0):
    sc = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 8},
        "sensor": {"type": "perspective", "fov": fov,
                   "to_world": mi.ScalarTransform4f().look_at(origin=list(origin), target=list(target), up=list(up)),
                   "film": {"type": "hdrfilm", "width": 8, "height": 8, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 4}},
        "shape": shape,
    })
    img = np.asarray(mi.render(sc, spp=4))
    return img.reshape(-1, 3).mean(0).tolist()

em = {"type": "area", "radiance": {"type": "rgb", "value": [1.0, 2.0, 3.0]}}
dif = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}  # black: emission only
area = {
    "rect_default_bbox": str(mi.load_dict({"type": "rectangle"}).bbox()).replace("\n", " "),
    "rect emitter, camera at +z (front)": view_mean({"type": "rectangle", "emitter": em, "bsdf": dif}, (0, 0, 3), (0, 0, 0)),
    "rect emitter, camera at -z (back)": view_mean({"type": "rectangle", "emitter": em, "bsdf": dif}, (0, 0, -3), (0, 0, 0)),
    "rect emitter flip_normals, camera at +z": view_mean({"type": "rectangle", "flip_normals": True, "emitter": em, "bsdf": dif}, (0, 0, 3), (0, 0, 0)),
    "rect emitter flip_normals, camera at -z": view_mean({"type": "rectangle", "flip_normals": True, "emitter": em, "bsdf": dif}, (0, 0, -3), (0, 0, 0)),
    "sphere emitter, camera outside": view_mean({"type": "sphere", "emitter": em, "bsdf": dif}, (0, 0, 3), (0, 0, 0)),
    "sphere emitter, camera inside (center)": view_mean({"type": "sphere", "emitter": em, "bsdf": dif}, (0, 0, 0), (0, 0, 1), fov=60),
    "sphere emitter flip_normals, camera outside": view_mean({"type": "sphere", "flip_normals": True, "emitter": em, "bsdf": dif}, (0, 0, 3), (0, 0, 0)),
    "sphere emitter flip_normals, camera inside (center)": view_mean({"type": "sphere", "flip_normals": True, "emitter": em, "bsdf": dif}, (0, 0, 0), (0, 0, 1), fov=60),
    "rect emitter <spectrum value=1>, camera at +z": view_mean({"type": "rectangle", "bsdf": dif,
        "emitter": mi.load_string('<emitter version="3.0.0" type="area"><spectrum name="radiance" value="1"/></emitter>')}, (0, 0, 3), (0, 0, 0)),
    "note": "radiance rgb (1,2,3) unless stated; bsdf black diffuse; 8x8 box-filtered image mean, path integrator, no other geometry",
}
facts["area_light"] = area

# ---------------------------------------------------------------------------
# same conversions in llvm_ad_rgb (the variant the references were rendered with)
# ---------------------------------------------------------------------------
try:
    mi.set_variant("llvm_ad_rgb")
    llvm = {}
    for v in ["20", "1", cbox_emit[0], "400:1, 700:1"]:
        llvm["emitter " + v[:40]] = traverse(mi.load_string(
            f'<emitter version="3.0.0" type="area"><spectrum name="radiance" value="{v}"/></emitter>'))["radiance.value"]
    for name in ("white", "red", "green"):
        llvm["refl cbox:" + name] = traverse(mi.load_string(
            f'<bsdf version="3.0.0" type="diffuse"><spectrum name="reflectance" value="{cbox_bsdf[name]}"/></bsdf>'))["reflectance.value"]
    llvm["conductor Au"] = traverse(mi.load_dict({"type": "conductor", "material": "Au"}))
    facts["llvm_ad_rgb_check"] = llvm
    mi.set_variant("scalar_rgb")
except Exception as ex:
    facts["llvm_ad_rgb_check"] = "ERROR: " + str(ex)

out = os.path.join(NOTES, "mitsuba_facts.json")
with open(out, "w") as f:
    json.dump(facts, f, indent=1)
print("wrote", out, "and", os.path.join(NOTES, "cie1931_1nm.csv"))
