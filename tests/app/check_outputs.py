"""Runs a small scene and reads its outputs with real readers: summary.json keys, the HDF5
fields with h5py, and the XDMF files with meshio (what ParaView opens)."""
import json
import math
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

exe, scene, out = sys.argv[1:4]
shutil.rmtree(out, ignore_errors=True)
subprocess.run([exe, "run", scene, "--out", out, "--quiet"], check=True)
summary = json.load(open(os.path.join(out, "summary.json")))
dem = summary["dem"]
for key in ["E_macro", "E_error", "nu_diagonal", "nu_bonds", "nu_faces", "spheres", "bonds",
            "coordination", "steps", "stable", "wall_seconds"]:
    assert key in dem, key
assert dem["stable"] is True
for key in ["commit", "compiler", "threads", "seed", "scene"]:
    assert key in summary["demfem"], key
n, m = dem["spheres"], dem["bonds"]
assert n == 6**3 + 5**3, n

with h5py.File(os.path.join(out, "dem.h5")) as f:
    assert f["spheres/position"].shape == (n, 3)
    assert f["spheres/stress"].shape == (n, 9)
    assert f["bonds/pairs"].shape == (m, 2)
    u = f["spheres/displacement"][...]
    stress = f["spheres/stress"][...].reshape(n, 3, 3)
    assert np.all(np.isfinite(u))
    assert np.allclose(stress, stress.transpose(0, 2, 1))
    # platens moved by ε Lz / 2 each, towards each other
    z = f["spheres/position"][:, 2]
    top = z > 0.1 - 1e-9
    assert np.allclose(u[top, 2], -0.5e-4 * 0.1, rtol=1e-9)

import meshio  # noqa: E402  (Debian's python3-meshio)

mesh = meshio.read(os.path.join(out, "dem.xdmf"))
assert mesh.points.shape == (n, 3), mesh.points.shape
assert "displacement" in mesh.point_data and mesh.point_data["displacement"].shape == (n, 3)
assert "radius" in mesh.point_data
assert np.allclose(mesh.point_data["displacement"], u)
bonds = meshio.read(os.path.join(out, "dem_bonds.xdmf"))
assert bonds.cells[0].data.shape == (m, 2)
assert "normal_force" in bonds.cell_data
print(f"1 passed, 0 failed: {n} spheres, {m} bonds, E error {100 * dem['E_error']:+.2f} %, "
      f"nu bonds {dem['nu_bonds']:.4f}")
