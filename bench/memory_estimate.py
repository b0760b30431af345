#!/usr/bin/python3
"""The cost estimate (apps/cost_estimate.cc, printed by `demfem validate`) against the memory runs
really take: for each scene, the estimate's peak and the peak resident set size (getrusage of the
child, `ru_maxrss`) of the run, less that of the same run on a tiny specimen (the libraries,
MPI and the code's pages: what the estimate does not count). Writes the table docs/reliability.md
quotes (markdown on stdout).

Usage: /usr/bin/python3 bench/memory_estimate.py [--demfem build/demfem] [--out runs/memory]
Each run takes seconds to a minute on one core (OMP_NUM_THREADS=1); nothing is kept but the
scenes and summaries under --out.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GIB = 1024.0 ** 3


def scene(name, size, packing, dem=None, fem=None, command="run"):
    s = {"name": name, "specimen": {"size": [size] * 3}, "packing": packing,
         "material": {"E": 1e9, "nu": 0.2, "density": 2500},
         "dem": dict({"law": "improved", "area_model": "alpha"}, **(dem or {})),
         "load": {"kind": "ucs", "platens": "frictionless", "strain": 1e-4}}
    if fem is not None:
        s["fem"] = dict({"enabled": True}, **fem)
    return {"name": name, "scene": s, "command": command}


# (label, scene at the measured size, the same scene on a tiny specimen: the baseline)
STAGGERED = {"kind": "staggered", "diameter": 0.02}
CARTESIAN = {"kind": "cartesian", "diameter": 0.02}
RANDOM = {"kind": "random", "diameter": 0.02, "seed": 3}
CASES = [
    ("DEM explicit, staggered", scene("explicit", 0.4, STAGGERED),
     scene("explicit_tiny", 0.04, STAGGERED)),
    ("DEM explicit, cartesian", scene("explicit_cartesian", 0.5, CARTESIAN),
     scene("explicit_cartesian_tiny", 0.04, CARTESIAN)),
    ("DEM static, staggered", scene("static", 0.5, STAGGERED, {"solver": "static"}),
     scene("static_tiny", 0.04, STAGGERED, {"solver": "static"})),
    ("DEM static, cartesian", scene("static_cartesian", 0.6, CARTESIAN, {"solver": "static"}),
     scene("static_cartesian_tiny", 0.04, CARTESIAN, {"solver": "static"})),
    ("DEM explicit, random (generated)", scene("explicit_random", 0.35, RANDOM),
     scene("explicit_random_tiny", 0.08, RANDOM)),
    ("DEM explicit, exact areas (CGAL)",
     scene("exact_explicit", 0.4, STAGGERED, {"area_model": "exact"}),
     scene("exact_explicit_tiny", 0.04, STAGGERED, {"area_model": "exact"})),
    ("areas only (CGAL), staggered, `demfem areas`",
     scene("areas", 0.4, STAGGERED, {"area_model": "exact"}, command="areas"),
     scene("areas_tiny", 0.04, STAGGERED, {"area_model": "exact"}, command="areas")),
    ("areas only (CGAL), random, `demfem areas`",
     scene("areas_random", 0.35, RANDOM, {"area_model": "exact"}, command="areas"),
     scene("areas_random_tiny", 0.08, RANDOM, {"area_model": "exact"}, command="areas")),
    ("DEM static, exact areas (CGAL)",
     scene("exact", 0.4, STAGGERED, {"solver": "static", "area_model": "exact"}),
     scene("exact_tiny", 0.04, STAGGERED, {"solver": "static", "area_model": "exact"})),
    ("FEM only (Q1, AMG; `dem.enabled` false)",
     scene("fem", 0.1, STAGGERED, {"enabled": False}, {"initial_refinement": 5}),
     scene("fem_tiny", 0.1, STAGGERED, {"enabled": False}, {"initial_refinement": 1})),
    ("DEM static + FEM (Q1, AMG, refinement 4)",
     scene("static_fem", 0.3, STAGGERED, {"solver": "static"}, {"initial_refinement": 4}),
     scene("static_fem_tiny", 0.04, STAGGERED, {"solver": "static"}, {"initial_refinement": 1})),
]


def measure(demfem, case, out, env):
    path = os.path.join(out, case["name"] + ".json")
    json.dump(case["scene"], open(path, "w"), indent=1)
    v = subprocess.run([demfem, "validate", path], capture_output=True, text=True, env=env)
    if v.returncode != 0:
        sys.exit(f"memory_estimate: error: validate {path}: {v.stderr.strip()}")
    gib = {k: float(x) * GIB for k, x in re.findall(r"(\w+) ([0-9.e+-]+) GiB", v.stdout)}
    # `demfem areas` runs the packing and the areas stage only
    estimate = gib["peak"] if case["command"] == "run" else gib["packing"] + gib["areas"]
    run_dir = os.path.join(out, case["name"])
    shutil.rmtree(run_dir, ignore_errors=True)
    cmd = [demfem, case["command"], path, "--out", run_dir]
    if case["command"] == "run":
        cmd.append("--quiet")
    # /usr/bin/time -v on the child: its peak RSS alone, whatever else this script ran.
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        sys.exit(f"memory_estimate: error: {' '.join(cmd)}: {p.stderr.strip()[-1500:]}")
    rss = float(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1))
    seconds = re.search(r"Elapsed \(wall clock\) time.*: ([0-9:.]+)", p.stderr).group(1)
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    return estimate, rss * 1024, summary, seconds


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demfem", default=os.path.join(ROOT, "build", "demfem"))
    ap.add_argument("--out", default=os.path.join(ROOT, "runs", "memory"))
    ap.add_argument("--only", nargs="*", help="scene names (the measured ones) to run")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", CI="true")
    rows = []
    for label, big, tiny in CASES:
        if args.only and big["name"] not in args.only:
            continue
        estimate, rss, summary, seconds = measure(args.demfem, big, args.out, env)
        tiny_estimate, tiny_rss, _, _ = measure(args.demfem, tiny, args.out, env)
        spheres = summary.get("packing", {}).get("spheres") or summary.get("dem", {}).get("spheres")
        bonds = summary.get("dem", {}).get("bonds")
        dofs = summary.get("fem", {}).get("dofs")
        data = rss - tiny_rss
        est = estimate - tiny_estimate
        rows.append((label, spheres, bonds, dofs, est, data, rss, seconds))
        if spheres:
            print(f"  {data / spheres:.0f} B a sphere above the tiny run, "
                  f"{(bonds or 0) / spheres:.2f} bonds a sphere", file=sys.stderr)
        print(f"{label}: estimate {est / 2**20:.1f} MiB, measured {data / 2**20:.1f} MiB above "
              f"the tiny run ({rss / 2**20:.1f} MiB peak RSS), {seconds}", file=sys.stderr)
    print("| scene | spheres | bonds | FEM DoFs | estimate | measured (peak RSS − tiny run) | "
          "estimate / measured | peak RSS | wall |")
    print("|---|---|---|---|---|---|---|---|---|")
    for label, spheres, bonds, dofs, est, data, rss, seconds in rows:
        ratio = f"{est / data:.2f}" if data > 0 else "n/a"
        print(f"| {label} | {spheres or '–'} | {bonds or '–'} | {dofs or '–'} | "
              f"{est / 2**20:.1f} MiB | {data / 2**20:.1f} MiB | {ratio} | "
              f"{rss / 2**20:.0f} MiB | {seconds} |")


if __name__ == "__main__":
    main()
