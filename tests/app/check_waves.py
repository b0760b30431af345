"""The struck bar (load.kind = pulse, docs/waves.md) end to end: a small cartesian bar runs, writes
dem_wave.h5 (station histories and energies, read back with h5py in the documented layout) and a
summary whose speeds, energy and d'Alembert errors are those of a working solver; bad pulse keys
are refused with one line naming the key, exit 2, nothing written. With the FEM built, the deal.II
bar runs beside it and the comparison gives the DEM-FEM station errors."""
import json
import os
import subprocess
import sys

import h5py
import numpy as np

from checks import check, finish, fresh_directory

exe, out = sys.argv[1], sys.argv[2]
BUILT_WITH = set(filter(None, os.environ.get("DEMFEM_BUILT_WITH", "fem,cgal").split(",")))
fresh_directory(out)


def scene(name, law="standard", load=None, fem=None, dem=None):
    s = {"name": name, "specimen": {"size": [0.04, 0.04, 0.6]},
         "packing": {"kind": "cartesian", "diameter": 0.02},
         "material": {"E": 1e9, "nu": 0.2, "density": 2500},
         "dem": {"law": law, "mass": "representative", **(dem or {})},
         "load": {"kind": "pulse", "length": 0.16, **(load or {})}}
    s["load"] = {k: v for k, v in s["load"].items() if v is not None}  # None: key left out
    if fem is not None:
        s["fem"] = fem
    path = os.path.join(out, name + ".json")
    json.dump(s, open(path, "w"))
    return path


def run(path, name):
    d = os.path.join(out, name)
    p = subprocess.run([exe, "run", path, "--out", d, "--quiet"], capture_output=True, text=True)
    return p, d


# The standard law under uniaxial strain: the layers' springs give E, not the P-wave modulus M
# (no Poisson term), so the long waves travel at sqrt(E / rho), sqrt(E / M) - 1 = -5.13 % at
# nu = 0.2 (docs/waves.md); leapfrog keeps its energy after the pulse.
p, d = run(scene("standard"), "standard")
check("standard: exit 0", p.returncode == 0, p.stderr.strip())
s = json.load(open(os.path.join(d, "summary.json")))
dm = s["dem"]
check("no verdict for a pulse", "verdict" not in s, "")
with h5py.File(os.path.join(d, "dem_wave.h5")) as f:
    t = f["/time"][:]
    z = f["/stations/z"][:]
    u = f["/stations/displacement"][:]
    e = f["/energy/kinetic"][:] + f["/energy/elastic"][:]
    w = f["/energy/boundary_work"][:]
check("stations: the defaults 0.1 ... 0.5 Lz", np.allclose(z, [0.06, 0.12, 0.18, 0.24, 0.3]),
      str(z))
check("histories: stations x samples", u.shape == (5, len(t)) and len(t) == dm["samples"],
      f"{u.shape} {len(t)}")
T = dm["pulse"]["duration"]
U = 0.5 * dm["pulse"]["peak_velocity"] * T
check("the pulse's length is c T", abs(dm["pulse"]["length"] - 0.16) < 1e-12,
      str(dm["pulse"]["length"]))
check("the first station settles at U(T) once the pulse has passed",
      abs(u[0][np.searchsorted(t, 0.06 / dm["continuum_speed"] + 2 * T)] - U) < 0.05 * U,
      f"{u[0][-1]} vs {U}")
after = t >= T
check("energy: total constant after the pulse",
      np.max(np.abs(e[after] - e[after][0])) < 1e-6 * e[after][0], "")
check("energy: total = the driver's work", abs(e[-1] - w[-1]) < 1e-3 * w[-1], f"{e[-1]} {w[-1]}")
check("summary: energy drift", dm["energy"]["drift_after_pulse"] < 1e-6,
      str(dm["energy"]["drift_after_pulse"]))
check("long-wave speed sqrt(E / rho) (-5.13 %)", abs(dm["speed_long_wave_error"] + 0.0513) < 0.01,
      str(dm["speed_long_wave_error"]))
check("d'Alembert error of a -5 % slow bar: a few per cent, not zero",
      0.01 < s["compare"]["dem_exact_displacement_l2_max"] < 0.5,
      str(s["compare"]["dem_exact_displacement_l2_max"]))

# The improved law's Poisson term gives M: the long-wave speed within 1 %.
p, d = run(scene("improved", law="improved"), "improved")
check("improved: exit 0", p.returncode == 0, p.stderr.strip())
dm = json.load(open(os.path.join(d, "summary.json")))["dem"]
check("improved: long-wave speed sqrt(M / rho)", abs(dm["speed_long_wave_error"]) < 0.01,
      str(dm["speed_long_wave_error"]))

# Bad keys: one line naming the key, exit 2, nothing written.
bad = [("direction", {"direction": "sideways"}, None, "load.direction"),
       ("free transverse", {"direction": "transverse", "constraint": "free_sides"}, None,
        "load.constraint"),
       ("station off the bar", {"stations": [0.1, 0.7]}, None, "load.stations[1]"),
       ("duration and length", {"duration": 1e-4}, None, "load.duration"),
       ("negative duration", {"duration": -1e-4, "length": None}, None, "load.duration"),
       ("record interval", {"record_interval": 1.0}, None, "load.record_interval"),
       ("unknown key", {"pulse_shape": "ricker"}, None, "load.pulse_shape"),
       ("platens", {"platens": "bonded"}, None, "load.platens")]
if "fem" in BUILT_WITH:
    bad.append(("fem cell size", {}, {"enabled": True, "cell_size": -1}, "fem.cell_size"))
    bad.append(("fem ucs key", {}, {"enabled": True, "octant": True}, "fem.octant"))
for name, load, fem, key in bad:
    path = scene("bad", load=load, fem=fem)
    target = os.path.join(out, "bad_out")
    p = subprocess.run([exe, "run", path, "--out", target, "--quiet"], capture_output=True,
                       text=True)
    lines = [l for l in p.stderr.splitlines() if l.strip()]
    check(f"{name}: exit 2, one line naming {key}",
          p.returncode == 2 and len(lines) == 1 and key in lines[0], p.stderr.strip())
    check(f"{name}: nothing written", not os.path.exists(target), "")

if "fem" in BUILT_WITH:
    p, d = run(scene("with_fem", law="improved", fem={"enabled": True}), "with_fem")
    check("with FEM: exit 0", p.returncode == 0, p.stderr.strip())
    s = json.load(open(os.path.join(d, "summary.json")))
    check("fem_wave.h5 written", os.path.exists(os.path.join(d, "fem_wave.h5")), "")
    check("FEM long-wave speed within 0.5 %", abs(s["fem"]["speed_long_wave_error"]) < 0.005,
          str(s["fem"]["speed_long_wave_error"]))
    c = s["compare"]
    check("DEM-FEM station error: a number, below 10 %",
          isinstance(c.get("displacement_l2_max"), float) and c["displacement_l2_max"] < 0.1,
          str(c.get("displacement_l2_max")))
    check("FEM-d'Alembert below 2 %", c["fem_exact_displacement_l2_max"] < 0.02,
          str(c["fem_exact_displacement_l2_max"]))
else:
    print("skip the FEM bar: this build has no deal.II")

finish()
