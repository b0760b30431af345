#!/usr/bin/python3
"""Scaling of the distributed explicit DEM past this machine, on paper (issue 19, item 5), and
the static solver's distributed spring solves measured on 1 and 2 ranks.

Measured here:
  1. the explicit step on staggered cubes (d = 2 cm, improved law, alpha areas, 200 fixed steps,
     one thread a rank) on 1 and 2 ranks, in alternating rounds: time a step, the ghost exchange,
     the ghosts and bytes a step (summary.json, dem.ranks_*);
  1b. the static solver (ML spring solves across the ranks) on the --static-sides cubes, 1 and
     2 ranks, alternating: wall time, iterations, E against the 1-rank E;
  2. the Morton partition's ghosts and neighbour parts for P = 2 ... 1024 on cubes up to 10^6
     spheres (build/bench/dem/partition_stats);
  3. the kernel's rate and the STREAM triad (build/bench/dem/bench_dem), for the bandwidth fraction.
Modelled: a step on P ranks = the rank's bonds / the measured per-core rate + its ghost exchange
(packing at the measured per-ghost cost, one message a neighbour part at an assumed latency, the
bytes at an assumed link bandwidth) + the checks' allreduce every 20 steps; ghosts a rank from
the surface law g = c (N/P)^(2/3) fitted to item 2. The model is checked against item 1.

Writes the section between the markers in reports/scaling.md and reports/scaling-distributed.csv.
  bench/distributed_scaling.py [--sides 20 40] [--static-sides 20 30] [--rounds 3]
                               [--mpirun mpirun]
"""
import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN = "<!-- distributed: written by bench/distributed_scaling.py -->"
END = "<!-- end distributed -->"

# Assumed for the cluster projection (not measured here): an InfiniBand-class network.
LATENCY_S = 2e-6         # per message
LINK_BYTES_PER_S = 10e9  # per rank
BYTES_PER_BOND_STEP = 230  # memory traffic of one improved-law bond-step (docs/dem.md)
CHECK_INTERVAL = 20      # steps between the checks' allreduce (dem::ExplicitOptions)
BYTES_PER_SPHERE_STATE = 200 + 350 * 6.65  # the explicit model + state, a sphere (cost estimate)


def scene(side, runs, static=False):
    L = round(0.02 * (side - 1), 6)
    dem = ({"law": "improved", "area_model": "alpha", "solver": "static",
            "static_spring_solver": "ml"} if static else
           {"law": "improved", "area_model": "alpha", "solver": "explicit",
            "max_steps": 200, "tolerance": 1e-30})
    s = {"name": f"staggered{side}_" + ("static_ml" if static else "fixed200"),
         "specimen": {"size": [L, L, L]},
         "packing": {"kind": "staggered", "diameter": 0.02},
         "material": {"E": 1.0e9, "nu": 0.2, "density": 2500},
         "dem": dem,
         "load": {"kind": "ucs", "platens": "frictionless", "strain": 1e-4},
         "output": {"fields": False}}
    os.makedirs(runs, exist_ok=True)
    path = os.path.join(runs, s["name"] + ".json")
    json.dump(s, open(path, "w"), indent=2)
    return path


def run(exe, mpirun, path, ranks, runs, tag):
    out = os.path.join(runs, f"{os.path.basename(path)[:-5]}_np{ranks}_{tag}")
    cmd = [exe, "dem", path, "--out", out, "--quiet"]
    if ranks > 1:
        cmd = [mpirun, "--allow-run-as-root", "--oversubscribe", "--bind-to", "none", "-np",
               str(ranks)] + cmd
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise SystemExit(f"{out}: exit {p.returncode}: {p.stderr[-400:]}")
    d = json.load(open(os.path.join(out, "summary.json")))["dem"]
    if d.get("ranks") != ranks:
        raise SystemExit(f"{out}: dem.ranks {d.get('ranks')}, expected {ranks}")
    return d


def bench_rate(bench):
    def one(name):
        p = subprocess.run([bench, f"--benchmark_filter=^{name}$", "--benchmark_min_time=1",
                            "--benchmark_format=json"], capture_output=True, text=True,
                           check=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
        return json.loads(p.stdout)["benchmarks"][0]
    kernel = one("BM_BondKernel/1")["bond_steps_per_s"]
    triad = one("BM_StreamTriad")["bytes_per_s"]
    return kernel, triad


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demfem", default=os.path.join(ROOT, "build", "demfem"))
    ap.add_argument("--partition-stats",
                    default=os.path.join(ROOT, "build", "bench", "dem", "partition_stats"))
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "bench", "dem", "bench_dem"))
    ap.add_argument("--mpirun", default="mpirun")
    ap.add_argument("--sides", type=int, nargs="+", default=[20, 40])
    ap.add_argument("--static-sides", type=int, nargs="+", default=[20, 30])
    ap.add_argument("--partition-sides", type=int, nargs="+", default=[20, 40, 80])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--runs", default=os.path.join(ROOT, "runs", "scaling-distributed"))
    ap.add_argument("--report", default=os.path.join(ROOT, "reports", "scaling.md"))
    args = ap.parse_args()
    load = os.getloadavg()[0]

    # 1. Measured: 1 and 2 ranks, alternating.
    measured = []
    for side in args.sides:
        path = scene(side, args.runs)
        t = {1: [], 2: []}
        last = {}
        for k in range(args.rounds):
            for ranks in (1, 2):
                d = run(args.demfem, args.mpirun, path, ranks, args.runs, f"r{k}")
                t[ranks].append(d["solve_seconds"] / d["steps"])
                last[ranks] = d
        d1, d2 = last[1], last[2]
        row = {"side": side, "spheres": d1["spheres"], "bonds": d1["bonds"],
               "step_s_1": statistics.median(t[1]), "step_s_2": statistics.median(t[2]),
               "step_ms_1_range": f"{min(t[1]) * 1e3:.3g}-{max(t[1]) * 1e3:.3g}",
               "step_ms_2_range": f"{min(t[2]) * 1e3:.3g}-{max(t[2]) * 1e3:.3g}",
               "ghosts_2": d2["ranks_ghost_spheres"], "owned_2": d2["ranks_owned_spheres"],
               "bonds_2": d2["ranks_bonds"],
               "exchange_s_per_step_2": d2["exchange_seconds"] / d2["steps"],
               "exchange_bytes_per_step_2": d2["exchange_bytes_per_step"]}
        row["speedup_2"] = row["step_s_1"] / row["step_s_2"]
        measured.append(row)
        print(f"side {side}: {row['spheres']} spheres, 1 rank {row['step_s_1'] * 1e3:.2f} ms, "
              f"2 ranks {row['step_s_2'] * 1e3:.2f} ms a step ({row['speedup_2']:.2f}x)",
              file=sys.stderr)

    # 1b. Measured: the static solver, its ML spring solves on 1 and 2 ranks, alternating.
    static_rows = []
    for side in args.static_sides:
        path = scene(side, args.runs, static=True)
        t = {1: [], 2: []}
        last = {}
        for k in range(args.rounds):
            for ranks in (1, 2):
                d = run(args.demfem, args.mpirun, path, ranks, args.runs, f"r{k}")
                t[ranks].append(d["solve_seconds"])
                last[ranks] = d
        row = {"spheres": last[1]["spheres"], "equations": last[1]["static_equations"],
               "solve_s_1": statistics.median(t[1]), "solve_s_2": statistics.median(t[2]),
               "gmres": [last[r]["static_iterations"] for r in (1, 2)],
               "cg": [last[r]["static_cg_iterations"] for r in (1, 2)],
               "E_relative_difference": abs(last[2]["E_macro"] / last[1]["E_macro"] - 1)}
        row["speedup_2"] = row["solve_s_1"] / row["solve_s_2"]
        static_rows.append(row)
        print(f"static side {side}: {row['spheres']} spheres, 1 rank {row['solve_s_1']:.2f} s, "
              f"2 ranks {row['solve_s_2']:.2f} s ({row['speedup_2']:.2f}x)", file=sys.stderr)

    # 2. Partition costs.
    parts = [2, 4, 8, 16, 32, 64, 128, 256, 512, 1024]
    partitions = []
    for side in args.partition_sides:
        p = subprocess.run([args.partition_stats, str(side)] + [str(x) for x in parts],
                           capture_output=True, text=True, check=True)
        partitions.append(json.loads(p.stdout))
    xs, ys = [], []
    for pt in partitions:
        for q in pt["parts"]:
            n = pt["spheres"] / q["P"]
            if n >= 1000:  # the surface law holds for parts of many cells
                xs.append(n)
                ys.append(q["ghosts_max"])
    c_surface = float(np.exp(np.mean(np.log(np.array(ys)) - 2.0 / 3.0 * np.log(np.array(xs)))))
    neighbours_max = max(q["neighbours_max"] for pt in partitions for q in pt["parts"])

    # 3. Rate and bandwidth.
    rate, triad = bench_rate(args.bench)
    # Per-ghost pack, copy and unpack cost on this machine (shared memory), from the 2-rank runs.
    per_ghost = statistics.median(
        r["exchange_s_per_step_2"] / max(1, max(r["ghosts_2"])) for r in measured)
    bonds_per_sphere = measured[-1]["bonds"] / measured[-1]["spheres"]
    # The per-core rate of whole steps (kernel + update + checks) from the largest 1-rank run.
    step_rate = measured[-1]["bonds"] / measured[-1]["step_s_1"]

    def ghosts(n_per_rank):
        return c_surface * n_per_rank ** (2.0 / 3.0)

    def step_time(N, P, cluster=True):
        if P == 1:
            return N * bonds_per_sphere / step_rate
        n = N / P
        g = ghosts(n)
        # bonds of a rank: its own plus those to its ghosts computed twice (about one per ghost)
        compute = (n * bonds_per_sphere + g * 1.0) / step_rate
        pack = g * per_ghost if not cluster else g * 15 * 8 * 3 / triad  # pack, copy, unpack
        wire = (min(P - 1, neighbours_max) * LATENCY_S + g * 15 * 8 / LINK_BYTES_PER_S
                if cluster else 0.0)
        reduce = 2 * math.log2(P) * LATENCY_S / CHECK_INTERVAL if cluster else 0.0
        return compute + pack + wire + reduce

    # Check: the model (this machine: shared memory, no wire) against the 2-rank measurements.
    checks = []
    for r in measured:
        N = r["spheres"]
        n = max(r["owned_2"])
        g = max(r["ghosts_2"])
        bonds_rank = max(r["bonds_2"])
        predicted = bonds_rank / step_rate + g * per_ghost
        checks.append((r, predicted))

    strong, weak = [], []
    for N in (1e7, 1e8):
        t1 = step_time(N, 1)
        for P in (64, 128, 256, 512, 1024):
            t = step_time(N, P)
            strong.append({"N": N, "P": P, "step_s": t, "speedup": t1 / t,
                           "efficiency": t1 / t / P, "ghosts": ghosts(N / P),
                           "memory_gb_replicated": N * BYTES_PER_SPHERE_STATE / 1e9,
                           "memory_gb_distributed": (N / P + ghosts(N / P)) *
                           BYTES_PER_SPHERE_STATE / 1e9})
    for n in (1e4, 1e5, 1e6):
        t1 = step_time(n, 1)
        for P in (1, 64, 256, 1024):
            t = step_time(n * P, P) if P > 1 else t1
            weak.append({"per_rank": n, "P": P, "N": n * P, "step_s": t, "efficiency": t1 / t})

    with open(os.path.join(ROOT, "reports", "scaling-distributed.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(strong[0]))
        w.writeheader()
        w.writerows(strong)

    lines = [BEGIN, "", "## Distributed explicit DEM: measured on 1-2 ranks, modelled to 1024",
             "", f"Written by `bench/distributed_scaling.py` (load average {load:.1f} when it "
             f"started; this machine has 2 cores, other work was running, so the times drift; "
             f"{args.rounds} alternating rounds, medians). Method and limits: "
             "docs/distributed.md.", "",
             "### Measured here (staggered cubes, improved law, 200 fixed steps, 1 thread a rank)",
             "",
             "| spheres | bonds | 1 rank, ms/step | 2 ranks, ms/step | speed-up | ghosts/rank "
             "| exchange ms/step | bytes/step | model, 2 ranks ms/step |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r, predicted in checks:
        lines.append(f"| {r['spheres']:,} | {r['bonds']:,} | {r['step_s_1'] * 1e3:.2f} "
                     f"({r['step_ms_1_range']}) | {r['step_s_2'] * 1e3:.2f} ({r['step_ms_2_range']})"
                     f" | {r['speedup_2']:.2f} | {max(r['ghosts_2']):,} | "
                     f"{r['exchange_s_per_step_2'] * 1e3:.3f} | "
                     f"{r['exchange_bytes_per_step_2']:,.0f} | {predicted * 1e3:.2f} |")
    lines += ["", "### The static solver: ML's spring solves across the ranks", "",
              "The same cubes' static fixed point (`dem.static_spring_solver = ml`, 1 thread a "
              "rank): the spring matrix's rows spread over the ranks, the fixed-point iteration "
              "whole on each (docs/distributed.md). Wall time of the static solve "
              "(`solve_seconds`: setup, GMRES, final state).", "",
              "| spheres | unknowns | 1 rank, s | 2 ranks, s | speed-up | GMRES its (1, 2 ranks) "
              "| CG its (1, 2 ranks) | E, 2 ranks against 1 |", "|---|---|---|---|---|---|---|---|"]
    for r in static_rows:
        lines.append(f"| {r['spheres']:,} | {r['equations']:,} | {r['solve_s_1']:.2f} | "
                     f"{r['solve_s_2']:.2f} | {r['speedup_2']:.2f} | {r['gmres'][0]}, "
                     f"{r['gmres'][1]} | {r['cg'][0]}, {r['cg'][1]} | "
                     f"{r['E_relative_difference']:.1e} |")
    lines += ["", "Not modelled past this machine: the replicated fixed-point map and Krylov "
              "vectors would bind before the spring solves do.", ""]
    lines += ["", f"Whole steps run at {step_rate / 1e6:.1f} M bond-steps/s on one core (the "
              f"largest cube); the bond kernel alone (`bench_dem`, BM_BondKernel/1, 1 thread) at "
              f"{rate / 1e6:.1f} M. The STREAM triad moves {triad / 1e9:.1f} GB/s on one thread: "
              f"the kernel at {rate / 1e6:.1f} M bond-steps/s and the {BYTES_PER_BOND_STEP} bytes "
              f"a bond-step counted in docs/dem.md (\"Parallel forces\") moves "
              f"{rate * BYTES_PER_BOND_STEP / 1e9:.1f} GB/s, {rate * BYTES_PER_BOND_STEP / triad:.0%}"
              " of it (the bandwidth fraction): the kernel is bound by its arithmetic, not by "
              "memory.", "",
              "### The partition (Morton curve, `build/bench/dem/partition_stats`)", "",
              "| spheres | P | spheres/rank | ghosts/rank (max) | ghosts/owned | neighbour parts "
              "(max) |", "|---|---|---|---|---|---|"]
    for pt in partitions:
        for q in pt["parts"]:
            if q["P"] in (2, 8, 64, 512, 1024):
                lines.append(f"| {pt['spheres']:,} | {q['P']} | {q['owned_mean']:,.0f} | "
                             f"{q['ghosts_max']:,} | {q['ghosts_max'] / q['owned_mean']:.2f} | "
                             f"{q['neighbours_max']} |")
    lines += ["", f"Fitted surface law: ghosts/rank = {c_surface:.2f} (N/P)^(2/3) (parts of at "
              f"least 1000 spheres); at most {neighbours_max} neighbour parts.", "",
              "### Model", "",
              f"A step on P ranks = (N/P bonds + one bond a ghost) / {step_rate / 1e6:.1f} M "
              f"bond-steps/s + packing and unpacking the ghosts (15 doubles each, three passes at "
              f"the triad's {triad / 1e9:.1f} GB/s) + one message per neighbour part at "
              f"{LATENCY_S * 1e6:.0f} µs + the ghosts' bytes at {LINK_BYTES_PER_S / 1e9:.0f} GB/s"
              f" + the checks' allreduce (2 log2 P latencies every {CHECK_INTERVAL} steps). "
              "Latency and link bandwidth are assumed (an InfiniBand-class cluster), not "
              "measured here. On this machine the model uses the measured per-ghost exchange "
              f"cost instead ({per_ghost * 1e9:.0f} ns a ghost, shared memory) and no wire "
              "terms; the last column of the first table is that prediction.", "",
              "**Strong scaling** (fixed N):", "",
              "| N | P | ms/step | speed-up | efficiency | ghosts/rank | memory/rank, replicated "
              "setup (GB) | memory/rank, distributed setup (GB) |",
              "|---|---|---|---|---|---|---|---|"]
    for s in strong:
        lines.append(f"| {s['N']:.0e} | {s['P']} | {s['step_s'] * 1e3:.3g} | {s['speedup']:.0f} | "
                     f"{s['efficiency']:.0%} | {s['ghosts']:,.0f} | "
                     f"{s['memory_gb_replicated']:.0f} | {s['memory_gb_distributed']:.3f} |")
    lines += ["", "**Weak scaling** (fixed spheres a rank):", "",
              "| spheres/rank | P | N | ms/step | efficiency |", "|---|---|---|---|---|"]
    for w in weak:
        lines.append(f"| {w['per_rank']:.0e} | {w['P']} | {w['N']:.0e} | "
                     f"{w['step_s'] * 1e3:.3g} | {w['efficiency']:.0%} |")
    lines += ["", "**What binds.** The step loop scales: its communication is a surface against "
              "a volume, so efficiency stays high while a rank holds more than about 10^4 "
              "spheres. What does not scale yet is the setup: every rank builds the whole model "
              "and holds the whole final state (docs/distributed.md, limits), "
              f"about {BYTES_PER_SPHERE_STATE / 1e3:.1f} kB a sphere, so 10^7 spheres need about "
              f"{1e7 * BYTES_PER_SPHERE_STATE / 1e9:.0f} GB on every rank and 10^8 about "
              f"{1e8 * BYTES_PER_SPHERE_STATE / 1e9:.0f} GB: beyond a node until the model is "
              "built per part. The last column is what a per-part setup would need.", "", END]
    section = "\n".join(lines) + "\n"

    text = open(args.report).read() if os.path.exists(args.report) else ""
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + section + text[text.index(END) + len(END) + 1:]
    else:
        text = text.rstrip("\n") + "\n\n" + section
    with open(args.report, "w") as f:
        f.write(text)
    print(f"wrote {args.report}", file=sys.stderr)


if __name__ == "__main__":
    main()
