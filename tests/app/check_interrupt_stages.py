"""SIGTERM and SIGINT in every stage, not only the explicit DEM: the FEM (between CG iterations
and refinement cycles), the areas (CGAL), the packing generator and the report each end with
exit status 5 soon after the signal (well before the stage would have finished), and the
previous result at the output is left byte for byte. A stage that finished before the signal
would exit 0 and fail the test, so the scenes are sized to run far longer than the wait."""
import hashlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

exe, small_scene = sys.argv[1:3]
failures = 0
WAIT = 1.5      # seconds into the stage before the signal (the report: once its plots have begun)
BOUND = 8.0     # the exit must follow the signal within this (the tool's own bound is 2 s)


def tree_digest(path):
    h = hashlib.sha256()
    if os.path.isfile(path):
        h.update(open(path, "rb").read())
        return h.hexdigest()
    for base, dirs, files in sorted(os.walk(path)):
        dirs.sort()
        for name in sorted(files):
            h.update(name.encode())
            h.update(open(os.path.join(base, name), "rb").read())
    return h.hexdigest()


def handlers_installed(pid):
    """Whether the process catches SIGINT and SIGTERM yet (it starts MPI first)."""
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("SigCgt:"):
                mask = int(line.split()[1], 16)
                return all(mask >> (s - 1) & 1 for s in (signal.SIGINT, signal.SIGTERM))
    except OSError:
        pass
    return False


def interrupt(label, args, target, sig=signal.SIGTERM, started=None, wait=WAIT):
    global failures
    before = tree_digest(target)
    p = subprocess.Popen([exe] + args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True)
    t0 = time.time()
    while (not handlers_installed(p.pid) or (started is not None and not started(p.pid))) and \
            p.poll() is None and time.time() - t0 < 120:
        time.sleep(0.02)
    time.sleep(wait)
    sent = time.time()
    p.send_signal(sig)
    try:
        _, err = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()
        _, err = p.communicate()
    took = time.time() - sent
    problems = []
    if p.returncode != 5:
        problems.append(f"exit {p.returncode}, expected 5 ({err.strip()})")
    if took > BOUND:
        problems.append(f"stopped {took:.1f} s after the signal")
    if tree_digest(target) != before:
        problems.append("the previous result changed")
    print(("FAIL " if problems else "ok   ") + f"{label} ({sig.name}): " +
          ("; ".join(problems) if problems else f"exit 5 {took:.2f} s after the signal: "
                                                f"{err.strip().splitlines()[-1] if err.strip() else ''}"))
    failures += bool(problems)


def scene_file(tmp, name, changes):
    s = json.load(open(small_scene))
    for section, values in changes.items():
        s.setdefault(section, {}).update(values)
    path = os.path.join(tmp, name + ".json")
    json.dump(s, open(path, "w"))
    return path


def has_child(pid):
    """The process has started a child (the report's /usr/bin/python3 drawing the plots)."""
    try:
        return any(open(f"/proc/{pid}/task/{t}/children").read().split()
                   for t in os.listdir(f"/proc/{pid}/task"))
    except OSError:
        return False


def staging_exists(tmp):
    """The process's own staging folder exists: its stages have begun."""
    return lambda pid: any(n.endswith(f".staging-{pid}") for n in os.listdir(tmp))


with tempfile.TemporaryDirectory() as tmp:
    small_fem = scene_file(tmp, "small_fem", {"fem": {"enabled": True}})
    out = os.path.join(tmp, "run")
    subprocess.run([exe, "run", small_fem, "--out", out, "--quiet"], check=True,
                   capture_output=True)

    big_fem = scene_file(tmp, "big_fem", {"fem": {"enabled": True, "initial_refinement": 5}})
    interrupt("FEM stage", ["fem", big_fem, "--out", out], out, started=staging_exists(tmp))
    interrupt("FEM stage", ["fem", big_fem, "--out", out], out, signal.SIGINT,
              started=staging_exists(tmp))

    big_random = scene_file(tmp, "big_random", {
        "specimen": {"size": [0.5, 0.5, 0.5]},
        "packing": {"kind": "random", "diameter": 0.01, "count": 2000000}})
    packing = os.path.join(tmp, "packing.h5")
    subprocess.run([exe, "packing", small_fem, "--out", packing], check=True, capture_output=True)
    interrupt("packing generator", ["packing", big_random, "--out", packing], packing)

    # About 700k spheres: 8 s of CGAL on a fast 2-core machine, so that 1.5 s is well inside.
    big_areas = scene_file(tmp, "big_areas", {"specimen": {"size": [0.7, 0.7, 0.7]},
                                              "packing": {"kind": "staggered",
                                                          "diameter": 0.01}})
    interrupt("areas stage", ["areas", big_areas, "--out", out], out,
              started=staging_exists(tmp))

    # The report rewrites its own files (each atomically); the run's results stay as they were.
    subprocess.run([exe, "report", out], check=True, capture_output=True)
    # The report itself takes about a second (most of it matplotlib's start), so the signal
    # comes 0.2 s after its plotting process has started, not after a fixed wait.
    interrupt("report", ["report", out], os.path.join(out, "summary.json"), started=has_child,
              wait=0.2)

    # The next run on the same output cleans what the interrupted ones left beside it.
    subprocess.run([exe, "run", small_fem, "--out", out, "--quiet"], check=True,
                   capture_output=True)
    subprocess.run([exe, "packing", small_fem, "--out", packing], check=True, capture_output=True)
    left = [n for n in os.listdir(tmp) if ".staging-" in n or ".tmp." in n]
    if left:
        print(f"FAIL left beside the output after the next run: {left}")
        failures += 1
    else:
        print("ok   nothing of the interrupted runs is left after the next run")
print(f"{failures} failed")
sys.exit(1 if failures else 0)
