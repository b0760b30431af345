"""--out never destroys a user's files: every path that is not a run directory demfem wrote (a
directory of the user's, the scene's own directory, a parent of an input, `/`, `.`, "", a
dangling symlink, a file, the scene itself) is refused before any work with exit 2 and one line
naming --out, and everything there is left byte for byte. A run directory demfem wrote is
replaced; without --out a run goes to out/<scene name>, which never takes another scene's run."""
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile

exe, scene_src = sys.argv[1:3]
failures = 0


def fail(msg):
    global failures
    failures += 1
    print("FAIL " + msg)


def snapshot(root):
    """Every file and link under root with its content hash (or link target)."""
    state = {}
    for base, dirs, files in os.walk(root):
        for name in dirs + files:
            path = os.path.join(base, name)
            rel = os.path.relpath(path, root)
            if os.path.islink(path):
                state[rel] = "link:" + os.readlink(path)
            elif os.path.isfile(path):
                state[rel] = hashlib.sha256(open(path, "rb").read()).hexdigest()
            else:
                state[rel] = "dir"
    return state


def demfem(args, cwd):
    return subprocess.run([exe] + args, capture_output=True, text=True, cwd=cwd)


def expect_refusal(label, args, cwd, watched):
    before = snapshot(watched)
    p = demfem(args, cwd)
    lines = [l for l in p.stderr.splitlines() if l.strip()]
    problems = []
    if p.returncode != 2:
        problems.append(f"exit {p.returncode}")
    if len(lines) != 1 or not lines[0].startswith("demfem: error: --out"):
        problems.append(f"stderr {lines!r}")
    if snapshot(watched) != before:
        problems.append("files changed")
    if problems:
        fail(f"{label}: " + "; ".join(problems))
    else:
        print(f"ok   {label}: {lines[0]}")


def expect_success(label, args, cwd):
    p = demfem(args, cwd)
    if p.returncode != 0:
        fail(f"{label}: exit {p.returncode}: {p.stderr.strip()}")
    else:
        print(f"ok   {label}")
    return p.returncode == 0


with tempfile.TemporaryDirectory() as tmp:
    user = os.path.join(tmp, "user")
    os.makedirs(os.path.join(user, "sub"))
    scene = os.path.join(user, "scene.json")
    shutil.copy(scene_src, scene)
    open(os.path.join(user, "notes.txt"), "w").write("the user's own notes\n")
    open(os.path.join(user, "sub", "data.bin"), "wb").write(os.urandom(1000))
    os.symlink(os.path.join(tmp, "nowhere"), os.path.join(user, "dangling"))
    os.makedirs(os.path.join(tmp, "empty"))
    run = ["run", scene, "--quiet", "--out"]

    expect_refusal("--out the scene's own directory", run + [user], tmp, tmp)
    expect_refusal("--out a parent of the scene", run + [tmp], "/", tmp)
    expect_refusal("--out a user directory without the marker", run + [os.path.join(user, "sub")],
                   tmp, tmp)
    expect_refusal("--out /", run + ["/"], tmp, tmp)
    expect_refusal("--out .", run + ["."], user, tmp)
    expect_refusal("--out ..", run + [".."], os.path.join(user, "sub"), tmp)
    expect_refusal("--out \"\"", run + [""], user, tmp)
    expect_refusal("--out a dangling symlink", run + [os.path.join(user, "dangling")], tmp, tmp)
    expect_refusal("--out a file", run + [os.path.join(user, "notes.txt")], tmp, tmp)
    expect_refusal("--out the scene itself", run + [scene], tmp, tmp)
    expect_refusal("dem --out the scene's directory", ["dem", scene, "--out", user], tmp, tmp)
    expect_refusal("areas --out a parent", ["areas", scene, "--out", tmp], tmp, tmp)
    expect_refusal("packing --out the scene", ["packing", scene, "--out", scene], tmp, tmp)
    expect_refusal("packing --out a user file", ["packing", scene, "--out",
                                                 os.path.join(user, "notes.txt")], tmp, tmp)
    expect_refusal("packing --out a directory", ["packing", scene, "--out", user], tmp, tmp)
    expect_refusal("packing --out a dangling symlink", ["packing", scene, "--out",
                                                        os.path.join(user, "dangling")], tmp, tmp)
    open(os.path.join(user, "mine.checkpoint.h5"), "w").write("not a checkpoint\n")
    expect_refusal("--out beside a user file named like the checkpoint",
                   run + [os.path.join(user, "mine")], tmp, tmp)
    os.remove(os.path.join(user, "mine.checkpoint.h5"))
    readonly = os.path.join(tmp, "readonly")
    os.makedirs(readonly)
    os.chmod(readonly, 0o555)
    if os.access(readonly, os.W_OK):
        print("skip --out in a read-only directory (running as root)")
    else:
        expect_refusal("--out in a read-only directory", run + [os.path.join(readonly, "run")],
                       tmp, tmp)
    os.chmod(readonly, 0o755)

    # What may be written: a new path, an empty directory, demfem's own run directory.
    user_files = {k: v for k, v in snapshot(user).items()}
    out = os.path.join(user, "run")
    if expect_success("--out a new path", run + [out], tmp):
        if not os.path.isfile(os.path.join(out, ".demfem-output")):
            fail("the run directory has no .demfem-output marker")
        expect_success("--out its own earlier run directory", run + [out], tmp)
    expect_success("--out an empty directory", run + [os.path.join(tmp, "empty")], tmp)
    packing = os.path.join(user, "packing.h5")
    if expect_success("packing --out a new file", ["packing", scene, "--out", packing], tmp):
        expect_success("packing --out its own earlier packing", ["packing", scene, "--out", packing],
                       tmp)
    after = snapshot(user)
    lost = [k for k, v in user_files.items() if after.get(k) != v]
    if lost:
        fail(f"user files changed by runs beside them: {lost}")
    # compare and report add files to a finished run only if demfem wrote it.
    for cmd in ("compare", "report"):
        before = snapshot(tmp)
        p = demfem([cmd, os.path.join(user, "sub")], tmp)
        if p.returncode != 3 or snapshot(tmp) != before:
            fail(f"{cmd} into a user directory: exit {p.returncode}, {p.stderr.strip()}")
        else:
            print(f"ok   {cmd} refuses a directory demfem did not write: {p.stderr.strip()}")

    # Without --out: out/<scene name>, one directory per scene; ./out itself is never replaced.
    work = os.path.join(tmp, "work")
    os.makedirs(os.path.join(work, "out"))
    open(os.path.join(work, "out", "earlier.txt"), "w").write("an earlier result\n")
    shutil.copy(scene_src, os.path.join(work, "a.json"))
    shutil.copy(scene_src, os.path.join(work, "b.json"))
    for name in ("a.json", "b.json", "a.json"):
        expect_success(f"run {name} without --out", ["run", name, "--quiet"], work)
    got = sorted(os.listdir(os.path.join(work, "out")))
    if got != ["a", "b", "earlier.txt"]:
        fail(f"default outputs: out/ holds {got}, expected a, b and the user's earlier.txt")
    else:
        print("ok   default outputs out/a and out/b beside the user's out/earlier.txt")
print(f"{failures} failed")
sys.exit(1 if failures else 0)
