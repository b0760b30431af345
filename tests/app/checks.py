"""What the app checks share: one line per check ("ok" or "FAIL", its name and what was seen),
the failures counted, the exit status from them, and a fresh working directory."""
import os
import shutil
import sys

failures = 0


def check(name, ok, detail=""):
    global failures
    failures += not ok
    print(f"{'ok  ' if ok else 'FAIL'} {name} {detail}")


def fresh_directory(path):
    """Empties `path` (a directory under the build tree that the check owns) and creates it."""
    shutil.rmtree(path, ignore_errors=True)
    os.makedirs(path)


def finish():
    print(f"{failures} failed")
    sys.exit(1 if failures else 0)
