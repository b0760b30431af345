#!/usr/bin/python3
"""Appendix B, with numbers: how fast waves travel through the bonded DEM against the continuum,
with the sphere's own mass and with the Eq. 11 mass, on the three packings, both laws; the
dispersion (speed against the pulse's length in diameters); the energy of the undamped runs; and,
where the build has the FEM, the station histories against the deal.II elastodynamic bar.

Every number comes from a run made by this script (or, with --reuse, read back from one).
Usage: reports/wave_study.py [--demfem build/demfem] [--runs runs/wave-study] [--reuse]
       [--jobs 2] [--no-fem]
Writes reports/waves.md, reports/waves.csv and reports/waves.png (docs/waves.md).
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
D = 0.02  # the paper's sphere diameter, m
BASE = {
    "specimen": {"size": [0.1, 0.1, 1.0]},
    "packing": {"kind": "cartesian", "diameter": D},
    "material": {"E": 1.0e9, "nu": 0.2, "density": 2500},
    "dem": {"law": "improved", "mass": "representative"},
    "load": {"kind": "pulse", "direction": "axial", "constraint": "one_dimensional",
             "length": 10 * D, "strain": 1e-4},
}
PACKINGS = [("cartesian", {"kind": "cartesian"}), ("staggered", {"kind": "staggered"}),
            ("random", {"kind": "random", "seed": 1})]
MASSES = ["sphere", "representative"]
LAWS = ["standard", "improved"]
WAVES = [("P", {"direction": "axial", "constraint": "one_dimensional"},
          "P wave, uniaxial strain: √(M/ρ)"),
         ("S", {"direction": "transverse", "constraint": "one_dimensional"},
          "S wave, simple shear: √(G/ρ)"),
         ("bar", {"direction": "axial", "constraint": "free_sides"},
          "bar wave, free sides: √(E/ρ)")]
LENGTHS = [2, 4, 8, 16, 32]  # pulse lengths in diameters (dispersion)
TIME_STEP_FACTORS = [0.3, 0.15, 0.075]


def scene_of(packing, law, mass, wave, length_d=10, bar_length=1.0, fem=True, dt_factor=None,
             dem=None):
    s = copy.deepcopy(BASE)
    s["dem"].update(dem or {})
    s["packing"].update(dict(PACKINGS)[packing])
    s["dem"]["law"] = law
    s["dem"]["mass"] = mass
    if dt_factor is not None:
        s["dem"]["time_step_factor"] = dt_factor
    s["load"].update(dict((w[0], w[1]) for w in WAVES)[wave])
    s["load"]["length"] = length_d * D
    s["specimen"]["size"][2] = bar_length
    s["fem"] = {"enabled": fem}
    return s


def run(demfem, scene, runs, name, reuse):
    out = os.path.join(runs, name)
    summary = os.path.join(out, "summary.json")
    if reuse and os.path.exists(summary):
        return json.load(open(summary))
    os.makedirs(runs, exist_ok=True)
    path = os.path.join(runs, name + ".json")
    json.dump(scene, open(path, "w"), indent=2)
    print(f"running {name} ...", file=sys.stderr, flush=True)
    p = subprocess.run([demfem, "run", path, "--out", out, "--quiet"], capture_output=True,
                       text=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
    if p.returncode != 0:
        return {"error": p.stderr.strip().splitlines()[-1] if p.stderr.strip() else "failed"}
    return json.load(open(summary))


def pct(x):
    return "—" if x is None else f"{100 * x:+.1f} %"


def num(x, fmt="{:.3g}"):
    return "—" if x is None else fmt.format(x)


def row_of(key, group, packing, law, mass, wave, length_d, s, dt_factor=0.3):
    d, f, c = s.get("dem", {}), s.get("fem", {}), s.get("compare", {})
    stable = d.get("stable")
    return {
        "key": key, "group": group, "packing": packing, "law": law, "mass": mass, "wave": wave,
        "length_diameters": length_d, "time_step_factor": dt_factor,
        "error": s.get("error"), "spheres": d.get("spheres"), "stable": stable,
        "unstable_step": d.get("unstable_step"), "mass_ratio": d.get("mass_ratio"),
        "speed_error": d.get("speed_error"), "speed_peak_error": d.get("speed_peak_error"),
        "speed_long_wave_error": d.get("speed_long_wave_error"),
        "fem_speed_error": f.get("speed_error"),
        "fem_speed_long_wave_error": f.get("speed_long_wave_error"),
        "energy_drift": (d.get("energy") or {}).get("drift_after_pulse"),
        "dem_fem_displacement_l2": c.get("displacement_l2_max"),
        "dem_fem_velocity_l2": c.get("velocity_l2_max"),
        "dem_exact_displacement_l2": c.get("dem_exact_displacement_l2_max"),
        "fem_exact_displacement_l2": c.get("fem_exact_displacement_l2_max"),
        "dem_seconds": d.get("wall_seconds"), "fem_seconds": f.get("wall_seconds"),
        "fem_dofs": f.get("dofs"), "commit": s.get("demfem", {}).get("commit"),
    }


def outcome(r):
    if r["error"]:
        return f"error: {r['error']}"
    if not r["stable"]:
        return f"**unstable at step {r['unstable_step']}**"
    return ""


def plan(fem):
    jobs = []
    for wave, _, _ in WAVES:
        for packing, _ in PACKINGS:
            if wave == "bar" and packing == "random":
                continue
            for law in LAWS:
                for mass in MASSES:
                    key = f"{wave}_{packing}_{law}_{mass}"
                    jobs.append((key, "speeds", packing, law, mass, wave, 10, 0.3,
                                 scene_of(packing, law, mass, wave, fem=fem)))
    # Dispersion: a 2 m bar, so that a pulse of 32 diameters clears the stations before the
    # reflection. The improved law where it is stable (cartesian, staggered), the standard law on
    # the random packing (the improved law explodes there, as in the UCS test).
    for packing, law in [("cartesian", "improved"), ("staggered", "improved"),
                         ("random", "standard")]:
        for mass in MASSES:
            for n in LENGTHS:
                key = f"dispersion_{packing}_{law}_{mass}_{n}d"
                jobs.append((key, "dispersion", packing, law, mass, "P", n, 0.3,
                             scene_of(packing, law, mass, "P", length_d=n, bar_length=2.0,
                                      fem=fem)))
    for factor in TIME_STEP_FACTORS:
        for wave in ("P", "S"):
            key = f"energy_{wave}_cartesian_improved_dt{factor}"
            jobs.append((key, "energy", "cartesian", "improved", "representative", wave, 10,
                         factor, scene_of("cartesian", "improved", "representative", wave,
                                          fem=False, dt_factor=factor)))
    # The S wave with Eq. 18's derivative read from the displacement gradient of the
    # surroundings (dem.shear_source = strain) in place of the lagged stress.
    for packing, _ in PACKINGS:
        key = f"S_{packing}_improved_strain_source"
        jobs.append((key, "strain_source", packing, "improved", "representative", "S", 10, 0.3,
                     scene_of(packing, "improved", "representative", "S", fem=fem,
                              dem={"shear_source": "strain"})))
    return jobs


def speeds_table(rows, wave):
    out = ["| packing | law | mass | mass / ρV | front speed | long-wave speed | FEM front | "
           "DEM–FEM u L2 | DEM–d'Alembert u L2 | energy drift | spheres | DEM s |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["group"] != "speeds" or r["wave"] != wave:
            continue
        o = outcome(r)
        if o:
            out.append(f"| {r['packing']} | {r['law']} | {r['mass']} | {num(r['mass_ratio'])} | "
                       f"{o} | | | | | | {r['spheres'] or '—'} | {num(r['dem_seconds'], '{:.1f}')} |")
            continue
        out.append(
            f"| {r['packing']} | {r['law']} | {r['mass']} | {num(r['mass_ratio'])} | "
            f"{pct(r['speed_error'])} | {pct(r['speed_long_wave_error'])} | "
            f"{pct(r['fem_speed_error'])} | {num(r['dem_fem_displacement_l2'])} | "
            f"{num(r['dem_exact_displacement_l2'])} | {pct(r['energy_drift'])} | "
            f"{r['spheres']} | {num(r['dem_seconds'], '{:.1f}')} |")
    return out


def figure(rows, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for packing, law in [("cartesian", "improved"), ("staggered", "improved"),
                         ("random", "standard")]:
        for mass, style in [("sphere", "--"), ("representative", "-")]:
            pts = [(r["length_diameters"], 100 * r["speed_error"]) for r in rows
                   if r["group"] == "dispersion" and r["packing"] == packing
                   and r["mass"] == mass and r["speed_error"] is not None]
            if pts:
                xs, ys = zip(*sorted(pts))
                ax.plot(xs, ys, style, marker="o", label=f"{packing} ({law}), {mass} mass")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xscale("log", base=2)
    ax.set_xlabel("pulse length c T / sphere diameter")
    ax.set_ylabel("front speed error against √(M/ρ), %")
    ax.set_title("P wave under uniaxial strain: dispersion and mass model")
    ax.legend(fontsize=7)
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=120)
    os.replace(tmp, path)
    return True


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demfem", default=os.path.join(ROOT, "build", "demfem"))
    ap.add_argument("--runs", default=os.path.join(ROOT, "runs", "wave-study"))
    ap.add_argument("--out", default=os.path.join(ROOT, "reports", "waves"))
    ap.add_argument("--reuse", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-fem", action="store_true", help="leave the deal.II bar out")
    a = ap.parse_args()
    start = time.time()
    jobs = plan(not a.no_fem)
    with concurrent.futures.ThreadPoolExecutor(a.jobs) as pool:
        results = list(pool.map(lambda j: run(a.demfem, j[-1], a.runs, j[0], a.reuse), jobs))
    rows = [row_of(j[0], j[1], j[2], j[3], j[4], j[5], j[6], s, j[7])
            for j, s in zip(jobs, results)]
    with open(a.out + ".csv.tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    os.replace(a.out + ".csv.tmp", a.out + ".csv")
    have_figure = figure(rows, a.out + ".png")
    commits = sorted({r["commit"] for r in rows if r["commit"]})
    minutes = (time.time() - start) / 60
    md = [f"# Waves: Appendix B with numbers",
          "",
          f"Generated by `reports/wave_study.py` (commit {', '.join(commits)}; {len(rows)} runs, "
          f"{minutes:.1f} min on this machine{' with --reuse' if a.reuse else ''}); do not edit "
          "by hand. The method, the picking rules and the limits are in docs/waves.md.",
          "",
          "A 0.1 × 0.1 × 1.0 m bar of 2 cm spheres (E = 1 GPa, ν = 0.2, ρ = 2500 kg/m³) struck on "
          "z = 0 by a sin² velocity pulse ten diameters long (peak strain 1e-4), no damping. "
          "Front speed: the fitted slope of the half-peak arrivals at five stations "
          "(0.1 … 0.5 m); long-wave speed: the same through the velocity centroids (the "
          "zero-frequency group speed, whatever the pulse). Both are errors against the "
          "continuum's speed. *mass / ρV*: the model's total mass over the continuum's (the "
          "speed scales with its inverse square root). DEM–FEM: the worst station's relative "
          "L2 error of the displacement history against the deal.II elastodynamic bar; "
          "DEM–d'Alembert: the same against the exact one-dimensional solution. Energy drift: "
          "the largest change of kinetic + elastic energy after the pulse, over its value at "
          "the pulse's end (an undamped, stable, conservative model keeps it at round-off).",
          ""]
    for wave, _, title in WAVES:
        md += [f"## {title}", ""] + speeds_table(rows, wave) + [""]
    md += ["## The S wave with the shear term read from the strain", "",
           "The improved law as above, S wave, with `dem.shear_source = strain` (Eq. 17's "
           "derivative from the displacement gradient of the surroundings instead of the lagged "
           "stress, docs/dem.md).", "",
           "| packing | front speed | long-wave speed | DEM–FEM u L2 | DEM–d'Alembert u L2 | "
           "energy drift |", "|---|---|---|---|---|---|"]
    for r in rows:
        if r["group"] == "strain_source":
            md.append(f"| {r['packing']} | {outcome(r) or pct(r['speed_error'])} | "
                      f"{pct(r['speed_long_wave_error'])} | {num(r['dem_fem_displacement_l2'])} | "
                      f"{num(r['dem_exact_displacement_l2'])} | {pct(r['energy_drift'])} |")
    md += ["", "## Dispersion: speed against pulse length (P wave, 2 m bar)", "",
           "Each cell: front (half-peak) / peak speed error. The front keeps near the fastest, "
           "long waves; the peak of a dispersed pulse travels near the group speed of its "
           "dominant wavelengths.", "",
           "| packing | law | mass | " + " | ".join(f"{n} d" for n in LENGTHS) + " |",
           "|---|---|---|" + "---|" * len(LENGTHS)]
    for packing, law in [("cartesian", "improved"), ("staggered", "improved"),
                         ("random", "standard")]:
        for mass in MASSES:
            cells = []
            for n in LENGTHS:
                r = next(r for r in rows if r["key"] == f"dispersion_{packing}_{law}_{mass}_{n}d")
                cells.append(outcome(r) or f"{pct(r['speed_error'])} / {pct(r['speed_peak_error'])}")
            md.append(f"| {packing} | {law} | {mass} | " + " | ".join(cells) + " |")
    if have_figure:
        md += ["", "![dispersion](waves.png)"]
    md += ["", "## The lagged terms in a dynamic run", "",
           "Cartesian bar, improved law, Eq. 11 mass: the energy drift after the pulse and the "
           "speeds against the time step (dt = factor · 2/ω_max).", "",
           "| wave | time step factor | energy drift | front speed | long-wave speed | steps |",
           "|---|---|---|---|---|---|"]
    for wave in ("P", "S"):
        for factor in TIME_STEP_FACTORS:
            r = next(r for r in rows if r["key"] == f"energy_{wave}_cartesian_improved_dt{factor}")
            s = results[[j[0] for j in jobs].index(r["key"])]
            md.append(f"| {wave} | {factor} | {outcome(r) or pct(r['energy_drift'])} | "
                      f"{pct(r['speed_error'])} | {pct(r['speed_long_wave_error'])} | "
                      f"{s.get('dem', {}).get('steps', '—')} |")
    md.append("")
    with open(a.out + ".md.tmp", "w") as f:
        f.write("\n".join(md))
    os.replace(a.out + ".md.tmp", a.out + ".md")
    print(f"wrote {a.out}.md, {a.out}.csv ({len(rows)} runs, {minutes:.1f} min)")


if __name__ == "__main__":
    main()
