#!/usr/bin/python3
"""The random packing study: which reading of the paper's random specimen, which areas, which
shear-term source and which solver give the improved law's answer, and whether that answer is
independent of the sphere size and the size distribution.

Every number comes from a run made by this script (or, with --reuse, read back from one).
Usage: reports/random_study.py [--demfem build/demfem] [--runs runs/random-study] [--reuse]
       [--skip-fine]   (leave out the 1 cm specimen: about 92,000 spheres)
Writes reports/random-study.md and reports/random-study.csv.
"""
import argparse
import concurrent.futures
import copy
import csv
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "scenes", "paper", "random_nu20_improved.json")

# Variants of the paper-reading specimen: (key, label, changes to the scene).
READINGS = [
    ("alpha_gap_standard_explicit", "α areas, gap bonds (paper reading), standard, explicit",
     {"dem.law": "standard"}),
    ("alpha_gap_improved_explicit", "α areas, gap bonds (paper reading), improved, explicit", {}),
    ("alpha_gap_improved_static", "α areas, gap bonds (paper reading), improved, static",
     {"dem.solver": "static", "dem.static_gain": "always"}),
    ("alpha_cells_improved_static", "α areas, power-face bonds, improved, static",
     {"packing.bonds": "power_faces", "dem.solver": "static", "dem.static_gain": "always"}),
    ("exact_cells_standard_static", "exact cells, standard, static",
     {"packing.bonds": "power_faces", "dem.area_model": "exact", "dem.law": "standard",
      "dem.solver": "static", "dem.static_gain": "always"}),
    ("exact_cells_improved_explicit", "exact cells, improved (stress source = paper), explicit",
     {"packing.bonds": "power_faces", "dem.area_model": "exact"}),
    ("exact_cells_improved_static", "exact cells, improved (stress source = paper), static",
     {"packing.bonds": "power_faces", "dem.area_model": "exact", "dem.solver": "static", "dem.static_gain": "always"}),
    ("exact_cells_centres_static",
     "exact cells, improved (stress source), platens on the centres only, static",
     {"packing.bonds": "power_faces", "dem.area_model": "exact", "dem.solver": "static",
      "dem.static_gain": "always", "dem.platen_contact": "centres"}),
    ("exact_cells_strain_static", "exact cells, improved (strain source), static",
     {"packing.bonds": "power_faces", "dem.area_model": "exact", "dem.solver": "static", "dem.static_gain": "always",
      "dem.shear_source": "strain"}),
]

# Independence: exact cells, static, both sources; (key, label, packing changes).
SPECIMENS = [
    ("lognormal_d4", "log-normal σ 0.49, mean d 4 cm", {"diameter": 0.04, "count": 1439}),
    ("lognormal_d2", "log-normal σ 0.49, mean d 2 cm (paper reading)", {}),
    ("lognormal_d1", "log-normal σ 0.49, mean d 1 cm", {"diameter": 0.01, "count": 92088}),
    ("uniform_d2", "uniform d ± 20 %, mean d 2 cm, porosity 0.36 (clipped)",
     {"distribution": "uniform", "spread": 0.2, "count": 0, "porosity": 0.36}),
]
# Seed scatter of the paper-reading specimen (exact cells, static): the seeds besides the
# paper-reading one, 20150611.
SEEDS = [1, 2, 3]
MEASURES = ["E_error", "nu_diagonal_error", "nu_bonds_error", "nu_faces_error",
            "E_interior_error", "nu_interior_error"]


def set_key(scene, dotted, value):
    node = scene
    keys = dotted.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value


def run(demfem, scene, runs, name, reuse):
    out = os.path.join(runs, name)
    summary = os.path.join(out, "summary.json")
    if reuse and os.path.exists(summary):
        s = json.load(open(summary))
        s["wall"] = s.get("dem", {}).get("wall_seconds", 0)
        return s
    os.makedirs(runs, exist_ok=True)
    path = os.path.join(runs, name + ".json")
    json.dump(scene, open(path, "w"), indent=2)
    print(f"running {name} ...", file=sys.stderr, flush=True)
    start = time.time()
    # One OpenMP thread a run: the runs go --jobs at a time, and more threads than cores make
    # OpenMP's waiting threads spin against each other (an explicit run took six times longer).
    p = subprocess.run([demfem, "run", path, "--out", out, "--quiet"], capture_output=True,
                       text=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
    wall = time.time() - start
    if p.returncode != 0:
        return {"error": p.stderr.strip().splitlines()[-1] if p.stderr.strip() else "failed",
                "wall": wall}
    s = json.load(open(summary))
    s["wall"] = wall
    return s


def pct(x):
    return "—" if x is None else f"{100 * x:+.1f} %"


def outcome(d):
    if d.get("solver") == "static":
        if not d.get("converged"):
            return f"no fixed point found ({d.get('static_iterations')} GMRES its, residual {d.get('static_residual'):.1e})"
        return f"{d.get('static_iterations')} GMRES its"
    if not d.get("stable"):
        return f"**unstable at step {d.get('unstable_step')}**"
    return f"{d.get('steps')} steps" + ("" if d.get("converged") else " (not converged)")


def row_of(key, label, nu, s):
    d = s.get("dem", {})
    r = {"key": key, "label": label, "nu_input": nu, "error": s.get("error"),
         "spheres": d.get("spheres"), "bonds": d.get("bonds"),
         "coordination": d.get("coordination"), "solver": d.get("solver"),
         "outcome": outcome(d) if d else s.get("error"),
         "feedback_gain": d.get("feedback_gain"), "wall_seconds": round(s.get("wall", 0), 1),
         "commit": s.get("demfem", {}).get("commit")}
    for m in MEASURES:
        r[m] = d.get(m)
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demfem", default=os.path.join(ROOT, "build", "demfem"))
    ap.add_argument("--runs", default=os.path.join(ROOT, "runs", "random-study"))
    ap.add_argument("--out", default=os.path.join(ROOT, "reports", "random-study"))
    ap.add_argument("--reuse", action="store_true")
    ap.add_argument("--skip-fine", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    base = json.load(open(BASE))
    base["dem"]["max_steps"] = 40000
    jobs = []
    for nu in (0.2, 0.35):
        for key, label, changes in READINGS:
            sc = copy.deepcopy(base)
            sc["material"]["nu"] = nu
            for k, v in changes.items():
                set_key(sc, k, v)
            name = f"{key}_nu{int(nu * 100)}"
            sc["name"] = name
            jobs.append(("reading", key, label, nu, sc, name))
        # Exact cells, static, both shear-term sources: other specimens, then other seeds.
        variants = [("specimen", key, label, pchanges) for key, label, pchanges in SPECIMENS
                    if not (key == "lognormal_d1" and args.skip_fine)]
        variants += [("seed", f"seed{seed}", f"seed {seed}", {"seed": seed}) for seed in SEEDS]
        for table, key, label, pchanges in variants:
            for source in ("stress", "strain"):
                sc = copy.deepcopy(base)
                sc["material"]["nu"] = nu
                sc["packing"].update(pchanges)
                sc["packing"]["bonds"] = "power_faces"
                sc["dem"].update({"area_model": "exact", "solver": "static",
                                  "shear_source": source})
                name = f"{key}_{source}_nu{int(nu * 100)}"
                sc["name"] = name
                jobs.append((table, f"{key}_{source}", f"{label}, {source} source", nu, sc, name))
    # The 1 cm specimen (92,088 spheres) takes minutes to generate: make it once, then share it.
    fine = [j for j in jobs if j[1].startswith("lognormal_d1")]
    if fine:
        packing_file = os.path.join(args.runs, "lognormal_d1_packing.h5")
        if not os.path.exists(packing_file):
            os.makedirs(args.runs, exist_ok=True)
            gen = copy.deepcopy(fine[0][4])
            gen_path = os.path.join(args.runs, "lognormal_d1_packing.json")
            json.dump(gen, open(gen_path, "w"), indent=2)
            print("generating the 1 cm packing ...", file=sys.stderr, flush=True)
            subprocess.run([args.demfem, "packing", gen_path, "--out", packing_file], check=True,
                           capture_output=True)
        for j in fine:
            j[4]["packing"] = {"kind": "file", "file": os.path.abspath(packing_file),
                               "bonds": "power_faces"}
    results = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(run, args.demfem, j[4], args.runs, j[5], args.reuse): j
                   for j in jobs}
        for f in concurrent.futures.as_completed(futures):
            results[futures[f][5]] = f.result()
    rows = [dict(row_of(j[1], j[2], j[3], results[j[5]]), table=j[0]) for j in jobs]
    write(rows, args.out)


def write(rows, out):
    with open(out + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    commits = sorted({r["commit"] for r in rows if r["commit"]})
    head = ("| variant | spheres | bonds/sphere | outcome | gain | E | ν diag | ν bonds | ν faces | "
            "E interior | ν interior | wall s |")
    rule = "|---|---|---|---|---|---|---|---|---|---|---|---|"

    def line(r):
        if r["error"]:
            return f"| {r['label']} | | | error: {r['error']} |||||||| {r['wall_seconds']} |"
        gain = "" if r["feedback_gain"] is None else f"{r['feedback_gain']:.3f}"
        return (f"| {r['label']} | {r['spheres']} | {r['coordination']:.2f} | {r['outcome']} | "
                f"{gain} | " + " | ".join(pct(r[m]) for m in MEASURES) +
                f" | {r['wall_seconds']} |")

    lines = ["# The random packing: readings, areas, shear-term source, solver", "",
             f"Generated by `reports/random_study.py` (commit {', '.join(commits)}); do not edit "
             "by hand. Errors relative to the input E = 1 GPa and ν. *Gap bonds*: the paper "
             "reading of docs/packings.md (bonds across gaps up to 0.8 mean radii, α areas). "
             "*Exact cells*: `packing.bonds = power_faces` with `dem.area_model = exact`, every "
             "bond a face of the box-clipped power diagram and every face a bond. *Static*: "
             "`dem.solver = static`, the law's fixed point by GMRES; *gain*: the spectral radius "
             "estimate of the lagged update (above 1 the explicit scheme cannot settle). "
             "Interior = spheres two mean diameters from every face. With exact areas the "
             "platens meet every cell that reaches them (`dem.platen_contact = cells`, the "
             "default): a sphere whose cell touches a platen without its centre on the platen "
             "plane is joined to it by a wall bond through that face; *platens on the centres "
             "only* drives just the spheres whose centre lies on a platen plane (docs/dem.md).",
             ""]
    for nu in (0.2, 0.35):
        lines += [f"## Readings and variants, ν = {nu}", "", head, rule]
        lines += [line(r) for r in rows if r["table"] == "reading" and r["nu_input"] == nu]
        lines += ["", f"## Independence of size and distribution (exact cells, static), ν = {nu}",
                  "", head, rule]
        lines += [line(r) for r in rows if r["table"] == "specimen" and r["nu_input"] == nu]
        lines += ["", f"## Seed scatter of the paper-reading specimen (exact cells, static), "
                  f"ν = {nu}", "", head, rule]
        lines += [line(r) for r in rows if r["table"] == "seed" and r["nu_input"] == nu]
        lines.append("")
    with open(out + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {out}.md and {out}.csv", file=sys.stderr)


if __name__ == "__main__":
    main()
