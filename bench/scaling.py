#!/usr/bin/python3
"""Scaling study of the two DEM solvers on staggered cubes (d = 2 cm, improved law, α areas):
time per explicit step, explicit steps and time to the answer, static time to the answer, and
peak memory, against the sphere count; power-law exponents fitted in log-log.

Usage: bench/scaling.py [--demfem build/demfem] [--sides 5 10 20 40 80] [--answer-up-to 40]
       [--static-up-to 80]
Writes reports/scaling.md and reports/scaling.csv (runs under runs/scaling/).
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def scene(side, solver, fixed_steps=None):
    L = round(0.02 * (side - 1), 6)
    s = {"name": f"staggered{side}_{solver}", "specimen": {"size": [L, L, L]},
         "packing": {"kind": "staggered", "diameter": 0.02},
         "material": {"E": 1.0e9, "nu": 0.2, "density": 2500},
         "dem": {"law": "improved", "area_model": "alpha", "solver": solver},
         "load": {"kind": "ucs", "platens": "frictionless", "strain": 1e-4},
         "output": {"fields": False}}
    if fixed_steps:
        s["dem"].update({"max_steps": fixed_steps, "tolerance": 1e-30})
        s["name"] += f"_{fixed_steps}steps"
    return s


def run(exe, sc, runs):
    os.makedirs(runs, exist_ok=True)
    path = os.path.join(runs, sc["name"] + ".json")
    out = os.path.join(runs, sc["name"])
    json.dump(sc, open(path, "w"), indent=2)
    print(f"running {sc['name']} ...", file=sys.stderr, flush=True)
    p = subprocess.run(["/usr/bin/time", "-v", exe, "dem", path, "--out", out, "--quiet"],
                       capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"{sc['name']}: exit {p.returncode}: {p.stderr[-400:]}")
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1))
    d = json.load(open(os.path.join(out, "summary.json")))["dem"]
    d["peak_rss_mb"] = rss_kb / 1024
    return d


def fit(xs, ys):
    xs, ys = np.array(xs, float), np.array(ys, float)
    ok = (xs > 0) & (ys > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(xs[ok]), np.log(ys[ok]), 1)[0])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demfem", default=os.path.join(ROOT, "build", "demfem"))
    ap.add_argument("--sides", type=int, nargs="+", default=[5, 10, 20, 40, 80])
    ap.add_argument("--answer-up-to", type=int, default=40)
    ap.add_argument("--static-up-to", type=int, default=80)
    ap.add_argument("--runs", default=os.path.join(ROOT, "runs", "scaling"))
    ap.add_argument("--out", default=os.path.join(ROOT, "reports", "scaling"))
    args = ap.parse_args()
    rows = []
    for side in args.sides:
        step = run(args.demfem, scene(side, "explicit", fixed_steps=200), args.runs)
        row = {"side": side, "spheres": step["spheres"], "bonds": step["bonds"],
               "explicit_s_per_step": step["solve_seconds"] / step["steps"],
               "bond_steps_per_s": step["bond_steps_per_second"],
               "peak_rss_mb_explicit": step["peak_rss_mb"]}
        if side <= args.answer_up_to:
            a = run(args.demfem, scene(side, "explicit"), args.runs)
            row.update({"explicit_steps": a["steps"], "explicit_converged": a["converged"],
                        "explicit_answer_s": a["solve_seconds"], "explicit_E_error": a["E_error"]})
        if side <= args.static_up_to:
            st = run(args.demfem, scene(side, "static"), args.runs)
            row.update({"static_answer_s": st["solve_seconds"], "static_factor_s": st["factor_seconds"],
                        "static_springs": st.get("static_spring_solver", "direct"),
                        "static_iterations": st["static_iterations"], "static_E_error": st["E_error"],
                        "peak_rss_mb_static": st["peak_rss_mb"]})
        rows.append(row)
    keys = sorted({k for r in rows for k in r}, key=lambda k: list(rows[-1]).index(k) if k in rows[-1] else 99)
    with open(args.out + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    N = [r["spheres"] for r in rows]

    def col(k):
        return [r.get(k) for r in rows]

    def multigrid(k):
        pts = [(r["spheres"], r[k]) for r in rows
               if r.get(k) is not None and r.get("static_springs") == "multigrid"]
        return [p[0] for p in pts], [p[1] for p in pts]

    def sub(k):
        pts = [(r["spheres"], r[k]) for r in rows if r.get(k) is not None]
        return [p[0] for p in pts], [p[1] for p in pts]

    mem = [(r["spheres"], r["bonds"], r["peak_rss_mb_explicit"]) for r in rows]
    big = mem[-1]
    # Memory per bond: the slope of peak RSS between the two largest runs, which removes the
    # program's fixed cost (MPI, deal.II and HDF5 initialisation: about 160 MB).
    bytes_per_bond = (mem[-1][2] - mem[-2][2]) * 2**20 / (mem[-1][1] - mem[-2][1])
    bonds_per_sphere = big[1] / big[0]
    lines = ["# Scaling of the DEM solvers", "",
             "Generated by `bench/scaling.py` on this 2-core machine (OpenMP threads: "
             f"{os.environ.get('OMP_NUM_THREADS', 'all')}). Staggered cubes, d = 2 cm, improved "
             "law, α areas, ν = 0.2, frictionless UCS; time per step from 200 fixed steps; the "
             "answer at the default tolerances (explicit: unbalanced ratio 1e-6; static: GMRES "
             "1e-10). Static setup: the spring factor or the multigrid hierarchy.", "",
             "| side | spheres | bonds | s / explicit step | bond-steps/s | explicit steps to answer | explicit s to answer | static s to answer | static springs | static setup s | peak MB explicit | peak MB static |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        def g(k, f="{:.3g}"):
            v = r.get(k)
            return "—" if v is None else f.format(v)
        lines.append(f"| {r['side']} | {r['spheres']} | {r['bonds']} | {g('explicit_s_per_step')} | "
                     f"{g('bond_steps_per_s', '{:.3g}')} | {g('explicit_steps', '{}')} | {g('explicit_answer_s')} | "
                     f"{g('static_answer_s')} | {r.get('static_springs', '—')} | {g('static_factor_s')} | "
                     f"{g('peak_rss_mb_explicit', '{:.0f}')} | "
                     f"{g('peak_rss_mb_static', '{:.0f}')} |")
    lines += ["", "Fitted exponents (time ∝ N^p, least squares in log-log):", "",
              f"- explicit time per step: p = {fit(N, col('explicit_s_per_step')):.2f}",
              f"- explicit steps to the answer: p = {fit(*sub('explicit_steps')):.2f} (the damping "
              "and ramp scale with the fundamental period, which grows like N^(1/3))",
              f"- explicit time to the answer: p = {fit(*sub('explicit_answer_s')):.2f}",
              f"- static time to the answer: p = {fit(*sub('static_answer_s')):.2f} over all "
              "sizes; with the multigrid spring solver (above 50,000 unknowns, `docs/dem.md`) "
              f"p = {fit(*multigrid('static_answer_s')):.2f}",
              f"- static setup (the multigrid hierarchy, from the spring matrix): "
              f"p = {fit(*multigrid('static_factor_s')):.2f}",
              f"- memory of the explicit run: {bytes_per_bond:.0f} bytes per bond, i.e. "
              f"{bytes_per_bond * bonds_per_sphere:.0f} per sphere with {bonds_per_sphere:.1f} "
              "bonds per sphere (slope of the peak RSS between the two largest runs; model, "
              "state, scratch and the bond search's temporaries)", ""]
    # The distributed section belongs to bench/distributed_scaling.py: kept as it is.
    kept = ""
    if os.path.exists(args.out + ".md"):
        old = open(args.out + ".md").read()
        begin = "<!-- distributed: written by bench/distributed_scaling.py -->"
        if begin in old:
            kept = old[old.index(begin):]
    with open(args.out + ".md", "w") as f:
        f.write("\n".join(lines) + "\n" + kept)
    print(f"wrote {args.out}.md and {args.out}.csv", file=sys.stderr)


if __name__ == "__main__":
    main()
