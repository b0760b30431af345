#!/usr/bin/python3
"""Peak memory and time of the static solver on bench/scaling.py's staggered cube, as
docs/dem.md quotes them: the whole run, and the setup with one GMRES iteration
(dem.static_max_iterations = 1, dem.static_gain = never), each under /usr/bin/time -v.

Usage: bench/static_memory.py [--demfem build/demfem] [--side 80] [--runs runs/static_memory]
Side 80 is the 10^6-sphere cube (about 6 min on this machine); side 40 the 123k-sphere one.
"""
import argparse
import json
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scaling  # noqa: E402  (the scene)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(exe, scene, runs):
    os.makedirs(runs, exist_ok=True)
    path = os.path.join(runs, scene["name"] + ".json")
    out = os.path.join(runs, scene["name"])
    json.dump(scene, open(path, "w"), indent=2)
    p = subprocess.run(["/usr/bin/time", "-v", exe, "dem", path, "--out", out, "--quiet"],
                       capture_output=True, text=True)
    if p.returncode not in (0, 1):  # 1: a verdict that fails, or a run stopped on purpose
        raise SystemExit(f"{scene['name']}: exit {p.returncode}: {p.stderr[-400:]}")
    kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1))
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", p.stderr).group(1)
    d = json.load(open(os.path.join(out, "summary.json")))["dem"]
    return kb, wall, d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demfem", default=os.path.join(ROOT, "build", "demfem"))
    ap.add_argument("--side", type=int, default=80)
    ap.add_argument("--runs", default=os.path.join(ROOT, "runs", "static_memory"))
    a = ap.parse_args()
    whole = scaling.scene(a.side, "static")
    setup = json.loads(json.dumps(whole))
    setup["name"] += "_setup"
    setup["dem"].update({"static_max_iterations": 1, "static_gain": "never"})
    for label, scene in (("whole run", whole), ("setup + 1 iteration", setup)):
        kb, wall, d = run(a.demfem, scene, a.runs)
        print(f"{label}: peak {kb} kB ({kb / 1024:.0f} MiB, {kb * 1024 / 1e9:.2f} GB), wall {wall}, "
              f"setup {d['factor_seconds']:.1f} s, GMRES {d['static_gmres_seconds']:.1f} s, "
              f"{d['static_iterations']} iterations, {d['static_cg_iterations']} CG iterations, "
              f"E {d['E_macro']!r}")


if __name__ == "__main__":
    main()
