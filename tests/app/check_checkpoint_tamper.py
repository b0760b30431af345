"""A checkpoint is resumed only if it belongs to this model and is its own: every altered copy
(the step, a field value, a NaN, the hashes, a step out of range, hashes missing) and a
checkpoint whose packing file changed since it was written are refused by --resume with exit 3
and one line, and the checkpoint itself is left as it was. The unaltered one still resumes."""
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

exe, scene_src = sys.argv[1:3]
failures = 0


def digest(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def interrupted_run(scene, out):
    ckpt = out + ".checkpoint.h5"
    p = subprocess.Popen([exe, "run", scene, "--out", out, "--quiet", "--checkpoint-every", "50"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    while not os.path.exists(ckpt) and p.poll() is None:
        time.sleep(0.005)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate()
    if p.returncode != 5 or not os.path.exists(ckpt):
        raise SystemExit(f"could not make a checkpoint: exit {p.returncode}: {err}")
    return ckpt


def expect_refusal(label, scene, out, needle):
    global failures
    ckpt = out + ".checkpoint.h5"
    before = digest(ckpt)
    r = subprocess.run([exe, "run", scene, "--out", out, "--quiet", "--resume"],
                       capture_output=True, text=True)
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    problems = []
    if r.returncode != 3:
        problems.append(f"exit {r.returncode}")
    if len(lines) != 1 or needle not in lines[0]:
        problems.append(f"stderr {lines!r} (expected one line with {needle!r})")
    if os.path.exists(out):
        problems.append("an output directory was written")
    if digest(ckpt) != before:
        problems.append("the checkpoint was changed")
    print(("FAIL " if problems else "ok   ") + f"{label}: " +
          ("; ".join(problems) if problems else lines[0]))
    failures += bool(problems)


def altered(tmp, ckpt, name, change):
    out = os.path.join(tmp, name)
    shutil.copy(ckpt, out + ".checkpoint.h5")
    with h5py.File(out + ".checkpoint.h5", "r+") as f:
        change(f)
    return out


def set_step(value):
    return lambda f: f.attrs.modify("step", np.array([value], dtype=np.float64))


def bump_u(f):
    u = f["u"][...]
    u[0, 0] += 1e-9
    f["u"][...] = u


def nan_v(f):
    v = f["v"][...]
    v[3, 2] = np.nan
    f["v"][...] = v


def drop_hashes(f):
    del f.attrs["model_hash"]
    del f.attrs["state_hash"]


def forge_model(f):
    f.attrs.modify("model_hash", np.bytes_("0123456789abcdef"))


with tempfile.TemporaryDirectory() as tmp:
    base = os.path.join(tmp, "base")
    ckpt = interrupted_run(scene_src, base)
    for name, change, needle in (
            ("step changed", set_step(None), "content hash"),
            ("step out of range", set_step(1e12), "not a step of this run"),
            ("negative step", set_step(-5.0), "not a step of this run"),
            ("a displacement changed by 1e-9", bump_u, "content hash"),
            ("a NaN velocity", nan_v, "content hash"),
            ("hashes removed", drop_hashes, "no content hashes"),
            ("model hash forged", forge_model, "another model")):
        if name == "step changed":
            with h5py.File(ckpt, "r") as f:
                change = set_step(float(f.attrs["step"][0]) + 7)
        expect_refusal(f"checkpoint with {name}", scene_src,
                       altered(tmp, ckpt, name.replace(" ", "_"), change), needle)

    # The model changed under the checkpoint: the packing file it was made from.
    packing = os.path.join(tmp, "packing.h5")
    subprocess.run([exe, "packing", scene_src, "--out", packing], check=True, capture_output=True)
    scene = json.load(open(scene_src))
    scene["packing"] = {"kind": "file", "file": "packing.h5"}
    file_scene = os.path.join(tmp, "file_scene.json")
    json.dump(scene, open(file_scene, "w"))
    out = os.path.join(tmp, "from_file")
    interrupted_run(file_scene, out)
    with h5py.File(packing, "r+") as f:
        x = f["/spheres/position"][...]
        i = int(np.argmin(np.abs(x[:, 0] - x[:, 0].mean())))  # an interior sphere
        x[i, 0] += 1e-7
        f["/spheres/position"][...] = x
    expect_refusal("checkpoint of a packing file that changed since", file_scene, out,
                   "another model")

    r = subprocess.run([exe, "run", scene_src, "--out", base, "--quiet", "--resume"],
                       capture_output=True, text=True)
    ok = r.returncode == 0
    print(("ok   " if ok else "FAIL ") + f"the unaltered checkpoint resumes: exit {r.returncode}")
    failures += not ok
print(f"{failures} failed")
sys.exit(1 if failures else 0)
