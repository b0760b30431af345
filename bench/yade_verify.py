#!/usr/bin/python3
"""Verifies YADE's bonded (cohesive-frictional) law through the harness: YADE runs the UCS test
of bench/yade/staggered_verify.json on demfem's spheres and bonds (bench/yade/yade_ucs.py, the
standard law's linear springs k_n = A E / L, k_t = A G / L, rotations blocked), its final
displacements and platen force are written in the foreign layout (docs/formats.md, "Foreign DEM
results"), and `demfem compare --dem` checks them against the FEM with the same measures,
errors and verdict as demfem's own run of the scene, which it puts beside them. Writes
reports/yade-verification.md.

Usage: /usr/bin/python3 bench/yade_verify.py [--demfem build/demfem] [--out runs/yade_verify]
Installs nothing: `apt-get install yade` first. YADE is not in scripts/install-deps: neither the
tool nor its tests need it.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, "bench", "yade", "staggered_verify.json")


def run(cmd, env=None, ok=(0,)):
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode not in ok:
        sys.exit(f"yade_verify: error: {' '.join(cmd)} failed: {p.stderr.strip()[-2000:]}")
    return p


def yade_version():
    p = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "yade"], capture_output=True, text=True)
    return p.stdout.strip() or "unknown"


def pct(x):
    return "n/a" if x is None else f"{100 * x:+.2f} %"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demfem", default=os.path.join(ROOT, "build", "demfem"))
    ap.add_argument("--out", default=os.path.join(ROOT, "runs", "yade_verify"))
    ap.add_argument("--load-steps", type=int, default=2000)
    args = ap.parse_args()
    if not shutil.which("yade"):
        sys.exit("yade_verify: error: yade is not installed (apt-get install yade)")
    shutil.rmtree(args.out, ignore_errors=True)
    os.makedirs(args.out)
    one_core = dict(os.environ, OMP_NUM_THREADS="1")

    # 1. demfem's own run: the spheres, bonds and time step YADE gets, and the native errors.
    native = os.path.join(args.out, "demfem")
    run([args.demfem, "run", SCENE, "--out", native, "--quiet"], env=one_core)
    ns = json.load(open(os.path.join(native, "summary.json")))

    # 2. YADE on the same network, to equilibrium; its positions and platen force.
    result = os.path.join(args.out, "yade.json")
    run(["yade", "-n", "-x", "-j1", os.path.join(ROOT, "bench", "yade", "yade_ucs.py"), native,
         result, str(args.load_steps), "200000"])
    yade = json.load(open(result))
    forces = np.load(result + ".forces.npz")
    final = forces["position"]

    # 3. The foreign layout: initial centres, radii, displacements, E, nu, strain, reaction, and
    # YADE's bond forces (on i, from j: F_t - F_n n at the final normal; yade_ucs.py gives them in
    # demfem's bond order, compression positive).
    scene = ns["demfem"]["scene"]
    foreign = os.path.join(args.out, "yade_result.h5")
    with h5py.File(os.path.join(native, "dem.h5"), "r") as d, h5py.File(foreign, "w") as f:
        x0 = d["spheres/position"][...]
        f["spheres/position"] = x0
        f["spheres/radius"] = d["spheres/radius"][...]
        f["spheres/displacement"] = final - x0
        pairs = d["bonds/pairs"][...]
        n = final[pairs[:, 1]] - final[pairs[:, 0]]
        n /= np.linalg.norm(n, axis=1)[:, None]
        f["bonds/pairs"] = pairs
        f["bonds/force"] = forces["tangential"] - forces["normal"][:, None] * n
        f.attrs["E"] = scene["material"]["E"]
        f.attrs["nu"] = scene["material"]["nu"]
        f.attrs["strain"] = scene["load"]["strain"]
        f.attrs["reaction"] = yade["reaction"]
        f.attrs["code"] = f"YADE {yade_version()} (CohFrictMat, Law2_ScGeom6D_CohFrictPhys_CohesionMoment)"

    # 4. The harness on YADE's result.
    checked = os.path.join(args.out, "yade")
    p = run([args.demfem, "compare", "--dem", foreign, "--scene", SCENE, "--out", checked])
    ys = json.load(open(os.path.join(checked, "summary.json")))
    run([args.demfem, "report", checked])

    rows = [("E (Eq. 25) vs input", "dem", "E_error"),
            ("ν side faces vs input", "dem", "nu_faces_error"),
            ("ν bond average (Eq. 26) vs input", "dem", "nu_bonds_error"),
            ("ν longest diagonal vs input", "dem", "nu_diagonal_error"),
            ("ν interior fit vs input", "dem", "nu_interior_error"),
            ("E vs FEM", "compare", "E_error_vs_fem"),
            ("displacement error L2 (vs FEM)", "compare", "displacement_error_l2"),
            ("displacement error L2, interior", "compare", "displacement_error_l2_interior"),
            ("displacement error max", "compare", "displacement_error_max"),
            ("strain error L2", "compare", "strain_error_l2"),
            ("stress error L2", "compare", "stress_error_l2"),
            ("stress error L2, interior", "compare", "stress_error_l2_interior"),
            ("ν field error RMS (per bond)", "compare", "nu_field_error_rms")]
    # The same bonds in both dem.h5 files (the compare refuses any other): their forces compared.
    with h5py.File(os.path.join(native, "dem.h5"), "r") as a, \
            h5py.File(os.path.join(checked, "dem.h5"), "r") as b:
        fn_demfem, fn_yade = a["bonds/normal_force"][...], b["bonds/normal_force"][...]
    bond_difference = np.linalg.norm(fn_yade - fn_demfem) / np.linalg.norm(fn_demfem)
    d = ns["dem"]
    differ = sorted(set(ns["verdict"]["failed"]) ^ set(ys["verdict"]["failed"]))
    verdict_note = ("The verdicts are the same." if not differ else
                    "The verdicts differ in " + ", ".join(differ) + ".")
    diffs = [abs(ns[sec][key] - ys[sec][key]) for _, sec, key in rows
             if isinstance(ns.get(sec, {}).get(key), float) and isinstance(ys.get(sec, {}).get(key), float)]
    lines = [
        "# YADE verified through the harness", "",
        f"Generated by `bench/yade_verify.py` on {time.strftime('%Y-%m-%d')}; do not edit by hand. "
        f"YADE {yade_version()}, one thread; demfem at commit {ns['demfem']['commit']}.", "",
        f"Specimen: `bench/yade/staggered_verify.json`: {d['spheres']} spheres, {d['bonds']} bonds, "
        "the standard law (linear normal and tangential springs k_n = A E / L, k_t = A G / L on "
        "demfem's α areas, no rotations), frictionless platens, strain 1e-4. YADE gets demfem's "
        "spheres and bonds (`bench/yade/yade_ucs.py`: `CohFrictMat` contacts made at rest, "
        "stiffness set per contact, rotations blocked), ramps the platens over "
        f"{args.load_steps} steps and holds with local damping until the out-of-balance ratio "
        f"is below 1e-4 ({yade['steps']} steps). Its final centres minus the initial ones and "
        "its mean platen force go into the foreign layout (`docs/formats.md`), and "
        "`demfem compare --dem` puts them through the fingerprint check, the FEM of the same "
        "scene, the same comparison and the verdict; YADE's bond forces go with them, and the "
        "compare checks they are on the scene's bonds, every one once. YADE's sphere stresses "
        "are not exported: the compare makes them from its bond forces (Eq. 10, "
        "`docs/formats.md`) as demfem makes its own.", "",
        "| figure | demfem (standard law) | YADE |", "|---|---|---|"]
    for label, section, key in rows:
        lines.append(f"| {label} | {pct(ns.get(section, {}).get(key))} | "
                     f"{pct(ys.get(section, {}).get(key))} |")
    lines += ["", f"| verdict (`docs/scene.md` defaults) | "
              f"{'PASS' if ns['verdict']['pass'] else 'FAIL: ' + ', '.join(ns['verdict']['failed'])} | "
              f"{'PASS' if ys['verdict']['pass'] else 'FAIL: ' + ', '.join(ys['verdict']['failed'])} |",
              "", "The two columns are the same spring network solved by two codes: the largest "
              f"difference between them is {100 * max(diffs):.3f} percentage points (YADE stops at "
              f"an out-of-balance ratio of {yade['unbalanced']:.1e}, demfem at its own "
              "tolerance), and both show the standard law's deficit in E and ν that the paper's "
              "improved law removes (`reports/dem-core.md`). "
              f"{verdict_note} On the same "
              f"{len(fn_demfem)} bonds, YADE's normal forces differ from demfem's by "
              f"{100 * bond_difference:.3f} % (relative L2 over the bonds; both `dem.h5` files, "
              "`/bonds/normal_force`). "
              f"YADE's report: `{os.path.relpath(checked, ROOT)}/report.html` (not committed).", ""]
    path = os.path.join(ROOT, "reports", "yade-verification.md")
    open(path, "w").write("\n".join(lines))
    print(f"wrote {path}")
    print(p.stdout.strip())


if __name__ == "__main__":
    main()
