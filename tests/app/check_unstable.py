"""ν = 0.5 (stability study): the run ends as "unstable at step N", exit 0, and no number (no
NaN) in summary.json."""
import json
import math
import os
import shutil
import subprocess
import sys

exe, scene, out = sys.argv[1:4]
shutil.rmtree(out, ignore_errors=True)
p = subprocess.run([exe, "run", scene, "--out", out, "--quiet"], capture_output=True, text=True)
assert p.returncode == 0, (p.returncode, p.stderr)
text = open(os.path.join(out, "summary.json")).read()
assert "NaN" not in text and "nan" not in text and "Infinity" not in text
d = json.loads(text)["dem"]
assert d["stable"] is False, d
assert d["unstable_step"] > 0
for key in ["E_macro", "E_error", "nu_diagonal", "nu_bonds", "nu_faces"]:
    assert d[key] is None, (key, d[key])
assert not os.path.exists(os.path.join(out, "dem.h5")), "fields of an exploded run were written"
print(f"1 passed, 0 failed: unstable at step {d['unstable_step']} ({d['instability']})")
