"""`demfem sweep` end to end: a 2 x 2 sweep (law x time-step factor) of a small cube runs every
case, writes sweep.json and sweep.csv with one row per case whose figures equal the case's own
summary.json; an unstable case is a row, not an error; `demfem report` draws its stability map
and the page renders in headless Chromium; a sweep with one bad case is refused
before anything runs, with one line naming the case and key, and writes nothing."""
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile

exe, base_scene, out, checker = sys.argv[1:5]
tmp = tempfile.mkdtemp()
sweep = {
    "name": "tiny", "base": os.path.abspath(base_scene),
    "cases": [{"dem.law": "standard"}, {"dem.law": "improved"}],
    "vary": {"dem.time_step_factor": [0.3, 3.0]},
    "report": {"map": {"x": "dem.time_step_factor", "rows": ["dem.law"]}},
}
path = os.path.join(tmp, "tiny.json")
json.dump(sweep, open(path, "w"))
shutil.rmtree(out, ignore_errors=True)
res = subprocess.run([exe, "sweep", path, "--out", out], capture_output=True, text=True)
assert res.returncode == 0, res.stderr
assert res.stdout.count("[") >= 4, res.stdout
table = json.load(open(os.path.join(out, "sweep.json")))
rows = table["rows"]
assert len(rows) == 4 and table["varied"] == ["dem.law", "dem.time_step_factor"], table["varied"]
assert [(r["dem.law"], r["dem.time_step_factor"]) for r in rows] == [
    ("standard", 0.3), ("standard", 3.0), ("improved", 0.3), ("improved", 3.0)]
for r in rows:
    s = json.load(open(os.path.join(out, "cases", r["case"], "summary.json")))
    assert r["dem.stable"] == s["dem"]["stable"]
    assert r.get("dem.E_error") == s["dem"].get("E_error")
    assert s["demfem"]["scene"]["dem"]["time_step_factor"] == r["dem.time_step_factor"]
# dt = 3 x the conservative estimate is beyond any stability limit; 0.3 x is stable
assert [r["dem.stable"] for r in rows] == [True, False, True, False], [r["dem.stable"] for r in rows]
assert rows[1]["dem.unstable_step"] > 0 and rows[1]["dem.E_error"] is None
with open(os.path.join(out, "sweep.csv")) as f:
    lines = list(csv.DictReader(f))
assert len(lines) == 4 and lines[0]["dem.law"] == "standard"
assert float(lines[2]["dem.E_error"]) == rows[2]["dem.E_error"]

# the sweep report: the stability map of this sweep renders in Chromium
subprocess.run([exe, "report", out], check=True, stdout=subprocess.DEVNULL)
page = os.path.join(out, "sweep.html")
md = open(os.path.join(out, "sweep.md")).read()
assert "stability_map.png" in md and "Pareto" in md, md[:500]
res = subprocess.run([checker, page], capture_output=True, text=True)
assert res.returncode == 0, res.stdout + res.stderr
print(res.stdout.strip())

# the grid follows the file's key order (first key slowest), not the alphabet
order = {"name": "order", "base": os.path.abspath(base_scene),
         "vary": {"dem.time_step_factor": [0.3, 0.5], "dem.damping_ratio": [1.0, 2.0]}}
json.dump(order, open(path, "w"))
order_out = out + "_order"
shutil.rmtree(order_out, ignore_errors=True)
subprocess.run([exe, "sweep", path, "--out", order_out], check=True, capture_output=True)
t = json.load(open(os.path.join(order_out, "sweep.json")))
assert t["varied"] == ["dem.time_step_factor", "dem.damping_ratio"], t["varied"]
assert [r["dem.damping_ratio"] for r in t["rows"]] == [1.0, 2.0, 1.0, 2.0]

# one bad case: refused before running, nothing written
sweep["cases"].append({"dem.law": "improved", "material.nu": 0.7})
json.dump(sweep, open(path, "w"))
bad_out = out + "_bad"
shutil.rmtree(bad_out, ignore_errors=True)
res = subprocess.run([exe, "sweep", path, "--out", bad_out], capture_output=True, text=True)
assert res.returncode == 2, (res.returncode, res.stderr)
lines = res.stderr.strip().splitlines()
assert len(lines) == 1 and "case 004" in lines[0] and "material.nu" in lines[0], res.stderr
assert not os.path.exists(bad_out) and res.stdout == "", res.stdout
for bad, word in [({"name": "x"}, "base"), ({"base": path, "vary": {"dem.law": []}}, "dem.law"),
                  ({"base": path, "colour": 1}, "colour")]:
    json.dump(bad, open(path, "w"))
    res = subprocess.run([exe, "sweep", path, "--out", bad_out], capture_output=True, text=True)
    assert res.returncode == 2 and word in res.stderr, (bad, res.stderr)
    assert not os.path.exists(bad_out)
print("sweep: 4 cases, rows match their summaries; bad sweeps refused")
