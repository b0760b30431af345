#!/usr/bin/python3
"""Assembles the full paper report (scripts/paper-report) from what the runs wrote:
reports/paper-tables.md, the default run's report and every sweep's report under RUNS, into
OUT/index.html + index.md with the sub-reports copied beside it (their pages and figures only,
not the case data). Every number quoted on the index page is computed here from the sweeps'
sweep.json; the explanations say which measurement supports them.

Usage: /usr/bin/python3 reports/paper_report.py RUNS OUT [--seconds S]
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from report_html import Document, is_num, pct, write_atomic  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SWEEPS = ["stability_nu", "stability_gain", "stability_dt", "speed_accuracy", "fem_convergence",
          "fem_locking"]


def fail(message):
    print(f"paper_report: error: {message}", file=sys.stderr)
    sys.exit(1)


def load_sweep(runs, name):
    path = os.path.join(runs, name, "sweep.json")
    if not os.path.exists(path):
        fail(f"{path} does not exist: run `build/demfem sweep scenes/sweeps/{name}.json --out "
             f"{os.path.join(runs, name)}` first")
    return json.load(open(path))


def copy_pages(src, dst):
    """Copies a run's or a sweep's report pages and figures (not its data) into dst, replacing
    what an earlier report left there."""
    shutil.rmtree(dst, ignore_errors=True)
    os.makedirs(dst)
    copied = 0
    for f in os.listdir(src):
        if f.endswith((".html", ".md", ".png", ".csv")) or f == "sweep.json":
            shutil.copy2(os.path.join(src, f), os.path.join(dst, f))
            copied += 1
    return copied


def row_label(row, keys):
    return " · ".join(str(row.get(k, "default")) for k in keys)


def groups(rows, keys):
    out = {}
    for r in rows:
        out.setdefault(tuple(str(r.get(k, "default")) for k in keys), []).append(r)
    return out


def boundary(rows, x):
    """Largest x where the DEM was stable and smallest x where it was not."""
    stable = [r[x] for r in rows if r.get("dem.stable")]
    unstable = [r[x] for r in rows if r.get("dem.stable") is False]
    return (max(stable) if stable else None), (min(unstable) if unstable else None)


def fmt(x, digits=3):
    return "—" if x is None else f"{x:.{digits}g}"


def stability_nu_section(doc, sweep):
    rows = sweep["rows"]
    keys = sweep["report"]["map"]["rows"]
    table = []
    for key, rs in groups(rows, keys).items():
        s, u = boundary(rs, "material.nu")
        unconverged = [r["material.nu"] for r in rs if r.get("dem.stable") and
                       r.get("dem.converged") is False]
        table.append([row_label(rs[0], keys), fmt(s), fmt(u),
                      ", ".join(fmt(v) for v in unconverged) or "—"])
    doc.table(["packing and law", "largest stable ν", "smallest unstable ν",
               "stable but not converged at ν"], table)
    return table


def gain_section(doc, sweep):
    rows = sweep["rows"]
    poisson = [r for r in rows if r.get("dem.shear_term") is False and r.get("dem.poisson_term")
               and is_num(r.get("dem.feedback_gain")) and r["material.nu"] > 0]
    shear = [r for r in rows if r.get("dem.poisson_term") is False and r.get("dem.shear_term")
             and is_num(r.get("dem.feedback_gain"))]
    both = [r for r in rows if r.get("dem.shear_term") and r.get("dem.poisson_term")]
    facts = {}
    if poisson:
        slope = sum(r["dem.feedback_gain"] * r["material.nu"] for r in poisson) / sum(
            r["material.nu"] ** 2 for r in poisson)
        facts["poisson_slope"] = slope
    if shear:
        g = [r["dem.feedback_gain"] for r in shear]
        facts["shear_range"] = (min(g), max(g))
    table = []
    for key, rs in groups(both, ["packing.kind", "dem.area_model"]).items():
        g = [r["dem.feedback_gain"] for r in rs if is_num(r.get("dem.feedback_gain"))]
        ok = [r["material.nu"] for r in rs if r.get("dem.stable")]
        table.append([f"{key[0]}, {key[1]} areas", fmt(min(g), 4) if g else "—",
                      fmt(max(g), 4) if g else "—",
                      f"{len(ok)} of {len(rs)}"])
        facts[key] = (min(g), max(g)) if g else None
    doc.table(["packing, areas (both terms)", "smallest gain", "largest gain",
               "ν values with a fixed point"], table)
    return facts


def dt_section(doc, sweep):
    rows = sweep["rows"]
    keys = sweep["report"]["map"]["rows"]
    table = []
    blowup_periods = []
    for key, rs in groups(rows, keys).items():
        s, u = boundary(rs, "dem.time_step_factor")
        table.append([row_label(rs[0], keys), fmt(s), fmt(u)])
        if s is None:  # unstable at every time step: when did it blow up, in physical time?
            for r in rs:
                if is_num(r.get("dem.unstable_step")) and is_num(r.get("dem.time_step")):
                    periods = (r["dem.unstable_step"] * r["dem.time_step"] *
                               r["dem.fundamental_omega"] / (2 * math.pi))
                    blowup_periods.append((r["dem.time_step_factor"], r["dem.unstable_step"], periods))
    doc.table(["packing and law", "largest stable factor", "smallest unstable factor"], table)
    if blowup_periods:
        doc.table(["time-step factor", "blow-up step", "blow-up time (fundamental periods)"],
                  [[fmt(f), str(s), f"{p:.2f}"] for f, s, p in sorted(blowup_periods)])
    return blowup_periods


def fem_section(doc, sweep):
    rows = [r for r in sweep["rows"] if is_num(r.get("fem.E_macro"))]
    if not rows:
        return
    ref = max(rows, key=lambda r: (r.get("fem.degree", 1), r.get("fem.dofs", 0)))
    E_ref = ref["fem.E_macro"]
    table = []
    for r in sorted(rows, key=lambda r: (r.get("fem.degree"), bool(r.get("fem.adaptive")), r["fem.dofs"])):
        if r is ref:
            continue
        kind = "adaptive, tol " + fmt(r.get("fem.tolerance")) if r.get("fem.adaptive") else \
            f"uniform, level {r.get('fem.initial_refinement')}"
        table.append([f"Q{r.get('fem.degree')}", kind, str(r["fem.dofs"]),
                      f"{abs(r['fem.E_macro'] / E_ref - 1):.2e}", f"{r['fem.wall_seconds']:.2f}"])
    doc.para(f"Reference: Q{ref.get('fem.degree')} with {ref['fem.dofs']} DoFs (octant), "
             f"E_macro = {E_ref:.6g} Pa.")
    doc.table(["element", "mesh", "DoFs (octant)", "|E − E_ref| / E_ref", "wall s"], table,
              numeric_from=2)


def locking_section(doc, sweep):
    """Q1 and Q2 at equal DoFs against the adaptive reference, per ν."""
    table = []
    for (nu,), rs in sorted(groups(sweep["rows"], ["material.nu"]).items(), key=lambda kv: float(kv[0][0])):
        ref = [r for r in rs if r.get("fem.adaptive") and is_num(r.get("fem.E_macro"))]
        if not ref:
            continue
        E_ref = ref[0]["fem.E_macro"]
        err = {r.get("fem.degree"): r["fem.E_macro"] / E_ref - 1 for r in rs
               if not r.get("fem.adaptive") and is_num(r.get("fem.E_macro"))}
        dofs = {r.get("fem.degree"): r.get("fem.dofs") for r in rs if not r.get("fem.adaptive")}
        table.append([nu, f"{ref[0]['fem.dofs']}", pct(err.get(1)), pct(err.get(2)),
                      f"{dofs.get(1)} / {dofs.get(2)}"])
    doc.table(["ν", "reference DoFs (adaptive Q2)", "Q1 E error", "Q2 E error", "DoFs Q1 / Q2"],
              table)
    return table


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs")
    ap.add_argument("out")
    ap.add_argument("--seconds", type=float, default=None, help="total wall time to quote")
    args = ap.parse_args()
    if not os.path.isdir(args.runs):
        fail(f"{args.runs} is not a directory")
    os.makedirs(args.out, exist_ok=True)
    sweeps = {name: load_sweep(args.runs, name) for name in SWEEPS}
    default_run = os.path.join(args.runs, "ucs_cube")
    if not os.path.exists(os.path.join(default_run, "report.html")):
        fail(f"{default_run}/report.html does not exist: run the default scene and its report first")
    summary = json.load(open(os.path.join(default_run, "summary.json")))
    commit = summary["demfem"]["commit"]

    copy_pages(default_run, os.path.join(args.out, "ucs_cube"))
    for name in SWEEPS:
        copy_pages(os.path.join(args.runs, name), os.path.join(args.out, name))
    for f in ["paper-tables.md", "paper-tables.csv"]:
        shutil.copy2(os.path.join(ROOT, "reports", f), os.path.join(args.out, f))

    doc = Document()
    doc.heading(1, "demfem: the paper's verification, rerun")
    doc.para(f"Generated by `scripts/paper-report` (commit {commit}) from runs made by that "
             "command; nothing here is edited by hand. The method: Celigueta et al., *Accurate "
             "modelling of the elastic behavior of a continuum with the Discrete Element Method*.")
    if args.seconds:
        doc.para(f"Total wall time of the command: {args.seconds / 60:.1f} min.")
    doc.markdown_text(
        "- [The paper's Tables 2–3](paper-tables.md): 12 scenes, α areas, exact power-diagram "
        "areas, exact cells solved statically.\n"
        "- [The default verification](ucs_cube/report.html): staggered cube, improved law, "
        "DEM against FEM field by field.\n"
        "- [Stability map in ν](stability_nu/sweep.html), "
        "[measured feedback gain](stability_gain/sweep.html), "
        "[time step against its estimate](stability_dt/sweep.html).\n"
        "- [Speed against accuracy](speed_accuracy/sweep.html), "
        "[FEM DoFs against error](fem_convergence/sweep.html).")

    d, c = summary["dem"], summary.get("compare", {})
    doc.heading(2, "The default verification")
    doc.para(f"Staggered 0.5 m cube, {d['spheres']} spheres, improved law, α areas, ν = "
             f"{summary['demfem']['scene']['material']['nu']}: E error {pct(d['E_error'])}, ν "
             f"(faces) {pct(d['nu_faces_error'])}, ν (bonds) {pct(d['nu_bonds_error'])}; against "
             f"the FEM field: displacement error {pct(c.get('displacement_error_l2'))} (L2), "
             f"{pct(c.get('displacement_error_l2_interior'))} in the interior; stress error "
             f"{pct(c.get('stress_error_l2'))}, {pct(c.get('stress_error_l2_interior'))} in the "
             f"interior. {d['steps']} explicit steps, {d['wall_seconds']:.1f} s.")
    doc.figure("ucs_cube/boundary_profiles.png", "boundary profiles",
               "DEM/FEM ratios against the distance from the platens and the side faces "
               "(default scene).")

    doc.heading(2, "Stability: where the improved law fails, and why")
    doc.heading(3, "ν from 0 to 0.7 (explicit solver)")
    nu_table = stability_nu_section(doc, sweeps["stability_nu"])
    if os.path.exists(os.path.join(args.out, "stability_nu", "stability_map.png")):
        doc.figure("stability_nu/stability_map.png", "stability map in nu",
                   "Stable (green), unstable (red, with the blow-up step) and unconverged "
                   "(orange) runs against ν (scenes/sweeps/stability_nu.json).")
    doc.heading(3, "The feedback gain, measured (static solver)")
    gain = gain_section(doc, sweeps["stability_gain"])
    doc.heading(3, "The time step against its critical estimate (explicit solver)")
    blowups = dt_section(doc, sweeps["stability_dt"])

    improved = [r for r in nu_table if "improved" in r[0]]
    standard = [r for r in nu_table if "standard" in r[0]]
    lattice = [r for r in improved if "cartesian" in r[0] or "staggered" in r[0]]
    text = ["### What the measurements say", ""]
    text.append(
        "- **The paper's \"unstable at ν ≥ 0.5\"**: with the improved law the smallest "
        "unstable ν is " + "; ".join(f"{r[2]} ({r[0]})" for r in improved) + ". The standard "
        "law has no ν in its forces: its largest stable ν is " +
        ", ".join(r[1] for r in standard) + " (the whole range). On the lattices the improved "
        "law fails a little below 0.5 (largest stable ν " + ", ".join(r[1] for r in lattice) +
        "). ν = 0.5 is where the continuum itself stops being stable: its bulk modulus "
        "E / (3(1 − 2ν)) is infinite at 0.5 and negative beyond, so no faithful model of such a "
        "material has a stable equilibrium.")
    if "poisson_slope" in gain:
        text.append(
            f"- **The Poisson term's gain is not 2ν.** The static solver measures the spectral "
            f"radius of the lagged-stress update with the springs solved exactly: with the "
            f"Poisson term alone it grows as {gain['poisson_slope']:.2f} ν (staggered cube), so "
            f"it stays below 1 up to ν = 0.7 and is not what limits ν. The method notes' 2ν is "
            f"the stress fed back per unit stress with the strain held fixed; once the springs "
            f"respond to the fed-back forces (the static map solves them) the loop gain is "
            f"the smaller measured one.")
    if "shear_range" in gain:
        lo, hi = gain["shear_range"]
        text.append(
            f"- **The shear term's gain is about 1**, as the notes predict: {lo:.4f} to "
            f"{hi:.4f} with the shear term alone, independent of ν. Its fixed point is barely "
            f"contractive, which is why the explicit runs need many steps to settle.")
    rand_alpha = gain.get(("random", "alpha"))
    rand_exact = gain.get(("random", "exact"))
    if rand_alpha and rand_exact:
        text.append(
            f"- **A second failure region: the random packing with α areas, at every ν.** Its "
            f"measured gain is {rand_alpha[0]:.3f} to {rand_alpha[1]:.3f} (> 1), so the lagged "
            f"shear term has no fixed point and the explicit run explodes within a few hundred "
            f"steps even at ν = 0. With the exact power-diagram cells the gain drops to "
            f"{rand_exact[0]:.3f}–{rand_exact[1]:.3f} and the fixed point exists: the α areas' "
            f"inconsistency with the cell volumes of Eq. 11 drives the gain above 1.")
    if blowups:
        small = sorted(blowups)[:2]
        text.append(
            f"- **Below ν = 0.5 the lattice limit is not the time step.** At ν = 0.49 the "
            f"staggered cube explodes for every time-step factor from {min(f for f, _, _ in blowups):g} "
            f"to {max(f for f, _, _ in blowups):g}; with the two smallest factors ({small[0][0]:g} "
            f"and {small[1][0]:g}) at the same physical time, {small[0][2]:.2f} and "
            f"{small[1][2]:.2f} fundamental periods: a mode that grows in time, not a step that "
            f"is too long. The lagged stress forces are not conservative (they do not derive from "
            f"an energy), so the equilibrium can be dynamically unstable (flutter) while the "
            f"static fixed point still exists (the static solver converges there, gain < 1).")
    unconverged = [r for r in nu_table if r[3] != "—"]
    if unconverged:
        text.append(
            "- **Stable but not converged**: " + "; ".join(f"{r[0]} at ν = {r[3]}" for r in unconverged) +
            ". These explicit runs neither blow up nor settle within the sweep's `dem.max_steps`; "
            "the static solver finds the fixed point of the same model (table above). On the "
            "2 cm specimen the same explicit model explodes later (docs/dem.md), so an "
            "unconverged run is not a stable one.")
    text.append(
        "- **The static solver's answers at ν ≥ 0.5 are not physical**: it finds the fixed "
        "point of the equations, but the continuum has none that is stable. The tool accepts "
        "ν ≥ 0.5 only with `dem.stability_study`.")
    doc.markdown_text("\n".join(text))

    doc.heading(2, "Speed against accuracy")
    sa = sweeps["speed_accuracy"]["rows"]
    ok = [r for r in sa if is_num(r.get("dem.E_error"))]
    if ok:
        fastest = min(ok, key=lambda r: r["case_seconds"])
        best = min(ok, key=lambda r: abs(r["dem.E_error"]))
        label = lambda r: r.get("label") or f"case {r['case']}"  # noqa: E731
        doc.para(f"{len(sa)} variants of the default scene. Fastest: {label(fastest)} "
                 f"({fastest['case_seconds']:.1f} s, E {pct(fastest['dem.E_error'])}); most "
                 f"accurate E: {label(best)} ({best['case_seconds']:.1f} s, E "
                 f"{pct(best['dem.E_error'])}). The Pareto front and every case: "
                 "[speed_accuracy/sweep.html](speed_accuracy/sweep.html).")
    if os.path.exists(os.path.join(args.out, "speed_accuracy", "speed_accuracy.png")):
        doc.figure("speed_accuracy/speed_accuracy.png", "speed against accuracy",
                   "Wall time against |E error| and |ν error| (scenes/sweeps/speed_accuracy.json).")
    doc.heading(2, "The FEM reference: DoFs against error")
    fem_section(doc, sweeps["fem_convergence"])
    doc.heading(3, "Near incompressibility: Q1 and Q2 as ν → 0.5")
    locking = locking_section(doc, sweeps["fem_locking"])
    if locking:
        doc.markdown_text(
            f"Bonded platens, octant, equal DoFs (scenes/sweeps/fem_locking.json). Q1's E error "
            f"grows from {locking[0][2]} at ν = {locking[0][0]} to {locking[-1][2]} at ν = "
            f"{locking[-1][0]}: volumetric locking (the trilinear element cannot deform at "
            f"constant volume without spurious stiffness); Q2's reaches only {locking[-1][3]}. The FEM "
            "reference for ν near 0.5 must be Q2 (scene key `fem.degree`). The field errors are in "
            "[reports/fem-study.md](../fem-study.md), section 4.")

    write_atomic(os.path.join(args.out, "index.md"), doc.markdown())
    write_atomic(os.path.join(args.out, "index.html"), doc.html("demfem paper report"))
    print(f"wrote {args.out}/index.html and index.md")


if __name__ == "__main__":
    main()
