#!/usr/bin/python3
"""The paper's disputed cells under both readings of the method, and an ablation of every choice
in which the authors' code (docs/kratos-reading.md) differs from demfem's reading: from
demfem's reading each choice switched to the authors' alone, and from the authors' reading each
switched back alone. Writes reports/paper-readings.md and .csv; every number comes from a run
made here (or, with --reuse, read back from one).

  reports/paper_readings.py [--demfem build/demfem] [--runs runs/readings] [--jobs 2]
                            [--only staggered_nu20 ...] [--reuse]

Each run is the explicit solver (the paper's scheme), so that the table can say whether it is
stable and at which step it explodes; each also reports the leading multipliers of its
linearised one-step operator (dem.spectrum, dem/stability.h) about its last state within twice
the imposed displacement, and the growth per step its own history shows when it explodes.
"""
import argparse
import cmath
import concurrent.futures
import csv
import json
import math
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The disputed cells (issue 15): scene, the paper's E and ν errors (%), the ν measure the paper
# quotes for that packing, and the step budget of one explicit run. The authors' bond dashpots
# damp the lowest modes weakly: runs under them end bounded but unconverged at the budget and
# say so; their figures at equilibrium come from the static rows below, and whether they grow
# from the step spectrum (a multiplier above 1 grows whatever the budget). The budget is past
# the step at which demfem's reading explodes on each cell (400 random, 4,520 cartesian).
# Random ν = 0.35 runs the two readings only; the ablation of ν = 0.2 stands for it.
CELLS = {
    "staggered_nu20": ("staggered_nu20_improved", 0.7, 0.4, "nu_bonds", 6000),
    "random_nu20": ("random_nu20_improved", -1.2, -3.0, "nu_diagonal", 6000),
    "cartesian_nu35": ("cartesian_nu35_improved", -0.6, 0.22, "nu_diagonal", 6000),
    "random_nu35": ("random_nu35_improved", -1.2, -5.1, "nu_diagonal", 6000),
}
READINGS_ONLY = {"random_nu35"}

# Other readings of the paper's random specimen (issue 15 item 5), each run with the α-area
# improved law at ν = 0.2 under both readings: (key, label, packing changes to the paper-reading
# scene random_nu20_improved). docs/packings.md says what each achieves.
SPECIMENS = [
    ("uniform_gap", "uniform d ± 20 %, porosity 0.36, gap bonds (tolerance 0.2)",
     {"distribution": "uniform", "spread": 0.2, "count": 0, "porosity": 0.36,
      "bond_tolerance": 0.2}),
    ("compressed_gap", "uniform d ± 20 %, compressed to porosity 0.25, bonds to a gap of 0.45",
     {"distribution": "uniform", "spread": 0.2, "count": 0, "porosity": 0.25,
      "bond_tolerance": 0.45}),
    ("compressed_contacts",
     "uniform d ± 20 %, compressed until contacts give z ≈ 11 inside (porosity target 0.05), "
     "contact bonds",
     {"distribution": "uniform", "spread": 0.2, "count": 0, "porosity": 0.05,
      "bond_tolerance": 1e-6}),
]

# Static runs (the lagged law's fixed point by GMRES, and the leading eigenvalues of its lagged
# update by Arnoldi): (key, label, scene, dem changes). The first four ask, for each disputed
# cell under demfem's reading, whether a fixed point exists; the last two check the authors'
# skin areas on the cartesian cube against the hand figure (older copies, α from 4 bonds).
# The authors' reading without the choices a linear solve cannot take (rotations, the
# max-magnitude symmetrisation, the component clip): its fixed point and the spectrum of its
# lagged update. Mass, damping and time step do not move a fixed point.
AUTHORS_LINEAR = {"reading": "kratos", "rotations": False, "rotational_spring_factor": 0.0,
                  "symmetrisation": "mean", "shear_clip": "none"}
AUTHORS_AREAS = {"alpha": {"boundary": "skin_formula", "combine": "inner_end", "min_faces": 4},
                 "skin_rule": "centre"}
STATIC = [
    ("static_staggered_nu20", "staggered, ν = 0.2, demfem's reading", "staggered_nu20_improved", {}),
    ("static_random_nu20", "random, ν = 0.2, demfem's reading", "random_nu20_improved", {}),
    ("static_random_nu35", "random, ν = 0.35, demfem's reading", "random_nu35_improved", {}),
    ("static_cartesian_nu35", "cartesian, ν = 0.35, demfem's reading", "cartesian_nu35_improved",
     {}),
    ("static_staggered_nu20_authors", "staggered, ν = 0.2, the authors' reading (linear part)",
     "staggered_nu20_improved", AUTHORS_LINEAR),
    ("static_random_nu20_authors", "random, ν = 0.2, the authors' reading (linear part)",
     "random_nu20_improved", AUTHORS_LINEAR),
    ("static_cartesian_nu35_authors", "cartesian, ν = 0.35, the authors' reading (linear part)",
     "cartesian_nu35_improved", AUTHORS_LINEAR),
    ("static_cartesian_skin_standard", "cartesian, ν = 0.2, standard law, the authors' skin areas",
     "cartesian_nu20_standard", AUTHORS_AREAS),
    ("static_cartesian_skin_improved", "cartesian, ν = 0.2, improved law, the authors' skin areas",
     "cartesian_nu20_improved", AUTHORS_AREAS),
]

# The choices: label, the authors' values, demfem's values (as `dem` scene keys), and where the
# authors' rule is documented. The authors' reading (`dem.reading = kratos`) is all of them at
# once; `older` and `newer` rows are the other versions of the code, not part of the reading.
CHOICES = [
    ("no α below 6 bonds", {"alpha": {"min_faces": 6}}, {"alpha": {"min_faces": 0}}, "§1"),
    ("α = 1.15 beyond 20 bonds", {"alpha": {"outside_table": "constant"}},
     {"alpha": {"outside_table": "clamp"}}, "§1"),
    ("skin areas α(11)·n/11", {"alpha": {"boundary": "skin_formula"}},
     {"alpha": {"boundary": "mirror"}}, "§2"),
    ("inner–skin bond takes the inner end", {"alpha": {"combine": "inner_end"}},
     {"alpha": {"combine": "mean"}}, "§3"),
    ("skin = centres on a face", {"skin_rule": "centre"}, {"skin_rule": "ball"}, "§14"),
    ("skin stress from an inner neighbour", {"skin_stress": "inner_neighbour"},
     {"skin_stress": "own"}, "§8"),
    ("max-magnitude symmetrisation", {"symmetrisation": "max_magnitude"},
     {"symmetrisation": "mean"}, "§7"),
    ("shear correction clipped per component", {"shear_clip": "component"},
     {"shear_clip": "none"}, "§10"),
    ("V floored at the sphere volume", {"volume_floor": "sphere"}, {"volume_floor": "none"}, "§5"),
    ("mass ρ V", {"mass": "representative"}, {"mass": "sphere"}, "§5"),
    ("rotations, bending and torsion springs", {"rotations": True, "rotational_spring_factor": 1.0},
     {"rotations": False, "rotational_spring_factor": 0.0}, "§11"),
    ("bond dashpots (γ 0.233), no mass damping",
     {"damping_ratio": 0.0, "bond_damping_ratio": 0.233},
     {"damping_ratio": 1.0, "bond_damping_ratio": 0.0}, "§12"),
    ("time step 0.34 √(m/(EπR))", {"time_step": "kratos", "time_step_factor": 1.0},
     {"time_step": "gershgorin", "time_step_factor": 0.3}, "§13"),
]
VERSIONS = [  # other copies of the authors' code, switched on top of the authors' reading
    ("older copies: α from 4 bonds", {"alpha": {"min_faces": 4}}, "§1"),
    ("newer copies: no extra terms at the skin", {"skin_extra_terms": False}, "§9, §10"),
]


# Choices that do not move a fixed point (the dynamics) or that a linear solve cannot take.
DYNAMIC_KEYS = {"mass", "damping_ratio", "bond_damping_ratio", "time_step", "time_step_factor",
                "rotations", "rotational_spring_factor", "symmetrisation", "shear_clip"}


def static_ablation():
    """The staggered cube at its fixed point, each linear choice alone from either reading:
    (key, label, scene, dem changes) as in STATIC."""
    rows = []
    for k, (label, authors, demfem, _) in enumerate(CHOICES):
        if set(authors) & DYNAMIC_KEYS:
            continue
        rows.append((f"static_staggered_d{k:02d}", "demfem + " + label,
                     "staggered_nu20_improved", authors))
        rows.append((f"static_staggered_k{k:02d}", "authors (linear part) − " + label,
                     "staggered_nu20_improved", merge(AUTHORS_LINEAR, demfem)))
    # the skin choices act together (the formula is for the skin the rule marks)
    skin = merge(merge(CHOICES[2][1], CHOICES[3][1]), CHOICES[4][1])
    rows.append(("static_staggered_p00", "demfem + skin areas, inner end and centre skin together",
                 "staggered_nu20_improved", skin))
    rows.append(("static_staggered_p01", "demfem + every area choice (the four above and α gate, "
                 "α outside the table)", "staggered_nu20_improved",
                 merge(merge(skin, CHOICES[0][1]), CHOICES[1][1])))
    return rows


# Rows left out for time (the cartesian cube's runs are the slowest), named in the report: the
# α gate and α beyond 20 bonds touch only its skin spheres (fewer than 6 bonds) and corners
# (fewer than 4), which the skin rows change anyway; the ρV mass is mostly a uniform rescaling
# of the mass there, which the time step follows.
NOT_RUN = {"cartesian_nu35": (0, 1, 9)}


def switch_back(cell, authors):
    """Whether the explicit ablation switches this choice back from the authors' reading on this
    cell. On the staggered cube the choices that move the fixed point are switched back in the
    static table (the same answer in a tenth of the time), so the explicit rows keep the dynamic
    and nonlinear ones; on the cartesian cube (four times the spheres, the slowest runs) only
    demfem's reading is ablated, the authors' reading and its other versions beside it."""
    if cell == "cartesian_nu35":
        return False
    if cell == "staggered_nu20":
        return bool(set(authors) & DYNAMIC_KEYS)
    return True


# Pairs switched back together where each alone is not enough: on the random packing each of
# the two choices that feed a neighbour's or the larger stress into a bond (the skin's donor
# stress, the max-magnitude symmetrisation) explodes within 100 steps on its own from demfem's
# reading, so the authors' reading is also run without both (and without both and the skin's
# extra terms, the newer copies). The max-magnitude symmetrisation has no linearisation, so
# each cell also runs the authors' reading without it and the clip, for a step spectrum.
LINEAR_DYNAMICS = ("authors − max-magnitude − component clip (their linear dynamics: the step "
                   "spectrum is defined)", {"symmetrisation": "mean", "shear_clip": "none"})
PAIRS = {
    "staggered_nu20": [LINEAR_DYNAMICS],
    "cartesian_nu35": [LINEAR_DYNAMICS],
    "random_nu20": [
        LINEAR_DYNAMICS,
        ("authors − skin stress − max-magnitude symmetrisation",
         {"skin_stress": "own", "symmetrisation": "mean"}),
        ("authors − skin stress − max-magnitude, no extra terms at the skin (newer copies)",
         {"skin_stress": "own", "symmetrisation": "mean", "skin_extra_terms": False}),
    ],
}


def merge(dem, changes):
    out = json.loads(json.dumps(dem))
    for key, value in changes.items():
        if isinstance(value, dict):
            out.setdefault(key, {}).update(value)
        else:
            out[key] = value
    return out


def jobs_for(cell, args):
    """The runs of one disputed cell (the whole ablation) or of one other random specimen (both
    readings): ((cell, key), label, scene file, run directory)."""
    specimen = dict((k, changes) for k, _, changes in SPECIMENS).get(cell)
    scene_name, _, _, _, max_steps = CELLS["random_nu20" if specimen is not None else cell]
    base = json.load(open(os.path.join(ROOT, "scenes", "paper", scene_name + ".json")))
    if specimen is not None:
        base["packing"].update(specimen)
    common = {"max_steps": max_steps, "spectrum": 2, "spectrum_steps": 50}
    rows = [("demfem", "demfem's reading", {"reading": "demfem"}),
            ("kratos", "the authors' reading", {"reading": "kratos"})]
    if specimen is None and cell not in READINGS_ONLY:
        for k, (label, authors, demfem, _) in enumerate(CHOICES):
            if k in NOT_RUN.get(cell, ()):
                continue
            rows.append((f"d{k:02d}", "demfem + " + label, merge({"reading": "demfem"}, authors)))
            if switch_back(cell, authors):
                rows.append((f"k{k:02d}", "authors − " + label,
                             merge({"reading": "kratos"}, demfem)))
        for k, (label, changes, _) in enumerate(VERSIONS):
            rows.append((f"v{k:02d}", "authors + " + label, merge({"reading": "kratos"}, changes)))
        for k, (label, changes) in enumerate(PAIRS.get(cell, [])):
            rows.append((f"p{k:02d}", label, merge({"reading": "kratos"}, changes)))
    out = []
    for key, label, dem in rows:
        scene = json.loads(json.dumps(base))
        scene["name"] = f"{cell}_{key}"
        scene["dem"] = merge(merge(scene["dem"], common), dem)
        directory = os.path.join(args.runs, cell)
        os.makedirs(directory, exist_ok=True)
        path = os.path.join(directory, key + ".json")
        json.dump(scene, open(path, "w"), indent=2)
        out.append(((cell, key), label, path, os.path.join(directory, key)))
    return out


def static_jobs(args):
    out = []
    directory = os.path.join(args.runs, "static")
    os.makedirs(directory, exist_ok=True)
    for key, label, scene_name, changes in STATIC + static_ablation():
        scene = json.load(open(os.path.join(ROOT, "scenes", "paper", scene_name + ".json")))
        scene["name"] = key
        # the spectrum where the question is whether a fixed point exists
        main_row = "skin" not in key and key.endswith(("nu20", "nu35", "authors"))
        # the hand check needs E to 0.1 %: the improved law's fixed point on the authors' skin
        # stagnates at a relative residual of 1e-6 (E to ~1e-6) short of the default 1e-10
        tolerance = {"static_tolerance": 1e-6} if "skin" in key else {}
        scene["dem"] = merge(merge(scene["dem"], {"solver": "static",
                                                   "static_gain": "always" if main_row else "auto",
                                                   "spectrum": 6 if main_row else 0,
                                                   "static_max_iterations": 3000,
                                                   **tolerance}), changes)
        path = os.path.join(directory, key + ".json")
        json.dump(scene, open(path, "w"), indent=2)
        out.append((("static", key), label, path, os.path.join(directory, key)))
    return out


def static_table(results, static_rows):
    lines = ["| run | fixed point | E | ν diag | ν bonds | ν faces | leading eigenvalues of the "
             "lagged update | min \|1 − λ\| | gain (power iteration) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for key, label, _, _ in static_rows:
        s = results.get(("static", key))
        if s is None:
            continue
        d = s.get("dem", {})
        if s.get("error"):
            lines.append(f"| {label} | error: {s['error']} | | | | | | | |")
            continue
        spec = d.get("spectrum") or []
        values = ", ".join(
            f"{e['re']:.4f}" + (f" {'+' if e['im'] >= 0 else '−'} {abs(e['im']):.4f}i"
                                if abs(e["im"]) > 1e-9 else "") for e in spec[:4])
        found = ("found" if d.get("converged") else
                 f"not found (GMRES residual {d.get('static_residual'):.1e})")
        margin = d.get("fixed_point_margin")
        gain = d.get("feedback_gain")
        lines.append(f"| {label} | {found} | {pct(d.get('E_error'))} | "
                     f"{pct(d.get('nu_diagonal_error'))} | {pct(d.get('nu_bonds_error'))} | "
                     f"{pct(d.get('nu_faces_error'))} | "
                     f"{values} | {'—' if margin is None else f'{margin:.3g}'} | "
                     f"{'—' if gain is None else f'{gain:.4f}'} |")
    return lines


def run(demfem, scene, out):
    start = time.time()
    p = subprocess.run([demfem, "run", scene, "--out", out, "--quiet"], capture_output=True,
                       text=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
    if p.returncode != 0:
        return {"error": p.stderr.strip(), "wall": time.time() - start}
    s = json.load(open(os.path.join(out, "summary.json")))
    s["wall"] = time.time() - start
    return s


def pct(x):
    return "—" if x is None else f"{100 * x:+.1f} %"


def multiplier(d):
    """The leading multiplier μ of the one-step operator, as text."""
    sp = d.get("step_spectrum") or []
    if d.get("choices", {}).get("symmetrisation") == "max_magnitude":
        # not differentiable at a symmetric stress: demfem now refuses the spectrum there
        # (step_spectrum_reason); runs made before that wrote multipliers that mean nothing
        return "— (max-magnitude: no linearisation)"
    if not sp:
        return "—"
    m = complex(sp[0]["re"], sp[0]["im"])
    kind = "real" if abs(m.imag) < 1e-9 * abs(m) else f"pair, {abs(cmath.phase(m)):.3g} rad/step"
    if not d.get("step_spectrum_converged", True):
        kind += ", not converged"
    return f"{abs(m):.5f} ({kind}, about step {d.get('step_spectrum_reference_step')})"


def measured_growth(d):
    """The exploding run's own growth per step; None where its history is too short to show one
    (binaries before this script's commit wrote 0 for that, never a real measurement: a run that
    explodes grows)."""
    g = d.get("measured_growth_per_step")
    return None if g is None or g == 0.0 else g


def cell_info(cell):
    """(scene, paper E %, paper ν %, ν measure, step budget) of a cell or specimen."""
    return CELLS.get(cell) or CELLS["random_nu20"]


def row_of(cell, key, label, s):
    d = s.get("dem", {})
    measure = cell_info(cell)[3]
    return {
        "cell": cell, "key": key, "label": label, "error": s.get("error"),
        "stable": d.get("stable"), "unstable_step": d.get("unstable_step"),
        "converged": d.get("converged"), "steps": d.get("steps"),
        "unbalanced_ratio": d.get("unbalanced_ratio"),
        "E_error": d.get("E_error"), "nu_error": d.get(measure + "_error"),
        "nu_diagonal_error": d.get("nu_diagonal_error"), "nu_bonds_error": d.get("nu_bonds_error"),
        "nu_bonds_median_error": d.get("nu_bonds_median_error"),
        "nu_bonds_fit_error": d.get("nu_bonds_fit_error"),
        "nu_faces_error": d.get("nu_faces_error"), "E_interior_error": d.get("E_interior_error"),
        "nu_interior_error": d.get("nu_interior_error"),
        "multiplier": multiplier(d),
        "predicted_growth_per_step": (None if d.get("choices", {}).get("symmetrisation") ==
                                      "max_magnitude" else d.get("predicted_growth_per_step")),
        "measured_growth_per_step": measured_growth(d),
        "spheres": d.get("spheres"), "coordination": d.get("coordination"),
        "components": json.dumps(d.get("components")), "wall_seconds": round(s.get("wall", 0), 1),
        "commit": s.get("demfem", {}).get("commit"),
    }


def within_paper_accuracy(r):
    return (r["stable"] and r["E_error"] is not None and r["nu_error"] is not None and
            abs(r["E_error"]) <= 0.02 and abs(r["nu_error"]) <= 0.05)


def table(rows, cell):
    _, paper_E, paper_nu, measure, _ = cell_info(cell)
    lines = [f"| run | E | ν ({measure.replace('nu_', '')}) | ν diag | ν bonds mean / median / fit "
             "| ν faces | E interior | stable | steps | leading μ | growth/step: predicted, measured |",
             "|---|---|---|---|---|---|---|---|---|---|---|",
             f"| paper | {paper_E:+.1f} % | {paper_nu:+.1f} % | | | | | | | | |"]
    for r in rows:
        if r["error"]:
            lines.append(f"| {r['label']} | error: {r['error']} | | | | | | | | | |")
            continue
        stable = ("yes" if r["converged"] else f"bounded (unbalanced {r['unbalanced_ratio']:.1e})"
                  ) if r["stable"] else f"**explodes at step {r['unstable_step']}**"
        growth = ""
        if r["predicted_growth_per_step"] is not None:
            growth = f"{r['predicted_growth_per_step']:+.2e}"
            if r["measured_growth_per_step"] is not None:
                growth += f", {r['measured_growth_per_step']:+.2e}"
            elif r["stable"] is False:
                growth += ", too fast to measure"
        mark = " ✓" if within_paper_accuracy(r) else ""
        lines.append(
            f"| {r['label']}{mark} | {pct(r['E_error'])} | {pct(r['nu_error'])} | "
            f"{pct(r['nu_diagonal_error'])} | {pct(r['nu_bonds_error'])} / "
            f"{pct(r['nu_bonds_median_error'])} / {pct(r['nu_bonds_fit_error'])} | "
            f"{pct(r['nu_faces_error'])} | {pct(r['E_interior_error'])} | {stable} | {r['steps']} | "
            f"{r['multiplier']} | {growth} |")
    return lines


def verdict(rows, cell):
    _, paper_E, paper_nu, measure, _ = cell_info(cell)
    good = [r for r in rows if within_paper_accuracy(r)]
    base = {r["key"]: r for r in rows}
    lines = []
    if good:
        lines.append(f"Within the paper's accuracy (|E| ≤ 2 %, |ν| ≤ 5 % by the {measure.replace('nu_', '')} "
                     "measure): " + "; ".join(f"{r['label']} (E {pct(r['E_error'])}, ν "
                                                f"{pct(r['nu_error'])})" for r in good) + ".")
    else:
        lines.append("No run of this ablation is within the paper's accuracy (|E| ≤ 2 % and "
                     f"|ν| ≤ 5 % by the {measure.replace('nu_', '')} measure, stable).")
    unstable = [r for r in rows if r["stable"] is False]
    if unstable:
        lines.append(f"{len(unstable)} of {len(rows)} runs explode; their leading multipliers: " +
                     ", ".join(f"{r['label']}: {r['multiplier']}" for r in unstable[:6]) +
                     (" …" if len(unstable) > 6 else "") + ".")
    for key in ("demfem", "kratos"):
        r = base.get(key)
        if r and r["predicted_growth_per_step"] is not None and r["measured_growth_per_step"]:
            lines.append(f"{r['label']}: predicted growth {r['predicted_growth_per_step']:+.3e} "
                         f"per step, the run's own {r['measured_growth_per_step']:+.3e}.")
    return lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demfem", default=os.path.join(ROOT, "build", "demfem"))
    ap.add_argument("--runs", default=os.path.join(ROOT, "runs", "readings"))
    ap.add_argument("--out", default=os.path.join(ROOT, "reports", "paper-readings"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", nargs="*",
                    default=["static"] + list(CELLS) + [k for k, _, _ in SPECIMENS])
    ap.add_argument("--reuse", action="store_true")
    ap.add_argument("--no-run", action="store_true",
                    help="write the report from the runs that exist; list the others as not run")
    args = ap.parse_args()
    start = time.time()
    jobs = [j for cell in args.only if cell != "static" for j in jobs_for(cell, args)]
    if "static" in args.only:
        jobs = static_jobs(args) + jobs
    results = {}
    todo = []
    for key, label, scene, out in jobs:
        if (args.reuse or args.no_run) and os.path.exists(os.path.join(out, "summary.json")):
            s = json.load(open(os.path.join(out, "summary.json")))
            s["wall"] = s.get("dem", {}).get("wall_seconds", 0)
            results[key] = s
        elif not args.no_run:
            todo.append((key, label, scene, out))
    missing = [(key, label) for key, label, _, _ in jobs if key not in results and args.no_run]

    def one(job):
        key, label, scene, out = job
        print(f"running {key[0]} {key[1]} ({label}) ...", file=sys.stderr, flush=True)
        return key, run(args.demfem, scene, out)
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for key, s in pool.map(one, todo):
            results[key] = s
    rows = [row_of(key[0], key[1], label, results[key]) for key, label, _, _ in jobs
            if key[0] != "static" and key in results]
    write(rows, args, results, missing)
    print(f"paper_readings: {len(todo)} runs in {(time.time() - start) / 60:.1f} min",
          file=sys.stderr)


def write(rows, args, results, missing=()):
    with open(args.out + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()) if rows else ["cell"])
        w.writeheader()
        w.writerows(rows)
    commits = sorted({r["commit"] for r in rows if r["commit"]})
    lines = ["# The paper's disputed cells under both readings", "",
             "Generated by `reports/paper_readings.py` (commit " + ", ".join(commits) + "); do not "
             "edit by hand. *demfem's reading* is this harness's reading of the paper (docs/dem.md); "
             "*the authors' reading* (`dem.reading = kratos`) is every choice their code makes, as "
             "docs/kratos-reading.md reads it from the Kratos DEMApplication sources of the paper's "
             "era. Each other row switches one choice: `demfem + X` is demfem's reading with the "
             "authors' X; `authors − X` is the authors' reading with demfem's X. Errors are "
             "relative to the input E and ν; ν by the paper's measure for the packing, then by "
             "every measure (the bond average as its mean, median and least-squares fit, "
             "`docs/dem.md`). All runs are explicit; *bounded* means stable through the step budget "
             "without reaching the unbalanced-force tolerance (the figures are then those of the "
             "last state). *leading μ* is the leading multiplier of the linearised one-step "
             "operator (|μ| > 1 grows; *pair*: an oscillating mode and its angle per step); the "
             "growth per step is ln |μ|, beside the slope the exploding run's own history shows. "
             "✓ marks a run within the paper's accuracy (|E| ≤ 2 %, |ν| ≤ 5 %).", ""]
    lines += ["## Does the law have a fixed point? (static solver)", "",
              "The fixed point of the lagged update (the paper's implicit reading, docs/dem.md) "
              "exists and is unique unless 1 is an eigenvalue of its linear part L; the lagged "
              "(explicit) iteration reaches it only if every |λ| < 1. The eigenvalues are Arnoldi's "
              "(complex where they come in pairs); min |1 − λ| is the distance of the nearest "
              "computed one from 1.", ""] + static_table(results, STATIC) + [""]
    lines += ["### The staggered cube at its fixed point, one choice at a time", "",
              "The choices that move the fixed point, each switched alone from demfem's reading "
              "and back from the authors' reading's linear part (the dynamics, rotations and the "
              "two nonlinear choices are in the explicit table below). The paper: E +0.7 %.", ""]
    lines += static_table(results, static_ablation()) + [""]
    skin = [results.get(("static", k)) for k in
            ("static_cartesian_skin_standard", "static_cartesian_skin_improved")]
    if all(s and not s.get("error") for s in skin):
        lines += ["The authors' skin areas on the cartesian cube (α(11)·n/11 at the skin, α from "
                  "4 bonds, the inner end for an inner–skin bond): every face and edge end gets "
                  "1.40727 π d²/11 = 0.402 d², a corner keeps π d²/4. By hand, columns in parallel: "
                  "49² interior columns of d², 196 side columns of 0.402 d² (exact d²/2), 4 edge "
                  "columns of 50/(48/0.402 + 2/0.594) d² (exact d²/4): Σ = 2481.4 d² against "
                  "2500 d², E −0.74 %. The runs: standard law E "
                  f"{100 * skin[0]['dem']['E_error']:+.2f} %, improved law " +
                  (f"E {100 * skin[1]['dem']['E_error']:+.2f} %" if skin[1]["dem"].get("converged")
                   else "not measured (its fixed point stagnates at a relative residual of "
                   f"{skin[1]['dem'].get('static_residual'):.1e}, above the 1e-6 asked)") +
                  " (the paper: −0.6 % for both; demfem's "
                  "mirror completion gives the exact faces and E 0.0 %).", ""]
    labels = {r[0] for r in CHOICES}
    lines += ["## The choices", "", "| choice | the authors' value | demfem's | docs/kratos-reading.md |",
              "|---|---|---|---|"]
    for label, authors, demfem, where in CHOICES:
        lines.append(f"| {label} | `{json.dumps(authors)}` | `{json.dumps(demfem)}` | {where} |")
    for label, changes, where in VERSIONS:
        lines.append(f"| {label} (not in the reading) | `{json.dumps(changes)}` | | {where} |")
    lines.append("")
    assert labels
    for cell in CELLS:
        sel = [r for r in rows if r["cell"] == cell]
        if not sel:
            continue
        lines += [f"## {cell.replace('_nu', ', ν = 0.')}", ""] + table(sel, cell) + [""]
        lines += verdict(sel, cell) + [""]
        if NOT_RUN.get(cell):
            lines += ["Not run on this cell (time): demfem + " +
                      "; demfem + ".join(CHOICES[k][0] for k in NOT_RUN[cell]) +
                      "; and no choice switched back from the authors' reading except the pair "
                      "above.", ""]
    specimens = [(k, label) for k, label, _ in SPECIMENS if any(r["cell"] == k for r in rows)]
    if specimens:
        lines += ["## Other readings of the random specimen", "",
                  "The paper's random specimen (11,511 spheres of mean d 2 cm, porosity 0.25, "
                  "coordination 11) read other ways (docs/packings.md): the α-area improved law "
                  "at ν = 0.2 under both readings.", ""]
        for k, label in specimens:
            sel = [r for r in rows if r["cell"] == k]
            first = sel[0]
            lines += [f"### {label}", "",
                      f"{first['spheres']} spheres, coordination {first['coordination']:.2f}." if
                      first["spheres"] else "", ""] + table(sel, k) + [""] + verdict(sel, k) + [""]
    if missing:
        lines += ["## Not run", "", "These rows of the design were not run for this report "
                  "(`--no-run`): " + "; ".join(f"{cell} {key} ({label})" for (cell, key), label
                                                  in missing) + ".", ""]
    with open(args.out + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {args.out}.md and {args.out}.csv", file=sys.stderr)


if __name__ == "__main__":
    main()
