"""Interrupt and resume: a run stopped by SIGTERM (checkpoint at the next step, exit 5, no output)
or killed by SIGKILL (the last periodic checkpoint survives) and continued with --resume ends
with fields bitwise identical to an uninterrupted run's."""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

exe, scene = sys.argv[1:3]
failures = 0
FIELDS = ["/spheres/displacement", "/spheres/stress", "/bonds/normal_force"]


def fields(out):
    with h5py.File(os.path.join(out, "dem.h5"), "r") as f:
        return {k: np.array(f[k]) for k in FIELDS if k in f}


def summary(out):
    d = json.load(open(os.path.join(out, "summary.json")))["dem"]
    return {k: d[k] for k in ("E_macro", "nu_diagonal", "nu_faces", "steps", "unbalanced_ratio")}


def interrupted_run(out, sig):
    ckpt = out + ".checkpoint.h5"
    p = subprocess.Popen([exe, "run", scene, "--out", out, "--quiet", "--checkpoint-every", "50"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    while not os.path.exists(ckpt) and p.poll() is None:
        time.sleep(0.005)
    p.send_signal(sig)
    _, err = p.communicate()
    return p.returncode, err, ckpt


with tempfile.TemporaryDirectory() as tmp:
    ref = os.path.join(tmp, "reference")
    subprocess.run([exe, "run", scene, "--out", ref, "--quiet"], check=True, capture_output=True)
    expected, expected_summary = fields(ref), summary(ref)
    assert set(expected) == set(FIELDS), f"dem.h5 lacks {set(FIELDS) - set(expected)}"
    for sig, code in ((signal.SIGTERM, 5), (signal.SIGKILL, -signal.SIGKILL)):
        out = os.path.join(tmp, f"run_{sig.name}")
        rc, err, ckpt = interrupted_run(out, sig)
        problems = []
        if rc != code:
            problems.append(f"exit {rc}, expected {code} ({err.strip()})")
        if os.path.exists(out):
            problems.append("an interrupted run left an output directory")
        if not os.path.exists(ckpt):
            problems.append("no checkpoint after the interruption")
        r = subprocess.run([exe, "run", scene, "--out", out, "--quiet", "--resume"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            problems.append(f"resume: exit {r.returncode}: {r.stderr.strip()}")
        else:
            got = fields(out)
            for k, v in expected.items():
                if k not in got or got[k].shape != v.shape or not np.array_equal(got[k], v):
                    problems.append(f"{k} differs from the uninterrupted run")
            if summary(out) != expected_summary:
                problems.append(f"summary {summary(out)} != {expected_summary}")
            resumed = json.load(open(os.path.join(out, "summary.json")))["dem"].get("resumed_from_step")
            if not resumed:
                problems.append("summary does not say where it resumed")
            if os.path.exists(ckpt):
                problems.append("checkpoint not removed after the result was written")
        print(("FAIL " if problems else "ok   ") + f"{sig.name}: " + ("; ".join(problems) if problems else
              f"resumed from step {resumed}, fields and figures bitwise equal"))
        failures += bool(problems)
    # --resume without a checkpoint is a clear error, not a silent fresh run.
    r = subprocess.run([exe, "run", scene, "--out", os.path.join(tmp, "none"), "--resume", "--quiet"],
                       capture_output=True, text=True)
    ok = r.returncode == 3 and "no checkpoint" in r.stderr
    print(("ok   " if ok else "FAIL ") + f"--resume without a checkpoint: exit {r.returncode}: {r.stderr.strip()}")
    failures += not ok
print(f"{failures} failed")
sys.exit(1 if failures else 0)
