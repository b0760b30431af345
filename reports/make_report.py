#!/usr/bin/python3
"""Writes RUN_DIR/report.md (+ PNG figures) from a run directory: the macro errors of the DEM
against the input and against the FEM, and the lateral and axial displacement profiles.

Usage: /usr/bin/python3 reports/make_report.py RUN_DIR
"""
import json
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def pct(x):
    return "—" if x is None else f"{100 * x:+.2f} %"


def main(run):
    s = json.load(open(os.path.join(run, "summary.json")))
    prov, dem, fem = s["demfem"], s.get("dem"), s.get("fem")
    scene = prov["scene"]
    mat = scene["material"]
    E, nu = mat["E"], mat["nu"]
    caption = f"scene `{os.path.basename(prov['scene_file'])}`, commit {prov['commit']}"
    lines = [f"# UCS verification: {scene.get('name', os.path.basename(run))}", "",
             scene.get("description", ""), "",
             f"Input: E = {E:g} Pa, ν = {nu:g}; specimen {scene['specimen']['size']} m; "
             f"packing {scene['packing']['kind']}; {caption}.", ""]
    if dem:
        lines += [f"DEM: {dem['spheres']} spheres, {dem['bonds']} bonds (coordination "
                  f"{dem['coordination']:.2f}), {dem['law']} law (Poisson term "
                  f"{'on' if dem['poisson_term'] else 'off'}, shear term "
                  f"{'on' if dem['shear_term'] else 'off'}), {dem['area_model']} areas; "
                  f"{dem['steps']} explicit steps, {dem['wall_seconds']:.1f} s.", ""]
        if not dem["stable"]:
            lines += [f"**The DEM run became unstable at step {dem['unstable_step']}** "
                      f"({dem['instability']}); no measurement is reported.", ""]
    rows = [("quantity", "DEM", "DEM error vs input", "FEM", "FEM error vs input", "DEM vs FEM")]
    if dem and dem["stable"]:
        fE = fem["E_macro"] if fem else None
        fnu = fem["nu"] if fem else None
        rows.append(("E_macro (Eq. 25)", f"{dem['E_macro']:.5g} Pa", pct(dem["E_error"]),
                     f"{fE:.5g} Pa" if fem else "—", pct(fem["E_error"]) if fem else "—",
                     pct(dem["E_macro"] / fE - 1) if fem else "—"))
        for key, label in [("nu_diagonal", "ν longest diagonal (Eq. 26)"),
                           ("nu_bonds", "ν bond average (Eq. 26)"),
                           ("nu_faces", "ν side faces"), ("nu_interior", "ν interior fit")]:
            v = dem.get(key)
            rows.append((label, "—" if v is None else f"{v:.5f}", pct(dem.get(key + "_error")),
                         f"{fnu:.5f}" if fem else "—", pct(fem["nu_error"]) if fem else "—",
                         "—" if (v is None or not fem) else pct(v / fnu - 1)))
        rows.append(("E interior (platen stress / interior strain)", f"{dem['E_interior']:.5g} Pa",
                     pct(dem["E_interior_error"]), "", "", ""))
    lines += ["| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
    lines += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    lines.append("")
    if fem:
        lines += [f"FEM: Q{fem['degree']}, {fem['dofs']} DoFs, {fem['cells']} cells, "
                  f"{fem['refinements']} refinements, {fem['wall_seconds']:.2f} s on "
                  f"{fem['mpi_ranks']} rank(s).", ""]

    dem_h5 = os.path.join(run, "dem.h5")
    if dem and dem["stable"] and os.path.exists(dem_h5):
        with h5py.File(dem_h5) as f:
            x = f["spheres/position"][...]
            u = f["spheres/displacement"][...]
        L = np.array(scene["specimen"]["size"])
        strain = scene.get("load", {}).get("strain", 1e-4)
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        ax[0].plot(x[:, 0] - L[0] / 2, u[:, 0] / strain, ".", ms=2, label="DEM spheres")
        xx = np.linspace(-L[0] / 2, L[0] / 2, 2)
        ax[0].plot(xx, nu * xx, "k-", label=f"continuum ν = {nu:g}")
        ax[0].set_xlabel("x − Lx/2 (m)")
        ax[0].set_ylabel("u_x / ε (m)")
        ax[0].legend()
        ax[1].plot(x[:, 2], u[:, 2] / strain, ".", ms=2, label="DEM spheres")
        zz = np.linspace(0, L[2], 2)
        ax[1].plot(zz, -(zz - L[2] / 2), "k-", label="continuum")
        ax[1].set_xlabel("z (m)")
        ax[1].set_ylabel("u_z / ε (m)")
        ax[1].legend()
        fig.suptitle(f"Displacement profiles — {caption}", fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(run, "profiles.png"), dpi=110)
        plt.close(fig)
        lines += ["![Displacement profiles](profiles.png)", "",
                  f"*Figure 1: lateral and axial displacement of every sphere, scaled by the imposed "
                  f"strain, against the continuum's uniform field ({caption}).*", ""]
    with open(os.path.join(run, "report.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {os.path.join(run, 'report.md')}")


if __name__ == "__main__":
    main(sys.argv[1])
