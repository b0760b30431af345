"""`demfem report` end to end: a small run with the FEM and the comparison gets report.md and
report.html whose every figure renders in headless Chromium (scripts/check-report-browser); an
unstable run still gets a report that says so; a directory that is not a run is refused."""
import os
import shutil
import subprocess
import sys

exe, checker, scene, unstable_scene, out = sys.argv[1:6]
for run_scene, run_dir in [(scene, out), (unstable_scene, out + "_unstable")]:
    shutil.rmtree(run_dir, ignore_errors=True)
    subprocess.run([exe, "run", run_scene, "--out", run_dir, "--quiet"], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run([exe, "report", run_dir], check=True, stdout=subprocess.DEVNULL)
    html = open(os.path.join(run_dir, "report.html")).read()
    md = open(os.path.join(run_dir, "report.md")).read()
    images = html.count("<img ")
    assert images >= 1, run_dir
    res = subprocess.run([checker, os.path.join(run_dir, "report.html")], capture_output=True,
                         text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"{images}/{images}" in res.stdout, res.stdout
    print(res.stdout.strip())

md = open(os.path.join(out, "report.md")).read()
for text in ["E_macro", "ν", "displacement", "deformed_shape.png", "poisson_field.png",
             "field_errors.png", "boundary_profiles.png"]:
    assert text in md, text
assert "unstable" in open(os.path.join(out + "_unstable", "report.md")).read().lower()

res = subprocess.run([exe, "report", out + "_missing"], capture_output=True, text=True)
assert res.returncode == 3 and len(res.stderr.strip().splitlines()) == 1, res.stderr
