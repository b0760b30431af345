"""Another code's DEM result through the harness (demfem compare --dem, docs/compare.md): a demfem
run's dem.h5 exported to the foreign layouts (docs/formats.md, "Foreign DEM results"), HDF5 and
text, with its bond forces, gives the same field and macro errors as the native compare, to
round-off, and the same bond forces in dem.h5; bond forces without sphere stresses give the
native stress errors (Eq. 10 from the forces); a result that does not belong to the scene (other
E, moved centres, a field run at another strain, a bond the packing does not have, a bond
missing) is refused with one line, exit 3, and no output; a bad text file is refused naming its
line and column."""
import json
import os
import subprocess
import sys

import h5py
import numpy as np

from checks import check, finish, fresh_directory

exe, scene, out = sys.argv[1], sys.argv[2], sys.argv[3]
fresh_directory(out)


native = os.path.join(out, "native")
p = subprocess.run([exe, "run", scene, "--out", native, "--quiet"], capture_output=True, text=True)
assert p.returncode == 0, p.stderr
ns = json.load(open(os.path.join(native, "summary.json")))


def bond_forces_on_i(d):
    """The force on sphere i of each bond (i, j), from dem.h5's normal (compression positive) and
    tangential forces at the current normal: F_i = F_t - F_n n."""
    pairs = d["bonds/pairs"][...]
    x = d["spheres/position"][...] + d["spheres/displacement"][...]
    n = x[pairs[:, 1]] - x[pairs[:, 0]]
    n /= np.linalg.norm(n, axis=1)[:, None]
    return pairs, d["bonds/tangential_force"][...] - d["bonds/normal_force"][...][:, None] * n


def export(path, E=None, strain=None, shift=0.0, scale=1.0, stress=True):
    with h5py.File(os.path.join(native, "dem.h5"), "r") as d, h5py.File(path, "w") as f:
        f["spheres/position"] = d["spheres/position"][...] + shift
        f["spheres/radius"] = d["spheres/radius"][...]
        f["spheres/displacement"] = scale * d["spheres/displacement"][...]
        if stress:
            f["spheres/stress"] = d["spheres/stress"][...]
        f["bonds/pairs"], f["bonds/force"] = bond_forces_on_i(d)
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

def text_lines():
    """dem.h5 in the text layout: 17 significant digits, spheres in reverse order (by id), the
    nine stress columns, bonds given as (j, i) with the force on j for every other one."""
    sc = ns["demfem"]["scene"]
    reaction = 0.5 * (ns["dem"]["reaction_top"] + ns["dem"]["reaction_bottom"])
    lines = ["# a demfem run in the foreign text layout", f"E {sc['material']['E']!r}",
             f"nu {sc['material']['nu']!r}", f"strain {sc['load']['strain']!r}",
             f"reaction {reaction!r}", "code demfem (exported as text)",
             "spheres id, x, y, z, radius, ux, uy, uz, sxx, sxy, sxz, syx, syy, syz, szx, szy, szz"]
    with h5py.File(os.path.join(native, "dem.h5"), "r") as d:
        x, r = d["spheres/position"][...], d["spheres/radius"][...]
        u, st = d["spheres/displacement"][...], d["spheres/stress"][...]
        pairs, force = bond_forces_on_i(d)
    for k in reversed(range(len(r))):
        row = [k] + list(x[k]) + [r[k]] + list(u[k]) + list(st[k])
        lines.append(", ".join(repr(float(v)) if i else str(v) for i, v in enumerate(row)))
    lines.append("bonds i j fx fy fz")
    for b, (i, j) in enumerate(pairs):
        f = force[b] if b % 2 == 0 else -force[b]
        a, c = (i, j) if b % 2 == 0 else (j, i)
        lines.append(f"{a} {c} " + " ".join(repr(float(v)) for v in f))
    return lines


text_good = os.path.join(out, "foreign.txt")
lines = text_lines()
open(text_good, "w").write("\n".join(lines) + "\n")
p, ts, td = foreign("foreign_text", text_good)
check("foreign text compare: exit 0", p.returncode == 0, p.stderr.strip())
if ts:
    for key in ["displacement_error_l2", "stress_error_l2", "strain_error_l2", "E_error_vs_fem",
                "nu_faces_error_vs_fem", "nu_bonds_error_vs_fem"]:
        a, b = ns["compare"].get(key), ts["compare"].get(key)
        ok = a is not None and b is not None and abs(a - b) <= 1e-9 * max(abs(a), 1e-12)
        check(f"text: same {key}", ok, f"native {a} text {b}")
    check("text: code and bond forces recorded", ts["dem"]["foreign"]["bond_forces"] is True
          and ts["dem"]["foreign"]["code"] == "demfem (exported as text)", json.dumps(ts["dem"]["foreign"]))
    with h5py.File(os.path.join(native, "dem.h5"), "r") as a, \
            h5py.File(os.path.join(td, "dem.h5"), "r") as b:
        for name in ["bonds/normal_force", "bonds/tangential_force"]:
            x, y = a[name][...], b[name][...]
            scale = np.abs(x).max()
            check(f"text: same {name}", x.shape == y.shape and scale > 0
                  and np.abs(x - y).max() <= 1e-9 * scale,
                  f"max difference {np.abs(x - y).max() if x.shape == y.shape else x.shape} of {scale}")
if fs:
    check("hdf5: bond forces recorded", fs["dem"]["foreign"]["bond_forces"] is True)

# Bond forces without sphere stresses: the stresses from them (Eq. 10) are the native ones.
no_stress = os.path.join(out, "foreign_no_stress.h5")
export(no_stress, stress=False)
p, bs, _ = foreign("foreign_no_stress", no_stress)
check("bond forces only: exit 0", p.returncode == 0, p.stderr.strip())
if bs:
    check("bond forces only: stresses from them", bs["dem"]["foreign"]["stress_source"]
          == "its bond forces (Eq. 10)", json.dumps(bs["dem"]["foreign"]))
    for key in ["stress_error_l2", "stress_error_l2_interior", "stress_zz_mean_error"]:
        a, b = ns["compare"].get(key), bs["compare"].get(key)
        ok = a is not None and b is not None and abs(a - b) <= 1e-6 * max(abs(a), 1e-12)
        check(f"bond forces only: same {key}", ok, f"native {a} from bond forces {b}")

first_row = lines.index(next(l for l in lines if l.startswith("spheres"))) + 1
bond_header = lines.index("bonds i j fx fy fz")


def bad_text(name, edit, words):
    bad = list(lines)
    edit(bad)
    path = os.path.join(out, name + ".txt")
    open(path, "w").write("\n".join(bad) + "\n")
    p, _, d = foreign(name, path)
    err = [l for l in p.stderr.splitlines() if l.strip()]
    check(f"{name}: refused, one line, exit 3, names {words}", p.returncode == 3 and len(err) == 1
          and all(w in err[0] for w in words), p.stderr.strip())
    check(f"{name}: no output", not os.path.exists(d))


def set_field(k, column, value):
    def edit(bad):
        fields = bad[k].split(", ")
        fields[column] = value
        bad[k] = ", ".join(fields)
    return edit


bad_text("text_not_a_number", set_field(first_row + 2, 6, "abc"),
         [f":{first_row + 3}:", "'uy'", "abc"])
bad_text("text_missing_column",
         lambda bad: bad.__setitem__(first_row - 1, bad[first_row - 1].replace(", uz", "")),
         [f":{first_row}:", "'uz'"])
bad_text("text_short_row", set_field(first_row, 3, "1 2"), [f":{first_row + 1}:", "fields"])
bad_text("text_duplicate_id", set_field(first_row + 1, 0, lines[first_row].split(", ")[0]),
         [f":{first_row + 2}:", "given twice"])
bad_text("text_no_strain", lambda bad: bad.remove(next(l for l in bad if l.startswith("strain"))),
         ["'strain'"])
n_spheres = bond_header - first_row
bad_text("text_foreign_bond",
         lambda bad: bad.__setitem__(bond_header + 1, f"0 {n_spheres - 1} 1.0 0.0 0.0"),
         ["does not belong", f"line {bond_header + 2}", "is not a bond"])
bad_text("text_missing_bond", lambda bad: bad.pop(), ["does not belong", "has no force"])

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
finish()
