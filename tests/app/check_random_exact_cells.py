"""The improved law on a small random packing with exact cells (power-face bonds, exact areas,
static solver, platens meeting the cells: dem.platen_contact = cells, the default with exact
areas) reproduces the input E and ν, and the standard law on the same cells does not
(reports/random-study.md has the full-size runs). Tolerances: 2 % on the whole-specimen E (the
issue's target), 3 % on the side-face ν of a 10-sphere-wide box; the standard law's deficit is an
order larger (about −25 % in E). With the platens touching only the centres on their planes
(platen_contact = centres) the cells that reach a platen carry nothing there: a soft layer that
costs this box about 2 % of E, so the wall bonds must raise E by at least 1 %."""
import json
import os
import shutil
import subprocess
import sys

exe, scene, out = sys.argv[1:4]
base = json.load(open(scene))
failures = 0


def run(name, changes):
    s = json.loads(json.dumps(base))
    s["dem"].update(changes)
    s["name"] = name
    path = out + "_" + name + ".json"
    json.dump(s, open(path, "w"))
    shutil.rmtree(out + "_" + name, ignore_errors=True)
    p = subprocess.run([exe, "run", path, "--out", out + "_" + name, "--quiet"],
                       capture_output=True, text=True)
    assert p.returncode == 0, (p.returncode, p.stderr)
    return json.load(open(os.path.join(out + "_" + name, "summary.json")))["dem"]


def check(name, value, low, high):
    global failures
    ok = value is not None and low <= value <= high
    failures += not ok
    print(f"{'ok  ' if ok else 'FAIL'} {name} = {value} (expected in [{low}, {high}])")


improved = run("improved", {"law": "improved"})
check("improved converged", float(improved["converged"]), 1, 1)
check("improved E_error", improved["E_error"], -0.02, 0.02)
check("improved wall bonds", float(improved["wall_bonds"]), 1, 1e9)
check("improved nu_faces_error", improved["nu_faces_error"], -0.03, 0.03)
check("improved E_interior_error", improved["E_interior_error"], -0.03, 0.03)
check("improved nu_interior_error", improved["nu_interior_error"], -0.05, 0.05)
centres = run("centres", {"law": "improved", "platen_contact": "centres"})
check("centres wall bonds", float(centres["wall_bonds"]), 0, 0)
check("wall bonds' gain in E", improved["E_error"] - centres["E_error"], 0.01, 0.05)
strain = run("strain", {"law": "improved", "shear_source": "strain"})
check("strain-source E_error", strain["E_error"], -0.02, 0.02)
check("strain-source nu_faces_error", strain["nu_faces_error"], -0.03, 0.03)
standard = run("standard", {"law": "standard"})
check("standard E_error", standard["E_error"], -1.0, -0.10)
check("standard nu_faces_error", standard["nu_faces_error"], -1.0, -0.15)
print(f"{failures} failed")
sys.exit(1 if failures else 0)
