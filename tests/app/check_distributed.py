#!/usr/bin/python3
"""The explicit DEM on 2 and 3 ranks against 1 rank (docs/distributed.md): the lattices, a random
packing, the authors' reading (rotations, springs, dashpots, donor stresses), the strain source
and, with CGAL, wall bonds through the cells. dem.h5, written by every rank through MPI-IO, must
equal the serial file bit for bit, and the figures must be the serial ones; summary.json records
dem.ranks. The static solver with ML spreads its spring solves over the ranks and gives the
serial answer to its tolerance; with the direct factor it runs whole on every rank (dem.ranks
1). An interrupted 2-rank run resumes on 2 ranks to the serial answer.

  check_distributed.py DEMFEM WORKDIR MPIRUN
"""
import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

from checks import check, finish, fresh_directory

exe, work, mpirun = sys.argv[1:4]
built_with = os.environ.get("DEMFEM_BUILT_WITH", "")
fresh_directory(work)


def scene(name, packing, dem, size=0.1, nu=0.25):
    s = {"name": name, "specimen": {"size": [size, size, size]}, "packing": packing,
         "material": {"E": 1.0e9, "nu": nu, "density": 2500},
         "dem": dict({"law": "improved", "area_model": "alpha", "solver": "explicit"}, **dem),
         "load": {"kind": "ucs", "platens": "frictionless", "strain": 1e-4}}
    path = os.path.join(work, name + ".json")
    with open(path, "w") as f:
        json.dump(s, f)
    return path


def run(path, ranks, tag, extra=()):
    out = os.path.join(work, f"{os.path.basename(path)[:-5]}_{tag}")
    cmd = [exe, "run", path, "--out", out, *extra]
    if ranks > 1:
        cmd = [mpirun, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
    p = subprocess.run(cmd, capture_output=True, text=True)
    return p, out


def datasets(path):
    names = []
    with h5py.File(path) as f:
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    return sorted(names)


def same_file(a, b):
    """'' if the two dem.h5 files hold the same datasets with the same bits, else what differs."""
    na, nb = datasets(a), datasets(b)
    if na != nb:
        return f"datasets differ: {sorted(set(na) ^ set(nb))}"
    with h5py.File(a) as fa, h5py.File(b) as fb:
        for n in na:
            x, y = fa[n][...], fb[n][...]
            if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
                return f"{n} differs"
    return ""


FIGURES = ["E_macro", "nu_diagonal", "nu_bonds", "nu_faces", "steps", "stable", "converged",
           "E_interior", "nu_interior"]


def against_serial(name, path, ranks_list):
    """Runs the scene on 1 rank, then on each of ranks_list; yields (ranks, serial summary,
    its output, N-rank summary, its output) for each N-rank run that ended, having checked
    that both ended and recorded their dem.ranks."""
    p1, out1 = run(path, 1, "serial")
    check(f"{name}: the serial run ends", p1.returncode == 0, p1.stderr.strip()[-300:])
    if p1.returncode != 0:
        return
    serial = json.load(open(os.path.join(out1, "summary.json")))["dem"]
    check(f"{name}: serial dem.ranks is 1", serial.get("ranks") == 1, str(serial.get("ranks")))
    for ranks in ranks_list:
        p, out = run(path, ranks, f"np{ranks}")
        check(f"{name}: {ranks} ranks end", p.returncode == 0, p.stderr.strip()[-300:])
        if p.returncode != 0:
            continue
        dem = json.load(open(os.path.join(out, "summary.json")))["dem"]
        check(f"{name}: dem.ranks is {ranks}", dem.get("ranks") == ranks, str(dem.get("ranks")))
        yield ranks, serial, out1, dem, out


def compare(name, path, ranks_list=(2,)):
    for ranks, serial, out1, dem, out in against_serial(name, path, ranks_list):
        owned = dem.get("ranks_owned_spheres", [])
        check(f"{name}: every sphere owned once on {ranks} ranks",
              sum(owned) == len(h5py.File(os.path.join(out1, "dem.h5"))["spheres/radius"]),
              str(owned))
        differing = [k for k in FIGURES if dem.get(k) != serial.get(k)]
        check(f"{name}: {ranks} ranks give the serial figures", not differing,
              ", ".join(f"{k} {serial.get(k)} vs {dem.get(k)}" for k in differing))
        ratio = abs(dem["unbalanced_ratio"] - serial["unbalanced_ratio"])
        check(f"{name}: the unbalanced ratio differs by round-off only",
              ratio <= 1e-12 * serial["unbalanced_ratio"], f"{ratio:.3g}")
        why = same_file(os.path.join(out1, "dem.h5"), os.path.join(out, "dem.h5"))
        check(f"{name}: dem.h5 written by {ranks} ranks equals the serial file", not why, why)


staggered = {"kind": "staggered", "diameter": 0.02}
cartesian = {"kind": "cartesian", "diameter": 0.02}
random_uniform = {"kind": "random", "diameter": 0.01, "distribution": "uniform", "spread": 0.2,
                  "porosity": 0.36, "seed": 11}

compare("staggered improved", scene("staggered_improved", staggered, {}), (2, 3))
compare("cartesian improved", scene("cartesian_improved", cartesian, {}))
compare("random standard", scene("random_standard", random_uniform, {"law": "standard"}))
compare("staggered, the authors' reading",
        scene("staggered_kratos", staggered, {"reading": "kratos", "max_steps": 3000}))
compare("staggered, strain source", scene("staggered_strain", staggered, {"shear_source": "strain"}))
if "cgal" in built_with:
    compare("random, wall bonds through the cells",
            scene("random_cells", dict(random_uniform, bonds="power_faces"),
                  {"law": "standard", "area_model": "exact"}))

# The static solver with ML: the spring solves spread over the ranks (dem.ranks N). ML aggregates
# within each rank, so the preconditioner and the CG iterates differ from the serial ones: the
# answer agrees to the solver's tolerance, not bit for bit.
STATIC_FIGURES = ["E_macro", "nu_diagonal", "nu_bonds", "nu_faces", "E_interior", "nu_interior"]


def close_files(a, b, tolerance):
    """'' if the two dem.h5 files hold the same datasets, equal to `tolerance` of each one's
    largest magnitude (forces: of the largest force, since a lattice's tangential forces are
    round-off), else what differs."""
    na, nb = datasets(a), datasets(b)
    if na != nb:
        return f"datasets differ: {sorted(set(na) ^ set(nb))}"
    with h5py.File(a) as fa, h5py.File(b) as fb:
        force_scale = max([np.nanmax(np.abs(fa[n][...]), initial=0.0) for n in na
                           if "force" in n and fa[n].dtype.kind == "f"], default=0.0)
        for n in na:
            x, y = fa[n][...], fb[n][...]
            if x.shape != y.shape:
                return f"{n}: shapes {x.shape} vs {y.shape}"
            if x.dtype.kind != "f":
                if not np.array_equal(x, y):
                    return f"{n} differs"
                continue
            scale = max(np.nanmax(np.abs(x), initial=0.0), 1e-300)
            if "force" in n:
                scale = max(scale, force_scale)
            worst = np.nanmax(np.abs(x - y), initial=0.0) / scale
            if not worst <= tolerance:
                return f"{n} differs by {worst:.3g} of its largest magnitude"
    return ""


def close_figures(a, b, tolerance):
    """Both null, or both numbers within `tolerance` of a relative to each other."""
    return a is None and b is None or (
        a is not None and b is not None and abs(a - b) <= tolerance * abs(a))


def compare_static(name, path, ranks_list=(2,)):
    for ranks, serial, out1, dem, out in against_serial(name, path, ranks_list):
        check(f"{name}: converged on {ranks} ranks", dem.get("converged") is True,
              str(dem.get("static_residual")))
        # GMRES stops at a relative residual of 1e-10, each spring solve at 1e-12.
        far = [f"{k} {serial.get(k)!r} vs {dem.get(k)!r}" for k in STATIC_FIGURES
               if not close_figures(serial.get(k), dem.get(k), 1e-8)]
        check(f"{name}: {ranks} ranks give the serial figures to 1e-8", not far, ", ".join(far))
        why = close_files(os.path.join(out1, "dem.h5"), os.path.join(out, "dem.h5"), 1e-7)
        check(f"{name}: dem.h5 written by {ranks} ranks equals the serial file to 1e-7", not why,
              why)


if "ml" in built_with:
    ml = {"solver": "static", "static_spring_solver": "ml"}
    compare_static("static, staggered, ML", scene("staggered_static_ml", staggered, ml), (2, 3))
    # The cartesian improved-law fixed point is nearly singular (docs/dem.md, "Flexible GMRES"):
    # the flexible GMRES's loose solves, aggregated differently on 1 and on 2 ranks, leave 1e-3
    # of a mode the residual does not see in the displacements. The fixed-point GMRES, every
    # solve converged, gives the serial file to 1e-7: the strict comparison runs on it.
    compare_static("static, cartesian, ML", scene("cartesian_static_ml", cartesian,
                                                  dict(ml, static_krylov="fixed_point")))
    compare_static("static, random, ML",
                   scene("random_static_ml", random_uniform, dict(ml, law="standard")))

# The direct factor and the hand-written multigrid run on one rank: every rank solves whole.
static = scene("staggered_static", staggered, {"solver": "static", "static_spring_solver": "direct"})
p1, out1 = run(static, 1, "serial")
p2, out2 = run(static, 2, "np2")
ok = p1.returncode == 0 and p2.returncode == 0
check("static, direct, on 2 ranks ends", ok, (p1.stderr + p2.stderr).strip()[-300:])
if ok:
    a = json.load(open(os.path.join(out1, "summary.json")))["dem"]
    b = json.load(open(os.path.join(out2, "summary.json")))["dem"]
    check("static, direct, on 2 ranks: dem.ranks is 1", b.get("ranks") == 1, str(b.get("ranks")))
    check("static, direct, on 2 ranks: the serial E", a["E_macro"] == b["E_macro"],
          f"{a['E_macro']} vs {b['E_macro']}")

# Interrupted on 2 ranks, resumed on 2 ranks: the serial answer, the serial file.
long_scene = scene("staggered_long", staggered, {"tolerance": 1e-10}, size=0.5)
p1, out1 = run(long_scene, 1, "serial")
out2 = os.path.join(work, "staggered_long_np2")
cmd = [mpirun, "--allow-run-as-root", "--oversubscribe", "-np", "2", exe, "run", long_scene,
       "--out", out2]
# Checkpoints every 100 steps: the first one says the DEM loop is running. Then SIGINT to every
# rank, as a batch scheduler signals its tasks (mpirun itself kills its ranks within a second of
# its own SIGINT, which can be shorter than a checkpoint takes).
proc = subprocess.Popen(cmd + ["--checkpoint-every", "100"], stdout=subprocess.PIPE,
                        stderr=subprocess.PIPE, text=True)
deadline = time.time() + 120
while not os.path.exists(out2 + ".checkpoint.h5") and proc.poll() is None and time.time() < deadline:
    time.sleep(0.05)


def ranks_of(parent):
    children = []
    for pid in os.listdir("/proc"):
        try:
            stat = open(f"/proc/{pid}/stat").read()
        except (OSError, ValueError):
            continue
        if pid.isdigit() and int(stat.rsplit(")", 1)[1].split()[1]) == parent:
            children.append(int(pid))
    return children


for pid in ranks_of(proc.pid):
    os.kill(pid, signal.SIGINT)
_, err = proc.communicate(timeout=300)
interrupted = (proc.returncode != 0 and "interrupted at step" in err
               and os.path.exists(out2 + ".checkpoint.h5") and not os.path.exists(out2))
check("2 ranks: SIGINT stops the run with a checkpoint and no output", interrupted,
      f"rc {proc.returncode} {err[-300:]}")
if interrupted and p1.returncode == 0:
    p = subprocess.run(cmd + ["--resume"], capture_output=True, text=True)
    check("2 ranks: the run resumes", p.returncode == 0, p.stderr.strip()[-300:])
    if p.returncode == 0:
        a = json.load(open(os.path.join(out1, "summary.json")))["dem"]
        b = json.load(open(os.path.join(out2, "summary.json")))["dem"]
        check("2 ranks: resumed from a checkpoint", b.get("resumed_from_step", 0) > 0,
              str(b.get("resumed_from_step")))
        check("2 ranks, resumed: the serial E and steps",
              (a["E_macro"], a["steps"]) == (b["E_macro"], b["steps"]),
              f"{a['E_macro']} {a['steps']} vs {b['E_macro']} {b['steps']}")
        why = same_file(os.path.join(out1, "dem.h5"), os.path.join(out2, "dem.h5"))
        check("2 ranks, resumed: dem.h5 equals the serial file", not why, why)
finish()
