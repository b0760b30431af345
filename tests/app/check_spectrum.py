"""The spectrum of the lagged law on a run that explodes (docs/dem.md, Stability): the explicit
step's leading multiplier must predict the growth the run's own history shows (within 10 %),
and the static lagged update of the same cube must tell that its fixed point exists (spectral
radius below 1, GMRES converged) although the explicit dynamics around it grow."""
import json
import os
import shutil
import subprocess
import sys

exe, scene, out = sys.argv[1:4]
shutil.rmtree(out, ignore_errors=True)
os.makedirs(out)


def run(name, changes):
    s = json.load(open(scene))
    s["dem"].update(changes)
    path = os.path.join(out, name + ".json")
    json.dump(s, open(path, "w"))
    p = subprocess.run([exe, "run", path, "--out", os.path.join(out, name), "--quiet"],
                       capture_output=True, text=True)
    assert p.returncode == 0, (p.returncode, p.stderr)
    return json.load(open(os.path.join(out, name, "summary.json")))["dem"]


d = run("explicit", {})
assert d["stable"] is False, d
predicted, measured = d["predicted_growth_per_step"], d["measured_growth_per_step"]
assert predicted > 0 and measured > 0, (predicted, measured)
assert abs(predicted / measured - 1) < 0.1, (predicted, measured)
lead = d["step_spectrum"][0]
assert lead["abs"] > 1, lead
s = run("static", {"solver": "static", "static_gain": "always"})
assert s["converged"], s
assert s["spectral_radius"] < 1, s["spectrum"]
assert abs(s["spectral_radius"] - s["feedback_gain"]) < 1e-3, (s["spectral_radius"], s["feedback_gain"])
print(f"1 passed, 0 failed: explodes at step {d['unstable_step']}, |mu_1| = {lead['abs']:.5f} "
      f"({'pair' if abs(lead['im']) > 0 else 'real'}), growth predicted {predicted:.4g}, measured "
      f"{measured:.4g}; lagged update: radius {s['spectral_radius']:.4f}, fixed point found")
