"""Packings made elsewhere, end to end: a YADE export.text file of a packing made inside walls
(a 5 x 5 x 5 simple cubic lattice whose outermost spheres touch the walls, no centre on a box
face, plus one caged rattler), and a LAMMPS dump, both written here by hand.
- packing.kind = file reads them (format from the content), the box from the extent or the dump;
- the rattler is removed, counted, listed with its volume fraction, named in one warning line;
  packing.rattlers = refuse refuses the same file (exit 3);
- through the alpha path (platens meet the outermost spheres) and the exact-cell path (wall
  bonds), every dem measure is a number or null with a reason in dem.undefined, never 0, and the
  lattice's E and side-face nu are those of the input (improved law: a simple cubic lattice is
  exact, docs/dem.md; through α, the side-face ν within 5 %);
- demfem packing --from converts, and a bad line is refused with its line number (exit 3)."""
import json
import os
import subprocess
import sys

from checks import check, finish, fresh_directory

exe, out = sys.argv[1], sys.argv[2]
fresh_directory(out)


def run(args):
    return subprocess.run([exe] + args, capture_output=True, text=True)


n, d = 5, 0.02
lines = ["#format x_y_z_r"]
for i in range(n):
    for j in range(n):
        for k in range(n):
            lines.append(f"{d / 2 + i * d:g}\t{d / 2 + j * d:g}\t{d / 2 + k * d:g}\t{d / 2:g}")
rattler_index = len(lines) - 1  # the caged sphere between eight lattice spheres: no bond
lines.append(f"{2 * d:g}\t{2 * d:g}\t{2 * d:g}\t{0.003:g}")
yade = os.path.join(out, "yade_export.txt")
open(yade, "w").write("\n".join(lines) + "\n")


def scene(name, packing, dem, extra=None):
    s = {"name": name, "packing": dict({"kind": "file", "file": packing}, **(extra or {})),
         "material": {"E": 1e9, "nu": 0.2}, "load": {"strain": 1e-4},
         "dem": dict({"law": "improved", "solver": "static"}, **dem)}
    path = os.path.join(out, name + ".json")
    json.dump(s, open(path, "w"))
    return path


def summary_of(name, dem, extra=None):
    p = run(["run", scene(name, yade, dem, extra), "--out", os.path.join(out, name), "--quiet"])
    check(f"{name}: exit 0", p.returncode == 0, p.stderr.strip())
    if p.returncode != 0:
        return None, p
    return json.load(open(os.path.join(out, name, "summary.json"))), p


MEASURES = ["E_macro", "E_error", "nu_diagonal", "nu_bonds", "nu_faces", "E_interior",
            "nu_interior"]
BUILT_WITH = set(filter(None, os.environ.get("DEMFEM_BUILT_WITH", "fem,cgal").split(",")))
paths = [("alpha", {"area_model": "alpha"})]
if "cgal" in BUILT_WITH:
    paths.append(("cells", {"area_model": "exact"}))
else:
    print("skip cells: this build has no CGAL (the exact cells need compare/)")
for name, dem in paths:
    s, p = summary_of(name, dem)
    if s is None:
        continue
    warnings = [l for l in p.stderr.splitlines() if l.strip()]
    check(f"{name}: one warning line naming the rattler",
          len(warnings) == 1 and "rattler" in warnings[0] and str(rattler_index) in warnings[0],
          repr(warnings))
    r = s["packing"].get("rattlers", {})
    expected_fraction = 0.003 ** 3 / (n ** 3 * (d / 2) ** 3 + 0.003 ** 3)
    check(f"{name}: rattler listed", r.get("removed") == 1 and r.get("spheres") == [rattler_index]
          and r.get("unbonded") == 1, json.dumps(r))
    check(f"{name}: rattler volume fraction", abs(r.get("volume_fraction", 0) - expected_fraction)
          < 1e-12, f"{r.get('volume_fraction')} vs {expected_fraction}")
    src = s["packing"].get("source", {})
    check(f"{name}: YADE text, box from the extent",
          src.get("format") == "text" and src.get("box_source") == "extent", json.dumps(src))
    dm = s["dem"]
    check(f"{name}: spheres", dm["spheres"] == n ** 3, str(dm["spheres"]))
    for key in MEASURES:
        v = dm.get(key)
        ok = (isinstance(v, (int, float)) and v != 0) or (v is None and key in dm["undefined"])
        check(f"{name}: {key} is a number or null with a reason", ok,
              f"{v!r} {dm['undefined'].get(key, '')}")
    # 5 spheres a side: no sphere lies 2 mean diameters from every face.
    check(f"{name}: E_interior null (no interior)", dm.get("E_interior") is None, "")
    check(f"{name}: E of the input", abs(dm["E_error"]) < 1e-6, str(dm["E_error"]))
    # Exact cells: the lattice's exact answer. α (walls closing the skin cells): −3.3 % in ν
    # measured (the skin spheres' Eq. 18 stresses on their open side), within 5 %.
    nu_tolerance = 1e-6 if name == "cells" else 0.05
    check(f"{name}: nu_faces of the input", abs(dm["nu_faces_error"]) < nu_tolerance,
          str(dm["nu_faces_error"]))
    faces = dm["side_faces"]
    check(f"{name}: side faces met by the outermost spheres",
          all(f["rule"] == "outermost" and f["spheres"] == n * n for f in faces.values()),
          json.dumps(faces))
    if name == "alpha":
        check("alpha: platens met by the outermost spheres",
              dm["platen_rule"] == {"bottom": "outermost", "top": "outermost"}, "")
        check("alpha: platen gap between the outermost centres",
              abs(dm["platen_gap"] - (n - 1) * d) < 1e-12, str(dm.get("platen_gap")))
    else:
        check("cells: wall bonds carry the platens", dm["wall_bonds"] == 2 * n * n,
              str(dm["wall_bonds"]))

p = run(["run", scene("refuse", yade, {}, {"rattlers": "refuse"}), "--out",
         os.path.join(out, "refuse"), "--quiet"])
check("rattlers = refuse: exit 3", p.returncode == 3 and "no bond" in p.stderr, p.stderr.strip())

dump = os.path.join(out, "lattice.dump")
atoms = [f"{7 - a} 1 {x} {y} {z} {d}" for a, (x, y, z) in enumerate(
    [(0.01, 0.01, 0.01), (0.03, 0.01, 0.01), (0.01, 0.03, 0.01), (0.03, 0.03, 0.01),
     (0.01, 0.01, 0.03), (0.03, 0.01, 0.03), (0.01, 0.03, 0.03), (0.03, 0.03, 0.03)])]
open(dump, "w").write("ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n8\n"
                      "ITEM: BOX BOUNDS ff ff ff\n0 0.04\n0 0.04\n0 0.04\n"
                      "ITEM: ATOMS id type x y z diameter\n" + "\n".join(atoms) + "\n")
h5 = os.path.join(out, "from_dump.h5")
p = run(["packing", "--from", dump, "--out", h5])
check("packing --from a LAMMPS dump", p.returncode == 0 and os.path.exists(h5)
      and "8 spheres" in p.stdout and "lammps" in p.stdout, p.stdout + p.stderr)
p = run(["run", scene("dump", dump, {"area_model": "alpha"}), "--out", os.path.join(out, "dump"),
         "--quiet"])
check("a LAMMPS dump runs with the box of its BOX BOUNDS", p.returncode == 0, p.stderr)
if p.returncode == 0:
    s = json.load(open(os.path.join(out, "dump", "summary.json")))
    check("dump: format and box", s["packing"]["source"]["format"] == "lammps"
          and s["packing"]["source"]["box_source"] == "file", json.dumps(s["packing"]))

bad = os.path.join(out, "bad.txt")
open(bad, "w").write("#format x_y_z_r\n0.01 0.01 0.01 0.01\n0.03 0.01 0.01\n")
p = run(["packing", "--from", bad, "--out", os.path.join(out, "bad.h5")])
lines = [l for l in p.stderr.splitlines() if l.strip()]
check("a bad line is refused with its number, exit 3",
      p.returncode == 3 and len(lines) == 1 and "bad.txt:3:" in lines[0], p.stderr.strip())
check("no output for a refused file", not os.path.exists(os.path.join(out, "bad.h5")))
p = run(["run", scene("bad", bad, {}), "--out", os.path.join(out, "bad_run"), "--quiet"])
check("a scene on a bad file: exit 3, no output",
      p.returncode == 3 and not os.path.exists(os.path.join(out, "bad_run")), p.stderr.strip())
finish()
