"""SIGKILL a run at many moments (startup, solve, while the HDF5 fields are written, during the
move into place): the output directory must then hold the previous complete result, untouched,
or (if the kill came after the move) the new complete one, never a mix; the next run removes the
dead run's staging folder. A fresh output path must be absent or complete."""
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

exe, scene = sys.argv[1:3]
random.seed(20261213)
failures = 0
EXPECTED = {".demfem-output", "packing.h5", "dem.h5", "dem.xdmf", "dem_bonds.xdmf", "summary.json"}


def complete(out):
    if not os.path.isdir(out) or set(os.listdir(out)) != EXPECTED:
        return False
    try:
        json.load(open(os.path.join(out, "summary.json")))
        return True
    except ValueError:
        return False


def fail(msg):
    global failures
    failures += 1
    print("FAIL " + msg)


with tempfile.TemporaryDirectory() as tmp:
    out = os.path.join(tmp, "run")
    start = time.time()
    subprocess.run([exe, "run", scene, "--out", out, "--quiet"], check=True, capture_output=True)
    duration = time.time() - start
    reference = open(os.path.join(out, "summary.json")).read()
    kills = 8
    for k in range(kills):
        delay = random.uniform(0.05, 1.1 * duration)
        p = subprocess.Popen([exe, "run", scene, "--out", out, "--quiet"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.wait()
        if not complete(out):
            fail(f"kill {k} at {delay:.2f} s: {out} is not a complete result: {sorted(os.listdir(out)) if os.path.isdir(out) else 'missing'}")
            continue
        summary = open(os.path.join(out, "summary.json")).read()
        state = "previous result" if summary == reference else "new complete result"
        print(f"ok   kill {k} at {delay:.2f} s: {state}")
        reference = summary
    subprocess.run([exe, "run", scene, "--out", out, "--quiet"], check=True, capture_output=True)
    stale = [n for n in os.listdir(tmp) if ".staging-" in n]
    if stale:
        fail(f"staging folders of killed runs left after a successful run: {stale}")
    else:
        print("ok   the next run removed the killed runs' staging folders")
    for k in range(4):
        fresh = os.path.join(tmp, f"fresh{k}")
        delay = random.uniform(0.05, 1.1 * duration)
        p = subprocess.Popen([exe, "run", scene, "--out", fresh, "--quiet"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.wait()
        if os.path.exists(fresh) and not complete(fresh):
            fail(f"fresh kill {k} at {delay:.2f} s left an incomplete {fresh}")
        else:
            print(f"ok   fresh kill {k} at {delay:.2f} s: {'complete' if os.path.exists(fresh) else 'absent'}")
print(f"{failures} failed")
sys.exit(1 if failures else 0)
