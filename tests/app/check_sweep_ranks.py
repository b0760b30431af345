"""`mpirun -np 2 demfem sweep` against one rank: a sweep of small cases, one of which fails
while running (a packing in two pieces with `packing.rattlers = refuse`: it passes validation and
is refused by the bond step), one that is unstable and one with the FEM (where built), gives the
same sweep.csv rows on two ranks as on one (timing and rank columns aside), the failing case an
error row, both ranks running cases and each case's summary.json naming its rank. A case process
killed with SIGKILL is a failed row and the other cases complete; a sweep interrupted (SIGINT to
mpirun, SIGTERM to a one-rank sweep) leaves no output and no staging folder."""
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

exe, base_scene, slow_scene, two_pieces, out, mpirun = sys.argv[1:7]
tmp = tempfile.mkdtemp()
ranks2 = [mpirun, "--allow-run-as-root", "--oversubscribe", "-np", "2"]


def write_sweep(name, cases, base=base_scene):
    path = os.path.join(tmp, name + ".json")
    json.dump({"name": name, "base": os.path.abspath(base), "cases": cases}, open(path, "w"))
    return path


def csv_rows(directory):
    with open(os.path.join(directory, "sweep.csv")) as f:
        return [{k: v for k, v in r.items() if "second" not in k and k != "case_rank"}
                for r in csv.DictReader(f)]


def leftovers(directory):
    """Staging folders beside the output or inside its cases/."""
    parent = os.path.dirname(os.path.abspath(directory))
    name = os.path.basename(directory)
    found = [e for e in os.listdir(parent) if e.startswith("." + name + ".staging-")]
    cases = os.path.join(directory, "cases")
    if os.path.isdir(cases):
        found += [e for e in os.listdir(cases) if ".staging-" in e or "checkpoint" in e]
    return found


def case_pids(case_scene_suffix):
    """Processes `demfem run .../cases/NNN.json` of this test's sweeps."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            args = open("/proc/%s/cmdline" % entry, "rb").read().split(b"\0")
        except OSError:
            continue
        scene = args[2].decode(errors="replace") if len(args) > 2 else ""
        if (len(args) > 2 and args[1] == b"run" and scene.endswith(case_scene_suffix)
                and scene.startswith(os.path.dirname(os.path.abspath(out)) + "/.")
                and os.path.basename(out) in scene):
            pids.append(int(entry))
    return pids


def wait_for_case(suffix, deadline=30):
    end = time.time() + deadline
    while time.time() < end:
        pids = case_pids(suffix)
        if pids:
            return pids
        time.sleep(0.05)
    raise AssertionError("no case process for " + suffix)


# 1. Four cases on one rank and on two ranks: the same rows.
failing = {"packing": {"kind": "file", "file": os.path.abspath(two_pieces), "rattlers": "refuse"},
           "specimen.size": [0.06, 0.06, 0.06]}
cases = [{"dem.law": "standard"}, {"dem.law": "improved"}, failing, {"dem.time_step_factor": 3.0}]
# A case with the FEM: its deal.II run is collective over the case process's own MPI world
# (a build without deal.II, as scripts/sanitize makes, leaves it out).
with_fem = "fem" in os.environ.get("DEMFEM_BUILT_WITH", "").split(",")
if with_fem:
    cases.append({"fem.enabled": True})
else:
    print("skipped the FEM case: this build has no FEM stage")
sweep = write_sweep("ranks", cases)
one, two = out + "_one", out + "_two"
for d in (one, two):
    shutil.rmtree(d, ignore_errors=True)
res = subprocess.run([exe, "sweep", sweep, "--out", one], capture_output=True, text=True,
                     timeout=120)
assert res.returncode == 0, res.stderr
res = subprocess.run(ranks2 + [exe, "sweep", sweep, "--out", two], capture_output=True,
                     text=True, timeout=120)
assert res.returncode == 0, res.stdout + res.stderr
assert sum(line.startswith("[") for line in res.stdout.splitlines()) == len(cases), res.stdout
rows_one, rows_two = csv_rows(one), csv_rows(two)
assert len(rows_one) == len(cases) and rows_one == rows_two, (rows_one, rows_two)
table = json.load(open(os.path.join(two, "sweep.json")))["rows"]
assert [r["case"] for r in table] == ["%03d" % k for k in range(len(cases))]
error = table[2].get("error", "")
assert "piece" in error, table[2]
assert all("error" not in r for r in table[:2] + table[3:]), table
assert table[3]["dem.stable"] is False and table[0]["dem.stable"] is True
if with_fem:
    assert table[4]["fem.dofs"] > 0 and abs(table[4]["compare.E_error_vs_fem"]) < 0.05, table[4]
assert not os.path.exists(os.path.join(two, "cases", "002"))
for r in table:
    assert r["case_rank"] in (0, 1), r
    if "error" not in r:
        s = json.load(open(os.path.join(two, "cases", r["case"], "summary.json")))
        assert s["demfem"]["case_rank"] == r["case_rank"], (s["demfem"], r)
assert {r["case_rank"] for r in table} == {0, 1}, [r["case_rank"] for r in table]
assert {r["case_rank"] for r in json.load(open(os.path.join(one, "sweep.json")))["rows"]} == {0}
assert leftovers(one) == [] and leftovers(two) == []
print("2 ranks: %d rows equal to one rank's, case 002 an error row (%s)" % (len(cases), error))

# A bad case is refused on two ranks as on one: rank 0's one line, exit 2, nothing written.
bad = write_sweep("bad", [{"dem.law": "improved"}, {"material.nu": 0.7}])
bad_out = out + "_bad"
shutil.rmtree(bad_out, ignore_errors=True)
res = subprocess.run(ranks2 + [exe, "sweep", bad, "--out", bad_out], capture_output=True,
                     text=True, timeout=60)
ours = [line for line in res.stderr.splitlines() if line.startswith("demfem")]
assert res.returncode == 2 and len(ours) == 1 and "case 001" in ours[0], (res.returncode, ours)
assert "material.nu" in ours[0] and not os.path.exists(bad_out) and leftovers(bad_out) == []
print("2 ranks: a bad case refused (%s)" % ours[0])

# 2. A case process killed with SIGKILL: its row says so, the other cases complete.
# Fifteen times the steps (3.4 s on a fast 2-core machine): still running when signalled.
slow = {"dem.time_step_factor": 0.02}
sweep = write_sweep("kill", [{"dem.law": "improved"}, slow, {"dem.law": "standard"}],
                    base=slow_scene)
killed = out + "_killed"
shutil.rmtree(killed, ignore_errors=True)
proc = subprocess.Popen(ranks2 + [exe, "sweep", sweep, "--out", killed], stdout=subprocess.PIPE,
                        stderr=subprocess.PIPE, text=True)
pids = wait_for_case(os.path.join("cases", "001.json"))
time.sleep(0.5)
for pid in pids:
    os.kill(pid, signal.SIGKILL)
stdout, stderr = proc.communicate(timeout=120)
assert proc.returncode == 0, stdout + stderr
rows = json.load(open(os.path.join(killed, "sweep.json")))["rows"]
assert len(rows) == 3 and "signal 9" in rows[1].get("error", ""), rows[1]
assert all("error" not in r and r["dem.stable"] for r in (rows[0], rows[2])), rows
assert not os.path.exists(os.path.join(killed, "cases", "001"))
assert os.path.exists(os.path.join(killed, "cases", "002", "summary.json"))
assert leftovers(killed) == [], leftovers(killed)
print("killed case: a row (%s), the other two complete" % rows[1]["error"])

# 3. Interrupted: SIGINT to mpirun, SIGTERM to a one-rank sweep; nothing left. Case 000 is
# slow, so that the signal comes while it runs (a fast one can end, and the sweep with it,
# before the signal).
sweep = write_sweep("interrupt", [slow, slow, {"dem.law": "standard"}], base=slow_scene)
for name, command, sig in [("_int2", ranks2, signal.SIGINT), ("_int1", [], signal.SIGTERM)]:
    target = out + name
    shutil.rmtree(target, ignore_errors=True)
    proc = subprocess.Popen(command + [exe, "sweep", sweep, "--out", target],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_case(os.path.join("cases", "000.json"))
    time.sleep(0.5)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode != 0, (name, stdout, stderr)
    if not command:
        assert proc.returncode == 5 and "interrupted at case 000" in stderr, (proc.returncode,
                                                                              stderr)
    time.sleep(0.5)  # processes the launcher killed are reaped
    assert not os.path.exists(target), (name, os.listdir(target))
    assert leftovers(target) == [], (name, leftovers(target))
    assert case_pids(".json") == [], "case processes outlived the sweep"
    print("interrupted%s: exit %d, nothing written" % (name, proc.returncode))
shutil.rmtree(tmp, ignore_errors=True)
