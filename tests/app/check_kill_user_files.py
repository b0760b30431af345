"""SIGKILL runs at random moments into a directory that holds the user's own files (the scene
among them): after every kill each of those files is there byte for byte, nothing of theirs is
gone, and the run's own path is absent, the previous complete result or the new one. The same
for `demfem packing --out` beside the scene, and for runs given the user's directory itself as
--out (refused before any work, so a kill finds nothing to undo)."""
import hashlib
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

exe, scene_src = sys.argv[1:3]
random.seed(20261217)
failures = 0
EXPECTED = {".demfem-output", "packing.h5", "dem.h5", "dem.xdmf", "dem_bonds.xdmf",
            "summary.json"}


def fail(msg):
    global failures
    failures += 1
    print("FAIL " + msg)


def snapshot(root, skip=()):
    state = {}
    for base, dirs, files in os.walk(root):
        dirs[:] = [d for d in dirs if os.path.join(base, d) not in skip]
        for name in files:
            path = os.path.join(base, name)
            if path in skip:
                continue
            state[os.path.relpath(path, root)] = hashlib.sha256(open(path, "rb").read()).hexdigest()
    return state


def complete_run(out):
    if not os.path.isdir(out) or set(os.listdir(out)) != EXPECTED:
        return False
    try:
        json.load(open(os.path.join(out, "summary.json")))
        return True
    except ValueError:
        return False


def run_and_kill(args, delay):
    p = subprocess.Popen([exe] + args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(delay)
    p.send_signal(signal.SIGKILL)
    p.wait()


with tempfile.TemporaryDirectory() as tmp:
    user = os.path.join(tmp, "user")
    os.makedirs(os.path.join(user, "results"))
    scene = os.path.join(user, "scene.json")
    shutil.copy(scene_src, scene)
    open(os.path.join(user, "notes.txt"), "w").write("the user's own notes\n")
    open(os.path.join(user, "results", "old.csv"), "w").write("1,2,3\n")
    open(os.path.join(user, "results", "big.bin"), "wb").write(os.urandom(200000))
    out = os.path.join(user, "run")
    packing = os.path.join(user, "packing.h5")
    ours = (out, packing)
    owned = snapshot(user)

    start = time.time()
    subprocess.run([exe, "run", scene, "--out", out, "--quiet"], check=True, capture_output=True)
    duration = time.time() - start
    for k in range(10):
        delay = random.uniform(0.02, 1.1 * duration)
        target = random.choice(["run", "run", "run", "packing", "user dir"])
        if target == "run":
            run_and_kill(["run", scene, "--out", out, "--quiet"], delay)
        elif target == "packing":
            run_and_kill(["packing", scene, "--out", packing], delay * 0.2)
        else:
            run_and_kill(["run", scene, "--out", user, "--quiet"], delay)
        now = snapshot(user, skip=ours)
        lost = sorted(k2 for k2, v in owned.items() if now.get(k2) != v)
        if lost:
            fail(f"kill {k} ({target}) at {delay:.2f} s: user files lost or changed: {lost}")
            continue
        if os.path.exists(out) and not complete_run(out):
            fail(f"kill {k} ({target}) at {delay:.2f} s: {out} is incomplete: "
                 f"{sorted(os.listdir(out))}")
            continue
        print(f"ok   kill {k} ({target}) at {delay:.2f} s: the user's files are intact")
    subprocess.run([exe, "run", scene, "--out", out, "--quiet"], check=True, capture_output=True)
    subprocess.run([exe, "packing", scene, "--out", packing], check=True, capture_output=True)
    leftovers = sorted(n for n in os.listdir(user) if ".staging-" in n or ".tmp." in n)
    if leftovers:
        fail(f"staging folders or temporary files left after successful runs: {leftovers}")
    now = snapshot(user, skip=ours)
    if now != owned:
        fail(f"the user's directory changed: {sorted(set(now) ^ set(owned))}")
    else:
        print("ok   the user's directory holds exactly their files and demfem's two outputs")
print(f"{failures} failed")
sys.exit(1 if failures else 0)
