#!/usr/bin/python3
"""What a packing file offers as bonds: the coordination against the gap tolerance, the overlaps,
and the porosity counted three ways (docs/packings.md, "Other readings").

  tools/packing_coordination.py PACKING.h5 [--tolerances 0 0.05 0.1 0.2 0.45 0.8]

A pair is bonded at tolerance t when its gap is at most t (R1 + R2) / 2 (packing.bond_tolerance).
Interior spheres are those whose ball does not reach a face (the authors' code averages its
coordination over such non-skin spheres, docs/kratos-reading.md §15). The union porosity (each
overlap counted once) is estimated by sampling 400,000 points; the other two are exact.
"""
import argparse
import sys

import h5py
import numpy as np
from scipy.spatial import cKDTree


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("packing")
    ap.add_argument("--tolerances", type=float, nargs="*", default=[0, 0.05, 0.1, 0.2, 0.45, 0.8])
    args = ap.parse_args()
    with h5py.File(args.packing, "r") as f:
        x = f["spheres/position"][:]
        r = f["spheres/radius"][:]
        box = np.array(f.attrs["box"]) if "box" in f.attrs else x.max(axis=0)
    n = len(x)
    reach = 2 * r.max() * (1 + max(args.tolerances) / 2 + 0.01)
    pairs = cKDTree(x).query_pairs(reach, output_type="ndarray")
    d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    s = r[pairs[:, 0]] + r[pairs[:, 1]]
    gap = (d - s) / (0.5 * s)  # relative to the pair's mean radius
    inner = np.all((x >= r[:, None]) & (x <= box - r[:, None]), axis=1)
    print(f"{n} spheres, box {box.tolist()}, {inner.sum()} interior")
    print("tolerance  z mean  z interior  spheres without a bond")
    for t in args.tolerances:
        bonded = pairs[gap <= t]
        z = np.bincount(bonded.ravel(), minlength=n)
        print(f"{t:9.3g}  {2 * len(bonded) / n:6.2f}  {z[inner].mean():10.2f}  {np.sum(z == 0)}")
    overlap = -gap[gap < 0]
    if len(overlap):
        print(f"overlaps: {len(overlap)} pairs, mean {overlap.mean():.4f}, max {overlap.max():.4f} "
              "of the pair's mean radius")
    full = 1 - np.sum(4 / 3 * np.pi * r ** 3) / np.prod(box)
    rng = np.random.default_rng(0)
    points = rng.random((400000, 3)) * box
    dist, idx = cKDTree(x).query(points, k=12)
    union = 1 - np.mean(np.any(dist < r[idx], axis=1))
    print(f"porosity: full spheres {full:.4f}, union (sampled) {union:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
