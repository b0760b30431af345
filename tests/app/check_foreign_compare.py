"""Another code's DEM result through the harness (demfem compare --dem, docs/compare.md): a demfem
run's dem.h5 exported to the foreign layout (docs/formats.md, "Foreign DEM results") gives the
same field and macro errors as the native compare, to round-off; a result that does not belong
to the scene (other E, moved centres, a field run at another strain) is refused with one line,
exit 3, and no output."""
import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

exe, scene, out = sys.argv[1], sys.argv[2], sys.argv[3]
shutil.rmtree(out, ignore_errors=True)
os.makedirs(out)
failures = 0


def check(name, ok, detail=""):
    global failures
    failures += not ok
    print(f"{'ok  ' if ok else 'FAIL'} {name} {detail}")


native = os.path.join(out, "native")
p = subprocess.run([exe, "run", scene, "--out", native, "--quiet"], capture_output=True, text=True)
assert p.returncode == 0, p.stderr
ns = json.load(open(os.path.join(native, "summary.json")))


def export(path, E=None, strain=None, shift=0.0, scale=1.0):
    with h5py.File(os.path.join(native, "dem.h5"), "r") as d, h5py.File(path, "w") as f:
        f["spheres/position"] = d["spheres/position"][...] + shift
        f["spheres/radius"] = d["spheres/radius"][...]
        f["spheres/displacement"] = scale * d["spheres/displacement"][...]
        f["spheres/stress"] = d["spheres/stress"][...]
        sc = ns["demfem"]["scene"]
        f.attrs["E"] = E if E is not None else sc["material"]["E"]
        f.attrs["nu"] = sc["material"]["nu"]
        f.attrs["strain"] = strain if strain is not None else sc["load"]["strain"]
        f.attrs["reaction"] = 0.5 * (ns["dem"]["reaction_top"] + ns["dem"]["reaction_bottom"])
        f.attrs["code"] = "demfem (exported)"


def foreign(name, path):
    d = os.path.join(out, name)
    p = subprocess.run([exe, "compare", "--dem", path, "--scene", scene, "--out", d],
                       capture_output=True, text=True)
    s = json.load(open(os.path.join(d, "summary.json"))) if p.returncode == 0 else None
    return p, s, d


good = os.path.join(out, "foreign.h5")
export(good)
p, fs, _ = foreign("foreign", good)
check("foreign compare: exit 0", p.returncode == 0, p.stderr.strip())
if fs:
    for key in ["displacement_error_l2", "displacement_error_l2_interior", "displacement_error_max",
                "stress_error_l2", "stress_error_l2_interior", "strain_error_l2",
                "nu_field_mean", "nu_field_error_rms", "E_error_vs_fem", "E_error_vs_input",
                "nu_faces_error_vs_fem", "nu_bonds_error_vs_fem", "nu_interior_error_vs_fem"]:
        a, b = ns["compare"].get(key), fs["compare"].get(key)
        ok = a is not None and b is not None and abs(a - b) <= 1e-9 * max(abs(a), 1e-12)
        check(f"same {key}", ok, f"native {a} foreign {b}")
    for key in ["E_error", "nu_faces_error", "nu_bonds_error", "nu_interior_error"]:
        a, b = ns["dem"].get(key), fs["dem"].get(key)
        ok = (a is None and b is None) or (a is not None and b is not None
                                           and abs(a - b) <= 1e-9 * max(abs(a), 1e-12))
        check(f"same dem.{key}", ok, f"native {a} foreign {b}")
    check("foreign verdict present", "verdict" in fs and fs["verdict"]["judged"] > 0,
          json.dumps(fs.get("verdict", {}).get("failed")))

for name, kw, words in [("other_E", {"E": 2e9}, "material.E"),
                        ("moved", {"shift": 1e-3}, "sphere 0"),
                        ("other_strain_field", {"scale": 2.0}, "shorten")]:
    path = os.path.join(out, name + ".h5")
    export(path, **kw)
    p, _, d = foreign(name, path)
    lines = [l for l in p.stderr.splitlines() if l.strip()]
    check(f"{name}: refused, one line, exit 3", p.returncode == 3 and len(lines) == 1
          and "does not belong" in lines[0] and words in lines[0], p.stderr.strip())
    check(f"{name}: no output", not os.path.exists(d))
print(f"{failures} failed")
sys.exit(1 if failures else 0)
