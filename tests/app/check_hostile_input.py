"""Hostile but realistic input, class by class: every case ends in one line naming the key or file
and what is wrong, with the expected exit status (2 bad scene, 3 bad file), no crash, nothing
written. Classes: JSON structure (duplicate keys, numbers beyond a double, deep nesting, a
directory or a device as the scene, unknown top-level keys), packing geometry extremes (tiny and
huge radii, denormal and huge boxes, float32 coordinates), packings the platens cannot load (no
sphere reaches a platen, no bonded piece reaches both), numeric range (underflow, overflow),
cost (too many spheres, FEM refinement, a user memory limit), and a full disk while writing."""
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

exe = sys.argv[1]
BUILT_WITH = set(filter(None, os.environ.get("DEMFEM_BUILT_WITH", "fem,cgal").split(",")))
failures = 0
BASE = {"specimen": {"size": [0.06, 0.06, 0.06]},
        "packing": {"kind": "staggered", "diameter": 0.02},
        "material": {"E": 1e9, "nu": 0.2, "density": 2500},
        "dem": {"law": "improved"},
        "load": {"kind": "ucs", "strain": 1e-4}}


def scene_with(**sections):
    s = json.loads(json.dumps(BASE))
    for k, v in sections.items():
        if v is None:
            s.pop(k, None)
        elif isinstance(v, dict) and isinstance(s.get(k), dict):
            s[k].update(v)
        else:
            s[k] = v
    return json.dumps(s)


def packing_file(path, positions, radii, box):
    with h5py.File(path, "w") as f:
        f["/spheres/position"] = np.asarray(positions, dtype=np.float64)
        f["/spheres/radius"] = np.asarray(radii, dtype=np.float64)
        f.attrs["box"] = np.asarray(box, dtype=np.float64)


def check(label, scene_path, code, needles, command="run", out_dir=None):
    global failures
    out = os.path.join(out_dir or (os.path.dirname(scene_path) if os.path.isfile(scene_path)
                                   else tmp), "out_" + label.replace(" ", "_").replace("/", "_"))
    args = [exe, command, scene_path] + (["--out", out, "--quiet"] if command == "run" else [])

    p = subprocess.run(args, capture_output=True, text=True, timeout=120)
    lines = [l for l in p.stderr.splitlines()
             if l.strip() and "AddressSanitizer failed to allocate" not in l]
    problems = []
    if p.returncode != code:
        problems.append(f"exit {p.returncode}, expected {code}")
    if len(lines) != 1 or not lines[0].startswith("demfem: error: "):
        problems.append(f"stderr {lines!r}")
    else:
        problems += [f"no {n!r} in the message" for n in needles if n not in lines[0]]
    if command == "run" and os.path.exists(out):
        problems.append("an output directory was left")
    print(("FAIL " if problems else "ok   ") + f"{label}: " +
          ("; ".join(problems) if problems else lines[0]))
    failures += bool(problems)


with tempfile.TemporaryDirectory() as tmp:
    def write(name, text):
        path = os.path.join(tmp, name)
        open(path, "w").write(text)
        return path

    # JSON structure.
    check("duplicate top-level key", write("dup.json", scene_with()[:-1] + ', "load": {}}'), 2,
          ["load", "duplicate key"])
    check("duplicate nested key",
          write("dup2.json", scene_with().replace('"nu": 0.2', '"nu": 0.2, "E": 2e9')), 2,
          ["material.E", "duplicate key"])
    check("1e400", write("big.json", scene_with().replace("1000000000.0", "1e400")), 2,
          ["material.E", "outside the range of a double"])
    check("-1e400 in an array",
          write("big2.json", scene_with().replace("[0.06, 0.06, 0.06]", "[0.06, -1e400, 0.06]")),
          2, ["specimen.size[1]", "outside the range"])
    check("10^5 levels of nesting", write("deep.json", "[" * 100000 + "]" * 100000), 2,
          ["nested deeper than"])
    check("10^5 levels inside a key",
          write("deep2.json", scene_with(output={"fields": "@"}).replace(
              '"@"', '{"a": ' * 100000 + "1" + "}" * 100000)), 2, ["output.fields", "nested"])
    os.makedirs(os.path.join(tmp, "scene_dir.json"))
    check("a directory as the scene", os.path.join(tmp, "scene_dir.json"), 3, ["is a directory"])
    check("/dev/zero as the scene", "/dev/zero", 3, ["not a regular file"])
    check("a top-level unknown key", write("unknown.json", json.dumps({"specimn": {}})), 2,
          ["specimn", "unknown key"])
    check("validate: duplicate key", write("dupv.json", scene_with()[:-1] + ', "dem": {}}'), 2,
          ["dem", "duplicate"], command="validate")

    # Numeric range.
    check("E = 1e-300", write("tiny_E.json", scene_with(material={"E": 1e-300})), 2,
          ["material.E", "underflow", "not an instability"])
    check("E = 1e300", write("huge_E.json", scene_with(material={"E": 1e300})), 2,
          ["material.E", "overflow"])
    check("strain 1e-200", write("tiny_strain.json", scene_with(load={"strain": 1e-200})), 2,
          ["load.strain", "underflow"])
    check("denormal specimen", write("denormal.json", scene_with(
        specimen={"size": [1e-310, 1e-310, 1e-310]}, packing={"diameter": 1e-311})), 2,
          ["specimen.size", "1e-100"])
    check("huge specimen", write("huge_box.json", scene_with(specimen={"size": [1e200] * 3})), 2,
          ["specimen.size"])

    # Packing geometry extremes, read from files.
    def file_scene(name, positions, radii, box):
        packing_file(os.path.join(tmp, name + ".h5"), positions, radii, box)
        scene = json.loads(scene_with(specimen={"size": list(box)}))
        scene["packing"] = {"kind": "file", "file": name + ".h5"}
        return write(name + ".json", json.dumps(scene))

    grid = np.stack(np.meshgrid(*[np.linspace(0, 1, 11)] * 3, indexing="ij"), -1).reshape(-1, 3)
    check("1331 spheres of radius 1e-5 in a 1 m box", file_scene("sparse", grid, [1e-5] * 1331,
                                                                [1, 1, 1]), 3, ["no bond"])
    check("radius 1e-300", file_scene("tiny_r", grid, [1e-300] * 1331, [1, 1, 1]), 3,
          ["radius", "below 1e-12 of the box"])
    check("radius 1e300", file_scene("huge_r", grid, [1e300] * 1331, [1, 1, 1]), 3,
          ["radius", "larger than the box"])
    check("denormal box in the file", file_scene("denormal_box", grid * 1e-310, [1e-311] * 1331,
                                                 [1e-310] * 3), 2, ["specimen.size"])
    packing_file(os.path.join(tmp, "denormal_only.h5"), grid * 1e-310, [1e-311] * 1331,
                 [1e-310] * 3)
    scene = json.loads(scene_with())
    scene["packing"] = {"kind": "file", "file": "denormal_only.h5"}
    check("denormal box in a file the scene does not match",
          write("denormal_only.json", json.dumps(scene)), 3, ["box side", "1e-100"])
    f32 = (grid * 0.1).astype(np.float32).astype(np.float64)
    f32[5, 0] = np.float32(0.1) * np.float32(1.0000001)
    check("float32 coordinates just outside the box", file_scene("f32", f32, [0.005] * 1331,
                                                                [0.1, 0.1, 0.1]), 3,
          ["outside the box", "0.100000"])

    # Packings the platens cannot load: refused up front by validate and run (exit 3, naming
    # packing.file), not run to dem.max_steps.
    def column(x, zs):
        return [[x, 0.02, z] for z in zs]

    floating = file_scene("floating", column(0.02, [0.06, 0.08, 0.10, 0.12, 0.14]), [0.01] * 5,
                          [0.04, 0.04, 0.2])
    halves = file_scene("halves", column(0.02, [0.0, 0.02, 0.04]) + column(0.08, [0.06, 0.08, 0.1]),
                        [0.01] * 6, [0.1, 0.04, 0.1])
    short = file_scene("short", column(0.02, [0.0, 0.02, 0.04, 0.06]), [0.01] * 4,
                       [0.04, 0.04, 0.1])
    scene = json.load(open(short))
    scene["packing"]["rattlers"] = "refuse"
    short_refuse = write("short_refuse.json", json.dumps(scene))
    for command in ["validate", "run"]:
        check(f"{command}: no sphere reaches a platen", floating, 3,
              ["packing.file", "floating.h5", "no sphere reaches the bottom platen", "0.0495"],
              command=command)
        check(f"{command}: each half reaches one platen", halves, 3,
              ["packing.file", "no bonded piece reaches both platens", "1 reach the bottom",
               "1 the top"], command=command)
        check(f"{command}: one piece that misses the top (rattlers = refuse)", short_refuse, 3,
              ["packing.file", "no sphere reaches the top platen z = 0.1", "0.0705"],
              command=command)

    # Cost: refused before anything is allocated, naming the key that sets the size.
    check("1.25e8 spheres", write("many.json", scene_with(specimen={"size": [1, 1, 1]},
                                                          packing={"diameter": 0.002})), 2,
          ["packing.diameter", "spheres", "GiB"])
    check("random packing of 1e12 spheres", write("many_random.json", scene_with(
        specimen={"size": [1, 1, 1]}, packing={"kind": "random", "diameter": 1e-4})), 2,
          ["packing.diameter", "GiB"])
    check("explicit random count 1e11", write("count.json", scene_with(
        packing={"kind": "random", "diameter": 0.02, "count": 100000000000})), 2,
          ["packing.count"])
    if "fem" in BUILT_WITH:
        check("fem.initial_refinement = 8", write("fem8.json", scene_with(
            fem={"enabled": True, "initial_refinement": 8})), 2,
              ["fem.initial_refinement", "degrees of freedom"])
    else:
        print("skip fem.initial_refinement = 8: this build has no deal.II")
    check("limits.memory_gib below the estimate", write("limit.json", scene_with(
        limits={"memory_gib": 1e-6})), 2, ["packing.diameter", "limits.memory_gib"])
    # A text packing file is sized by its lines before it is read (at most a sphere a line).
    text_packing = write("lattice.txt", "".join(
        f"{0.02 * i:g} {0.02 * j:g} {0.02 * k:g} 0.01\n"
        for i in range(10) for j in range(10) for k in range(12)))
    scene = json.loads(scene_with(specimen={"size": [0.18, 0.18, 0.22]},
                                  limits={"memory_gib": 1e-6}))
    scene["packing"] = {"kind": "file", "file": text_packing}
    check("limits.memory_gib below a text packing's estimate", write("text_limit.json",
                                                                     json.dumps(scene)), 2,
          ["packing.file", "1.2e+03 spheres", "limits.memory_gib"])
    check("packing command: too many spheres", write("many_pack.json", scene_with(
        specimen={"size": [1, 1, 1]}, packing={"diameter": 0.002})), 2, ["packing.diameter"],
          command="validate")

    # A full disk while writing the results (a 256 kB tmpfs; mounting needs root): an error
    # line, exit 3, no crash in HDF5's exit-time close, nothing left on the disk.
    disk = os.path.join(tmp, "small_disk")
    os.makedirs(disk)
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", disk],
                             capture_output=True).returncode == 0
    if mounted:
        try:
            check("full disk while writing",
                  write("full.json", scene_with(specimen={"size": [0.24, 0.24, 0.24]})), 3,
                  ["cannot write"], out_dir=disk)
            if os.listdir(disk):
                print(f"FAIL the full disk holds {os.listdir(disk)} after the failed run")
                failures += 1
        finally:
            subprocess.run(["umount", disk])
    else:
        print("skip full disk: cannot mount a small tmpfs here (not root)")

    p = subprocess.run([exe, "validate", write("ok.json", scene_with())], capture_output=True,
                       text=True)
    ok = p.returncode == 0 and "estimate:" in p.stdout and "spheres" in p.stdout
    print(("ok   " if ok else "FAIL ") + f"validate prints the estimate: {p.stdout.strip()}")
    failures += not ok
print(f"{failures} failed")
sys.exit(1 if failures else 0)
