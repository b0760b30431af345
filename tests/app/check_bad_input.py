"""Every scene in the bad-input corpus must fail with one line on stderr naming a key or file,
exit status 2 or 3, and leave no output behind."""
import os
import subprocess
import sys
import tempfile

exe, corpus = sys.argv[1], sys.argv[2]
failures = 0
for name in sorted(os.listdir(corpus)):
    scene = os.path.join(corpus, name)
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "run")
        p = subprocess.run([exe, "run", scene, "--out", out, "--quiet"], capture_output=True, text=True)
        # Under scripts/sanitize, ASan notes a refused huge allocation (HDF5 on a corrupt header)
        # with a warning line of its own; that is the sanitizer's, not the tool's, output.
        lines = [l for l in p.stderr.splitlines()
                 if l.strip() and "AddressSanitizer failed to allocate" not in l]
        problems = []
        if p.returncode not in (2, 3):
            problems.append(f"exit {p.returncode}")
        if len(lines) != 1 or not lines[0].startswith("demfem: error: "):
            problems.append(f"stderr {lines!r}")
        if os.path.exists(out):
            problems.append("output directory was created")
        print(f"{'FAIL' if problems else 'ok  '} {name}: exit {p.returncode}: {lines[0] if lines else ''}")
        if problems:
            failures += 1
            print("     " + "; ".join(problems))
print(f"{len(os.listdir(corpus)) - failures} passed, {failures} failed")
sys.exit(1 if failures else 0)
