"""dem.static_spring_solver = "ml": with Trilinos ML in the build, the static run uses it, says so
in summary.json and gives the direct factor's E and ν; without it, the scene is refused in one
line naming the key, exit 2, nothing written."""
import json
import os
import subprocess
import sys

from checks import check, finish, fresh_directory

exe, work = sys.argv[1], sys.argv[2]
has_ml = "ml" in os.environ.get("DEMFEM_BUILT_WITH", "").split(",")
fresh_directory(work)


def scene(solver):
    s = {"specimen": {"size": [0.1, 0.1, 0.1]},
         "packing": {"kind": "staggered", "diameter": 0.02},
         "material": {"E": 1e9, "nu": 0.2, "density": 2500},
         "dem": {"law": "improved", "solver": "static", "static_spring_solver": solver},
         "load": {"kind": "ucs", "platens": "frictionless", "strain": 1e-4},
         "output": {"fields": False}}
    path = os.path.join(work, solver + ".json")
    json.dump(s, open(path, "w"))
    return path


def run(solver):
    out = os.path.join(work, solver)
    p = subprocess.run([exe, "dem", scene(solver), "--out", out, "--quiet"], capture_output=True,
                       text=True)
    return p, out


p, out = run("ml")
if has_ml:
    check("ml run succeeds", p.returncode == 0, f"exit {p.returncode} {p.stderr[-300:]}")
    d = json.load(open(os.path.join(out, "summary.json")))["dem"]
    check("summary names ml", d["static_spring_solver"] == "ml", d["static_spring_solver"])
    check("ml builds a hierarchy", d["static_multigrid_levels"] >= 2, str(d["static_multigrid_levels"]))
    q, ref_out = run("direct")
    ref = json.load(open(os.path.join(ref_out, "summary.json")))["dem"]
    for key in ("E_macro", "nu_faces"):
        check(f"{key} equals the direct solve's", abs(d[key] / ref[key] - 1) < 1e-8,
              f"{d[key]} vs {ref[key]}")
else:
    lines = [l for l in p.stderr.splitlines() if l.strip()]
    check("refused with exit 2", p.returncode == 2, f"exit {p.returncode}")
    check("one line naming the key", len(lines) == 1 and "dem.static_spring_solver" in lines[0],
          repr(lines))
    check("nothing written", not os.path.exists(out))
finish()
