"""The verdict (docs/scene.md, `verdict`): a cartesian lattice with the improved law (exact E and
side-face ν, docs/dem.md) passes the E and ν tolerances; the standard law on the same lattice
(ν = 0, a −100 % ν error) fails them. --fail-on-verdict turns the failure into exit status 6,
after every output is written; without it the run exits 0. A figure with no value is n/a with
its reason and does not fail; a verdict key out of range is refused (exit 2)."""
import json
import os
import subprocess
import sys

from checks import check, finish, fresh_directory

exe, out = sys.argv[1], sys.argv[2]
fresh_directory(out)


def scene(name, law, verdict):
    s = {"name": name, "specimen": {"size": [0.06, 0.06, 0.06]},
         "packing": {"kind": "cartesian", "diameter": 0.02},
         "material": {"E": 1e9, "nu": 0.2}, "dem": {"law": law, "solver": "static"},
         "verdict": verdict}
    path = os.path.join(out, name + ".json")
    json.dump(s, open(path, "w"))
    return path


def run(name, law, verdict, flag):
    d = os.path.join(out, name)
    p = subprocess.run([exe, "run", scene(name, law, verdict), "--out", d, "--quiet"]
                       + (["--fail-on-verdict"] if flag else []), capture_output=True, text=True)
    s = json.load(open(os.path.join(d, "summary.json"))) if os.path.exists(d) else {}
    return p, s


# nu_diagonal is left at its default; nu_bonds has no inclined bond on a cartesian lattice.
tolerances = {"E": 1e-4, "nu_faces": 1e-4, "nu_interior": 1e-3, "E_interior": 1e-3}
p, s = run("improved", "improved", tolerances, True)
v = s.get("verdict", {})
check("improved: exit 0 with --fail-on-verdict", p.returncode == 0, p.stderr.strip())
check("improved: verdict passes", v.get("pass") is True and v.get("failed") == [], json.dumps(v))
rows = {r["figure"]: r for r in v.get("rows", [])}
check("improved: E row", rows.get("E", {}).get("status") == "pass"
      and rows["E"]["tolerance"] == 1e-4 and abs(rows["E"]["value"]) < 1e-4, json.dumps(rows.get("E")))
check("improved: nu_bonds n/a with its reason", rows.get("nu_bonds", {}).get("status") == "n/a"
      and "inclined" in rows["nu_bonds"].get("reason", ""), json.dumps(rows.get("nu_bonds")))
check("improved: field figures n/a (no compare stage)",
      rows.get("stress_l2", {}).get("status") == "n/a", json.dumps(rows.get("stress_l2")))
check("improved: stdout verdict line", "verdict: PASS" in p.stdout, p.stdout)

p, s = run("standard", "standard", tolerances, True)
v = s.get("verdict", {})
check("standard: exit 6 with --fail-on-verdict", p.returncode == 6, f"{p.returncode} {p.stderr}")
check("standard: summary written", bool(s), "")
check("standard: verdict fails on nu", v.get("pass") is False and "nu_faces" in v.get("failed", [])
      and "E" not in v.get("failed", []), json.dumps(v.get("failed")))
check("standard: stdout verdict line", "verdict: FAIL" in p.stdout and "nu_faces" in p.stdout,
      p.stdout)
p, _ = run("standard_noflag", "standard", tolerances, False)
check("standard without the flag: exit 0", p.returncode == 0, p.stderr)

p, _ = run("disabled", "standard", dict(tolerances, nu_faces=None, nu_interior=None,
                                         nu_diagonal=None), True)
check("a failing figure set to null is not judged: exit 0", p.returncode == 0, p.stdout)

p, _ = run("bad", "improved", {"E": -1}, True)
check("a tolerance <= 0 is refused: exit 2", p.returncode == 2 and "verdict.E" in p.stderr,
      p.stderr.strip())

rep = subprocess.run([exe, "report", os.path.join(out, "standard")], capture_output=True, text=True)
md = open(os.path.join(out, "standard", "report.md")).read() if rep.returncode == 0 else ""
headings = [l for l in md.splitlines() if l.startswith("#")]
check("the report opens with the verdict", len(headings) > 1 and headings[1] == "## Verdict: FAIL"
      and "**FAIL**" in md, rep.stderr.strip() + " " + repr(headings[:3]))
finish()
