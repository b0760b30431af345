#!/usr/bin/python3
"""What the platens meet in a finished run (docs/dem.md, "Platen contact"): reads RUN/dem.h5.

Prints, per platen, the wall bonds' share of the platen area and of the platen reaction, and
their centre-to-plane distances h / R; the two ends of the diagonal ν measure (the most distant
centres) with their bond count and offset from the platen planes; and, on a lattice (spheres on
the box edges), the lateral displacement of the corner and edge spheres over the uniform field's.
Usage: /usr/bin/python3 tools/platen_cells.py RUN_DIR [RUN_DIR ...]
"""
import json
import os
import sys

import h5py
import numpy as np


def report(run):
    summary = json.load(open(os.path.join(run, "summary.json")))
    nu = summary["demfem"]["scene"]["material"]["nu"]
    strain = summary["demfem"]["scene"].get("load", {}).get("strain", 1e-4)
    f = h5py.File(os.path.join(run, "dem.h5"), "r")
    x, u = f["/spheres/position"][:], f["/spheres/displacement"][:]
    r, z = f["/spheres/radius"][:], f["/spheres/coordination"][:]
    L = f.attrs["box"]
    print(f"{run}: {len(x)} spheres")
    if "/wall_bonds/sphere" in f:
        sphere, side = f["/wall_bonds/sphere"][:], f["/wall_bonds/side"][:]
        area, gap, fn = f["/wall_bonds/area"][:], f["/wall_bonds/gap"][:], f["/wall_bonds/normal_force"][:]
        reaction = {-1: summary["dem"]["reaction_bottom"], 1: summary["dem"]["reaction_top"]}
        for s, name in ((-1, "bottom"), (1, "top")):
            m = side == s
            h = gap[m] / r[sphere[m]]
            print(f"  {name} platen: {m.sum()} wall bonds, {100 * area[m].sum() / (L[0] * L[1]):.1f} % "
                  f"of its area, {100 * fn[m].sum() / reaction[s]:.1f} % of its reaction; h / R "
                  f"{h.min():.2f} to {h.max():.2f}, median {np.median(h):.2f}")
    else:
        print("  no wall bonds")
    # The diagonal ends: the most distant pair among the spheres farthest from the centre.
    far = np.argsort(-np.linalg.norm(x - 0.5 * L, axis=1))[:300]
    d = np.linalg.norm(x[far][:, None] - x[far][None], axis=2)
    a, b = np.unravel_index(d.argmax(), d.shape)
    for i in (far[a], far[b]):
        off = min(x[i, 2], L[2] - x[i, 2]) / r[i]
        print(f"  diagonal end {i}: {int(z[i])} bonds, {off:.2f} R from a platen plane")
    # Lattices: lateral displacement over ν ε (x − L/2) on the corners and box edges.
    on = [np.minimum(np.abs(x[:, k]), np.abs(x[:, k] - L[k])) < 1e-9 * L[k] for k in range(3)]
    corners = on[0] & on[1] & on[2]
    if corners.sum() == 8:
        with np.errstate(divide="ignore", invalid="ignore"):  # the mid-plane has no lateral field
            ratio = u[:, 0] / (nu * strain * (x[:, 0] - 0.5 * L[0]))
        vertical = on[0] & on[1] & ~on[2]
        bottom = on[0] & on[2] & ~on[1]
        mid = vertical & (np.abs(x[:, 2] - 0.5 * L[2]) < 0.26 * L[2])
        print(f"  u_x / uniform field: corners {ratio[corners].mean():.3f}; vertical edges "
              f"{ratio[vertical].min():.3f} to {ratio[vertical].max():.3f} (middle half "
              f"{ratio[mid].min():.3f} to {ratio[mid].max():.3f}); bottom edges (x = 0) "
              f"{ratio[bottom].min():.3f} to {ratio[bottom].max():.3f}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for run in sys.argv[1:]:
        report(run)
