#!/usr/bin/python3
"""Runs the paper's 12 scenes (Tables 2 and 3) and writes reports/paper-tables.md and .csv.

Every number in the tables comes from a run made by this script; nothing is edited by hand.
Usage: reports/paper_tables.py [--demfem build/demfem] [--runs runs/paper] [--only NAME ...]
"""
import argparse
import concurrent.futures
import csv
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The paper's errors in percent: (E, nu) per (packing, law, nu).
PAPER = {
    ("cartesian", "standard", 0.2): (-0.6, -100.0), ("cartesian", "improved", 0.2): (-0.6, 1.45),
    ("staggered", "standard", 0.2): (-20.8, -43.0), ("staggered", "improved", 0.2): (0.7, 0.4),
    ("random", "standard", 0.2): (-22.0, -29.0), ("random", "improved", 0.2): (-1.2, -3.0),
    ("cartesian", "standard", 0.35): (-0.6, -100.0), ("cartesian", "improved", 0.35): (-0.6, 0.22),
    ("staggered", "standard", 0.35): (-23.0, -64.0), ("staggered", "improved", 0.35): (0.7, -2.9),
    ("random", "standard", 0.35): (-24.5, -63.0), ("random", "improved", 0.35): (-1.2, -5.1),
}
# The ν measure the paper quotes: the longest diagonal, except on the staggered packing where
# it quotes the bond average (Section 4.3).
PAPER_MEASURE = {"cartesian": "nu_diagonal", "staggered": "nu_bonds", "random": "nu_diagonal"}
PACKINGS = ["cartesian", "staggered", "random"]
KRATOS_BUDGET = 6000  # explicit steps of an authors'-reading run
LAWS = ["standard", "improved"]


def scene_name(packing, nu, law):
    return f"{packing}_nu{int(round(nu * 100)):02d}_{law}"


def run(demfem, scene, out, threads=None):
    start = time.time()
    env = dict(os.environ, OMP_NUM_THREADS=str(threads)) if threads else None
    p = subprocess.run([demfem, "run", scene, "--out", out, "--quiet"], capture_output=True,
                       text=True, env=env)
    wall = time.time() - start
    if p.returncode != 0:
        return {"error": p.stderr.strip(), "wall": wall}
    s = json.load(open(os.path.join(out, "summary.json")))
    s["wall"] = wall
    return s


def variant_scene(args, scene, name, suffix, changes):
    """Writes the scene with `changes` merged into its sections as RUNS-SUFFIX/NAME.json;
    returns (scene file, run directory)."""
    out_root = args.runs + "-" + suffix
    os.makedirs(out_root, exist_ok=True)
    scene_json = json.load(open(scene))
    for section, values in changes.items():
        scene_json[section].update(values)
    path = os.path.join(out_root, name + ".json")
    json.dump(scene_json, open(path, "w"), indent=2)
    return path, os.path.join(out_root, name)


def run_all(args, jobs):
    """Runs (or with --reuse reads) every (key, scene, out) job, `args.jobs` at a time with one
    OpenMP thread each (or one at a time with all threads); longest first."""
    results = {}
    todo = []
    for key, scene, out in jobs:
        if args.reuse and os.path.exists(os.path.join(out, "summary.json")):
            s = json.load(open(os.path.join(out, "summary.json")))
            s["wall"] = s.get("dem", {}).get("wall_seconds", 0)
            results[key] = s
        else:
            todo.append((key, scene, out))
    # the cartesian cube is four times the others: start it first
    todo.sort(key=lambda j: 0 if "cartesian" in j[0][0] else 1)
    threads = 1 if args.jobs > 1 else None

    def one(job):
        key, scene, out = job
        print(f"running {key[0]} ({key[1]}) ...", file=sys.stderr, flush=True)
        return key, run(args.demfem, scene, out, threads)
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for key, s in pool.map(one, todo):
            results[key] = s
    return results


def pct(x):
    return "—" if x is None else f"{100 * x:+.1f} %"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demfem", default=os.path.join(ROOT, "build", "demfem"))
    ap.add_argument("--runs", default=os.path.join(ROOT, "runs", "paper"))
    ap.add_argument("--out", default=os.path.join(ROOT, "reports", "paper-tables"))
    ap.add_argument("--reuse", action="store_true", help="read existing runs instead of rerunning")
    ap.add_argument("--jobs", type=int, default=2,
                    help="runs at a time (each with one OpenMP thread when more than one)")
    args = ap.parse_args()
    start = time.time()
    # Each scene three ways: as given (α areas); on the exact power-diagram areas; and on exact
    # cells solved statically (bonds = power-diagram faces, exact areas, the law's fixed point by
    # GMRES).
    jobs, names = [], []
    for nu in (0.2, 0.35):
        for packing in PACKINGS:
            for law in LAWS:
                name = scene_name(packing, nu, law)
                scene = os.path.join(ROOT, "scenes", "paper", name + ".json")
                names.append((name, packing, law, nu))
                jobs.append(((name, "alpha"), scene, os.path.join(args.runs, name)))
                jobs.append(((name, "exact"), *variant_scene(args, scene, name, "exact",
                                                              {"dem": {"area_model": "exact"}})))
                cells = {"packing": {"bonds": "power_faces"},
                         "dem": {"area_model": "exact", "solver": "static"}}
                jobs.append(((name, "cells"), *variant_scene(args, scene, name, "cells", cells)))
                if law == "improved":  # the shear term from the strain of the surroundings
                    jobs.append(((name, "cells_strain"), *variant_scene(
                        args, scene, name, "cells-strain",
                        {**cells, "dem": {**cells["dem"], "shear_source": "strain"}})))
                # The authors' reading of the method (dem.reading = kratos, docs/dem.md), explicit,
                # within a step budget: their bond dashpots damp the lowest modes weakly, so a
                # run is stable, exploding or bounded short of the tolerance at the budget (the
                # budget is past the step where demfem's reading explodes on every cell).
                jobs.append(((name, "kratos"), *variant_scene(
                    args, scene, name, "kratos",
                    {"dem": {"reading": "kratos", "max_steps": KRATOS_BUDGET}})))
                if packing == "random":  # the platens touching only the centres on their planes
                    jobs.append(((name, "cells_centres"), *variant_scene(
                        args, scene, name, "cells-centres",
                        {**cells, "dem": {**cells["dem"], "platen_contact": "centres"}})))
    results = run_all(args, jobs)
    rows = []
    for name, packing, law, nu in names:
        s = results[(name, "alpha")]
        d = s.get("dem", {})
        xd = results[(name, "exact")].get("dem", {})
        cd = results[(name, "cells")].get("dem", {})
        sd = results.get((name, "cells_strain"), {}).get("dem", {})
        pd = results.get((name, "cells_centres"), {}).get("dem", {})
        kd = results.get((name, "kratos"), {}).get("dem", {})
        measure = PAPER_MEASURE[packing]
        row = {
            "scene": name, "packing": packing, "law": law, "nu_input": nu,
            "paper_E_error_pct": PAPER[(packing, law, nu)][0],
            "paper_nu_error_pct": PAPER[(packing, law, nu)][1],
            "stable": d.get("stable"), "unstable_step": d.get("unstable_step"),
            "spheres": d.get("spheres"), "bonds": d.get("bonds"),
            "coordination": d.get("coordination"), "steps": d.get("steps"),
            "converged": d.get("converged"), "nu_measure": measure,
            "E_error": d.get("E_error"), "nu_error": d.get(measure + "_error"),
            "nu_diagonal_error": d.get("nu_diagonal_error"),
            "nu_bonds_error": d.get("nu_bonds_error"),
            "nu_bonds_median_error": d.get("nu_bonds_median_error"),
            "nu_bonds_fit_error": d.get("nu_bonds_fit_error"),
            "nu_bonds_p10": d.get("nu_bonds_p10"), "nu_bonds_p90": d.get("nu_bonds_p90"),
            "nu_faces_error": d.get("nu_faces_error"),
            "E_interior_error": d.get("E_interior_error"),
            "nu_interior_error": d.get("nu_interior_error"),
            "exact_stable": xd.get("stable"), "exact_unstable_step": xd.get("unstable_step"),
            "exact_E_error": xd.get("E_error"), "exact_nu_error": xd.get(measure + "_error"),
            "cells_converged": cd.get("converged"),
            "cells_E_error": cd.get("E_error"), "cells_nu_error": cd.get(measure + "_error"),
            "cells_nu_faces_error": cd.get("nu_faces_error"),
            "cells_E_interior_error": cd.get("E_interior_error"),
            "cells_nu_interior_error": cd.get("nu_interior_error"),
            "cells_wall_bonds": cd.get("wall_bonds"),
            "cells_solve_seconds": cd.get("solve_seconds"),
            "cells_strain_converged": sd.get("converged"),
            "cells_strain_E_error": sd.get("E_error"),
            "cells_strain_nu_error": sd.get(measure + "_error"),
            "cells_strain_nu_faces_error": sd.get("nu_faces_error"),
            "cells_centres_converged": pd.get("converged"),
            "cells_centres_E_error": pd.get("E_error"),
            "cells_centres_nu_error": pd.get(measure + "_error"),
            "cells_centres_E_interior_error": pd.get("E_interior_error"),
            "kratos_stable": kd.get("stable"), "kratos_unstable_step": kd.get("unstable_step"),
            "kratos_converged": kd.get("converged"), "kratos_steps": kd.get("steps"),
            "kratos_unbalanced_ratio": kd.get("unbalanced_ratio"),
            "kratos_E_error": kd.get("E_error"), "kratos_nu_error": kd.get(measure + "_error"),
            "kratos_nu_faces_error": kd.get("nu_faces_error"),
            "wall_seconds": round(s.get("wall", 0), 1), "error": s.get("error"),
            "commit": s.get("demfem", {}).get("commit"),
        }
        rows.append(row)
    write(rows, args.out)
    print(f"paper_tables: {len(jobs)} runs in {(time.time() - start) / 60:.1f} min", file=sys.stderr)


def differences(rows):
    """Where the random packing's figures differ from the paper's, and what the runs show
    causes it: every number is read from the rows."""
    out = ["## Where the random packing differs from the paper, and why", ""]
    for nu in (0.2, 0.35):
        r = next((x for x in rows if x["packing"] == "random" and x["law"] == "improved"
                  and x["nu_input"] == nu), None)
        st = next((x for x in rows if x["packing"] == "random" and x["law"] == "standard"
                   and x["nu_input"] == nu), None)
        if r is None or st is None:
            continue
        items = [f"**ν = {nu}.**"]
        if not r["stable"]:
            items.append(
                f"The improved law on the paper's reading (gap bonds, α areas) explodes at step "
                f"{r['unstable_step']}, where the paper reports E {r['paper_E_error_pct']:+.1f} % and ν "
                f"{r['paper_nu_error_pct']:+.1f} %: on those areas the law has no fixed point (the "
                "lagged update's gain is above 1, reports/random-study.md), so no solver can settle it.")
        if r["cells_converged"]:
            items.append(
                f"On exact cells it gives E {pct(r['cells_E_error'])} and ν {pct(r['cells_nu_error'])} "
                f"(diagonal; {pct(r['cells_nu_faces_error'])} by the side faces), the interior "
                f"E {pct(r['cells_E_interior_error'])} and ν {pct(r['cells_nu_interior_error'])}.")
        if r["cells_centres_converged"] and r["cells_converged"]:
            items.append(
                "With the platens driving only the spheres whose centres lie on their planes "
                f"(`platen_contact = centres`) the same cells give E {pct(r['cells_centres_E_error'])} "
                f"while the interior keeps {pct(r['cells_centres_E_interior_error'])}: the "
                f"{r['cells_wall_bonds']} cells that reach a platen without their centre on it carry "
                "no load there, a soft layer at each platen. Their wall bonds remove it "
                f"(E {pct(r['cells_centres_E_error'])} → {pct(r['cells_E_error'])}).")
        if r["cells_strain_converged"]:
            items.append(
                f"The strain source of the shear term gives E {pct(r['cells_strain_E_error'])} and ν "
                f"{pct(r['cells_strain_nu_error'])} on the same cells.")
        if st["stable"]:
            items.append(
                f"The standard law keeps large deficits: E {pct(st['E_error'])} and ν "
                f"{pct(st['nu_error'])} on the paper's reading (the paper: "
                f"{st['paper_E_error_pct']:+.1f} % and {st['paper_nu_error_pct']:+.1f} %), E "
                f"{pct(st['cells_E_error'])} and ν {pct(st['cells_nu_error'])} on exact cells; its "
                "E deficit depends on the bonds and areas, which the paper does not fix.")
        out += ["- " + " ".join(items)]
    out += seed_scatter()
    return out


def seed_scatter():
    """The seed table of reports/random-study.csv (exact cells, static), if it exists."""
    path = os.path.join(ROOT, "reports", "random-study.csv")
    if not os.path.exists(path):
        return ["- The diagonal ν is Eq. 26 between two spheres only; reports/random_study.py "
                "measures its scatter over seeds.", ""]
    rows = [r for r in csv.DictReader(open(path)) if r.get("table") == "seed" and not r["error"]]
    out = []
    for source in ("stress", "strain"):
        for nu in ("0.2", "0.35"):
            sel = [r for r in rows if r["key"].endswith("_" + source) and r["nu_input"] == nu]
            if not sel:
                continue
            span = lambda m: (f"{100 * min(float(r[m]) for r in sel):+.1f} % to "
                              f"{100 * max(float(r[m]) for r in sel):+.1f} %")
            out.append(f"{source} source at ν = {nu}: E {span('E_error')}, ν diagonal "
                       f"{span('nu_diagonal_error')}, ν faces {span('nu_faces_error')}")
    if not out:
        return [""]
    return ["- Other seeds of the same specimen (exact cells, static; " +
            f"{len({r['key'].split('_')[0] for r in rows})} seeds, reports/random-study.md): " +
            "; ".join(out) + ". The diagonal ν is Eq. 26 between two spheres only: a corner "
            "sphere held by a few bonds can move it by tens of per cent.", ""]


def spread(r):
    """The 10th to 90th percentile of the per-bond ν (Eq. 26 on each inclined bond)."""
    if r["nu_bonds_p10"] is None:
        return "—"
    return f"{r['nu_bonds_p10']:.2f} – {r['nu_bonds_p90']:.2f}"


def kratos_cells(r):
    """The authors'-reading columns of a row: E, ν, outcome."""
    if r["kratos_stable"] is None:
        return " — | — | — |"
    if not r["kratos_stable"]:
        return f" | | **unstable at step {r['kratos_unstable_step']}** |"
    outcome = (f"{r['kratos_steps']} steps" if r["kratos_converged"] else
               f"bounded ({r['kratos_steps']} steps, unbalanced {r['kratos_unbalanced_ratio']:.1e})")
    return f" {pct(r['kratos_E_error'])} | {pct(r['kratos_nu_error'])} | {outcome} |"


def write(rows, out):
    with open(out + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    commits = sorted({r["commit"] for r in rows if r["commit"]})
    lines = ["# The paper's Tables 2 and 3, rerun", "",
             "Generated by `reports/paper_tables.py` from the scenes in `scenes/paper/` "
             f"(commit {', '.join(commits)}); do not edit by hand. Errors are relative to the "
             "input E = 1 GPa and ν; \"paper\" is the published value. The ν column uses the "
             "paper's measure for that packing (longest diagonal; bond average on the staggered "
             "packing, its plain mean as the paper takes it); the other measures follow. The bond "
             "average is given three ways, because Eq. 26 per bond divides by the bond's own axial "
             "strain and nearly horizontal bonds dominate a plain mean on a random packing: the "
             "mean, the median, and a least-squares fit of the lateral and axial strains to the "
             "bonds' elongations (docs/dem.md, Measurements), with the 10th–90th percentile of "
             "the per-bond ν. Interior = spheres at least two mean "
             "diameters from every face (E: platen stress over the interior's fitted strain). The "
             "last two columns rerun the same scene on the exact power-diagram areas "
             "(`dem.area_model = exact`, CGAL). The last three rerun it on exact cells with the static "
             "solver: bonds = the power-diagram faces (`packing.bonds = power_faces`), exact areas, "
             "`dem.solver = static`, the platens meeting every cell that reaches them "
             "(`dem.platen_contact = cells`, the default with exact areas; ν by the paper's "
             "measure, then by the side faces); for the improved law the last two rerun that with "
             "the shear term's source switched to the strain of the surroundings "
             "(`dem.shear_source = strain`, docs/dem.md). The last three rerun the scene under "
             "the authors' reading (`dem.reading = kratos`: their code's choices, docs/dem.md and "
             "docs/kratos-reading.md; explicit, " + f"{KRATOS_BUDGET:,}" + " steps at most; *bounded* = stable but short of the unbalanced-force tolerance, the figures "
             "those of the last state); reports/paper-readings.md switches each of their choices "
             "alone. The runs "
             "go two at a time with one thread each (`--jobs`); \"wall s\" is a run's own time. "
             "reports/random-study.md varies the random specimen further.", ""]
    for nu in (0.2, 0.35):
        lines += [f"## ν = {nu} (Table {2 if nu == 0.2 else 3})", "",
                  "| packing | law | E error | paper | ν error | paper | ν measure | ν diag | ν bonds: mean | median | fit | p10–p90 | ν faces | E interior | ν interior | steps | wall s | exact areas: E | exact: ν | exact cells, static: E | ν | ν faces | strain source: E | ν | authors' reading: E | ν | outcome |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            if r["nu_input"] != nu:
                continue
            if r["exact_stable"] is None:
                exact = "| — | — |"
            elif not r["exact_stable"]:
                exact = f"| unstable at step {r['exact_unstable_step']} | |"
            else:
                exact = f"| {pct(r['exact_E_error'])} | {pct(r['exact_nu_error'])} |"
            if r["cells_converged"] is None:
                exact += " — | — | — |"
            elif not r["cells_converged"]:
                exact += " no fixed point | | |"
            else:
                exact += (f" {pct(r['cells_E_error'])} | {pct(r['cells_nu_error'])} | "
                          f"{pct(r['cells_nu_faces_error'])} |")
            if r["cells_strain_converged"] is None:
                exact += " | |"
            elif not r["cells_strain_converged"]:
                exact += " no fixed point | |"
            else:
                exact += f" {pct(r['cells_strain_E_error'])} | {pct(r['cells_strain_nu_error'])} |"
            exact += kratos_cells(r)
            if r["error"]:
                lines.append(f"| {r['packing']} | {r['law']} | error: {r['error']} |||||||||||| {r['wall_seconds']} |")
                continue
            if not r["stable"]:
                lines.append(f"| {r['packing']} | {r['law']} | **unstable at step {r['unstable_step']}** | {r['paper_E_error_pct']:+.1f} % | — | {r['paper_nu_error_pct']:+.1f} % | | | | | | | | | | {r['steps']} | {r['wall_seconds']} " + exact)
                continue
            conv = "" if r["converged"] else " (not converged)"
            lines.append(
                f"| {r['packing']} | {r['law']} | {pct(r['E_error'])} | {r['paper_E_error_pct']:+.1f} % | "
                f"{pct(r['nu_error'])} | {r['paper_nu_error_pct']:+.1f} % | {r['nu_measure'].replace('nu_', '')} | "
                f"{pct(r['nu_diagonal_error'])} | {pct(r['nu_bonds_error'])} | "
                f"{pct(r['nu_bonds_median_error'])} | {pct(r['nu_bonds_fit_error'])} | "
                f"{spread(r)} | {pct(r['nu_faces_error'])} | "
                f"{pct(r['E_interior_error'])} | {pct(r['nu_interior_error'])} | {r['steps']}{conv} | {r['wall_seconds']} " + exact)
        lines.append("")
    lines += differences(rows)
    lines += ["Specimens: " + "; ".join(sorted({f"{r['packing']} {r['spheres']} spheres, coordination {r['coordination']:.2f}" for r in rows if r['spheres']})) + ".", ""]
    with open(out + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {out}.md and {out}.csv", file=sys.stderr)


if __name__ == "__main__":
    main()
