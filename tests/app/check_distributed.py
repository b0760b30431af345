#!/usr/bin/python3
"""The explicit DEM on 2 and 3 ranks against 1 rank (docs/distributed.md): the lattices, a random
packing, the authors' reading (rotations, springs, dashpots, donor stresses), the strain source
and, with CGAL, wall bonds through the cells. dem.h5, written by every rank through MPI-IO, must
equal the serial file bit for bit, and the figures must be the serial ones; summary.json records
dem.ranks. A static run stays whole on every rank (dem.ranks 1). An interrupted 2-rank run
resumes on 2 ranks to the serial answer.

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


def compare(name, path, ranks_list=(2,)):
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

# A static run is not distributed: every rank solves it whole, rank 0 writes.
static = scene("staggered_static", staggered, {"solver": "static"})
p1, out1 = run(static, 1, "serial")
p2, out2 = run(static, 2, "np2")
ok = p1.returncode == 0 and p2.returncode == 0
check("static on 2 ranks ends", ok, (p1.stderr + p2.stderr).strip()[-300:])
if ok:
    a = json.load(open(os.path.join(out1, "summary.json")))["dem"]
    b = json.load(open(os.path.join(out2, "summary.json")))["dem"]
    check("static on 2 ranks: dem.ranks is 1", b.get("ranks") == 1, str(b.get("ranks")))
    check("static on 2 ranks: the serial E", a["E_macro"] == b["E_macro"],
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
