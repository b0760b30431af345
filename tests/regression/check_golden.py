#!/usr/bin/python3
"""Golden-number regression: reruns the small scenes in tests/regression/scenes and compares their
key figures with tests/regression/golden.json, each within its stored tolerance. Fails on drift,
printing the old value, the new one and the tolerance.

  check_golden.py DEMFEM [--update]

--update rewrites golden.json from fresh runs, with the default tolerances below; do it only for
a change that is meant to move the numbers, and say why in the commit. --add-missing adds the
figures of new scenes and new keys and leaves every stored value as it is.
"""
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
GOLDEN = os.path.join(HERE, "golden.json")

# Figure -> absolute tolerance. The explicit runs stop at an unbalanced ratio of 1e-8 and the
# static ones at a residual of 1e-10, so their macro figures are reproducible to about 1e-7
# across compilers; 1e-6 leaves room for round-off and none for a change in a law. Step and
# iteration counts may move by one check interval or a few Krylov vectors.
TOLERANCES = {
    "dem.E_error": 1e-6, "dem.nu_diagonal": 1e-6, "dem.nu_bonds": 1e-6, "dem.nu_faces": 1e-6,
    "dem.E_interior_error": 1e-6, "dem.nu_interior": 1e-6, "dem.spheres": 0, "dem.bonds": 0,
    "dem.steps": 40, "dem.static_iterations": 3,
    "fem.E_macro": 1e-6 * 1e9, "fem.nu": 1e-6, "fem.dofs": 0, "fem.refinements": 0,
    # the comparison stage (DEM against FEM at the sphere centres), relative errors
    "compare.displacement_error_l2": 1e-6, "compare.displacement_error_l2_interior": 1e-6,
    "compare.strain_error_l2": 1e-6, "compare.stress_error_l2": 1e-6,
    "compare.nu_field_mean": 1e-6, "compare.nu_field_error_rms": 1e-6,
    "compare.E_error_vs_fem": 1e-6,
}


def figures(summary):
    out = {}
    for key in TOLERANCES:
        section, name = key.split(".")
        value = summary.get(section, {}).get(name)
        if value is not None:
            out[key] = value
    return out


def run(exe, scene, tmp):
    out = os.path.join(tmp, os.path.basename(scene)[:-5])
    p = subprocess.run([exe, "run", scene, "--out", out, "--quiet"], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"{scene}: exit {p.returncode}: {p.stderr.strip()}")
    return figures(json.load(open(os.path.join(out, "summary.json"))))


def main():
    exe = sys.argv[1]
    update = "--update" in sys.argv[2:]
    add_missing = "--add-missing" in sys.argv[2:]
    scenes = sorted(os.path.join(HERE, "scenes", f) for f in os.listdir(os.path.join(HERE, "scenes"))
                    if f.endswith(".json"))
    golden = {} if update else json.load(open(GOLDEN))["scenes"]
    fresh, failures, checked = {}, 0, 0
    with tempfile.TemporaryDirectory() as tmp:
        for scene in scenes:
            name = os.path.basename(scene)[:-5]
            now = run(exe, scene, tmp)
            fresh[name] = {k: {"value": v, "tolerance": TOLERANCES[k]} for k, v in now.items()}
            if update:
                continue
            if add_missing:
                for key, entry in fresh[name].items():
                    golden.setdefault(name, {}).setdefault(key, entry)
                continue
            if name not in golden:
                print(f"FAIL {name}: not in golden.json (run with --add-missing on purpose)")
                failures += 1
                continue
            for key, ref in golden[name].items():
                checked += 1
                new = now.get(key)
                ok = new is not None and abs(new - ref["value"]) <= ref["tolerance"]
                if not ok:
                    failures += 1
                print(f"{'ok  ' if ok else 'FAIL'} {name} {key}: golden {ref['value']!r}, "
                      f"now {new!r}, tolerance {ref['tolerance']!r}")
    if update or add_missing:
        json.dump({"about": "tests/regression/check_golden.py --update; tolerances are absolute",
                   "scenes": fresh if update else golden}, open(GOLDEN, "w"), indent=1)
        stored = fresh if update else golden
        print(f"wrote {GOLDEN}: {sum(len(v) for v in stored.values())} figures")
        return 0
    print(f"{checked - failures} of {checked} figures within tolerance, {failures} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
