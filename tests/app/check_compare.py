"""The comparison stage end to end: `demfem run` on a small scene with the FEM writes compare.h5
and the compare section; the figures are recomputed here with numpy from dem.h5 and fem.h5
(an independent least-squares rigid fit); `demfem compare` on the finished run gives the same
numbers; a run without the FEM is refused with one line and exit 3."""
import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

exe, scene, out = sys.argv[1:4]
shutil.rmtree(out, ignore_errors=True)
subprocess.run([exe, "run", scene, "--out", out, "--quiet"], check=True, stdout=subprocess.DEVNULL)
summary = json.load(open(os.path.join(out, "summary.json")))
c = summary["compare"]
for key in ["displacement_error_l2", "displacement_error_max", "displacement_error_l2_interior",
            "strain_error_l2", "stress_error_l2", "stress_error_l2_interior", "nu_field_mean",
            "nu_field_fem_mean", "E_error_vs_input", "E_error_vs_fem", "nu_faces_error_vs_fem"]:
    assert c[key] is not None and np.isfinite(c[key]), key

with h5py.File(os.path.join(out, "dem.h5")) as f:
    x = f["spheres/position"][...]
    u_dem = f["spheres/displacement"][...]
with h5py.File(os.path.join(out, "fem.h5")) as f:
    u_fem = f["points/displacement"][...]
    assert np.allclose(f["points/position"][...], x, atol=1e-12)

# independent rigid fit: d = t + w x r, solved by lstsq on the stacked 3n x 6 system
d = u_dem - u_fem
r = x - x.mean(axis=0)
n = len(x)
a = np.zeros((3 * n, 6))
for k in range(3):
    a[k::3, k] = 1
a[0::3, 4], a[0::3, 5] = r[:, 2], -r[:, 1]
a[1::3, 3], a[1::3, 5] = -r[:, 2], r[:, 0]
a[2::3, 3], a[2::3, 4] = r[:, 1], -r[:, 0]
p, *_ = np.linalg.lstsq(a, d.reshape(-1), rcond=None)
e = d - (a @ p).reshape(n, 3)
l2 = np.sqrt((e**2).sum() / (u_fem**2).sum())
emax = np.linalg.norm(e, axis=1).max() / np.linalg.norm(u_fem, axis=1).max()
assert abs(l2 - c["displacement_error_l2"]) < 1e-9 * max(1, l2), (l2, c["displacement_error_l2"])
assert abs(emax - c["displacement_error_max"]) < 1e-9, (emax, c["displacement_error_max"])
E = summary["demfem"]["scene"]["material"]["E"]
assert abs(c["E_error_vs_input"] - (summary["dem"]["E_macro"] / E - 1)) < 1e-12
assert abs(c["E_error_vs_fem"] - (summary["dem"]["E_macro"] / summary["fem"]["E_macro"] - 1)) < 1e-12

with h5py.File(os.path.join(out, "compare.h5")) as f:
    assert f["spheres/displacement_error"].shape == (n, 3)
    assert np.allclose(f["spheres/displacement_error"][...], e, atol=1e-15)
    for name in ["strain_error", "stress_error", "nu_dem", "nu_fem", "interior"]:
        assert f["spheres/" + name].shape == (n,), name
    assert int(f["spheres/interior"][...].sum()) == c["interior_spheres"]
    for g in ["platen", "side"]:
        assert f[f"profiles/{g}/distance"].shape[0] > 0, g
        assert f[f"profiles/{g}/count"][...].sum() > 0, g

import meshio  # noqa: E402  (what ParaView opens)
mesh = meshio.read(os.path.join(out, "compare.xdmf"))
assert mesh.points.shape == (n, 3)
assert mesh.point_data["stress_error"].shape == (n,)

# rerun the stage alone: same figures
before = c
subprocess.run([exe, "compare", out], check=True, stdout=subprocess.DEVNULL)
after = json.load(open(os.path.join(out, "summary.json")))["compare"]
for key, value in before.items():
    assert after[key] == value, (key, value, after[key])

# refusals: a DEM-only run, a missing directory
dem_only = out + "_dem_only"
shutil.rmtree(dem_only, ignore_errors=True)
subprocess.run([exe, "dem", scene, "--out", dem_only, "--quiet"], check=True,
               stdout=subprocess.DEVNULL)
for target, word in [(dem_only, "fem"), (out + "_missing", "no such run directory")]:
    res = subprocess.run([exe, "compare", target], capture_output=True, text=True)
    assert res.returncode == 3, (target, res.returncode, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], res.stderr
assert not os.path.exists(os.path.join(dem_only, "compare.h5"))
print("compare: displacement L2 %.4f, stress L2 %.4f, recomputed independently" % (l2, c["stress_error_l2"]))
