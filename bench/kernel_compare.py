#!/usr/bin/python3
"""Today's bond kernel against the one before the law's parts became components (commit 82a0bad,
bench/dem/legacy_kernel.cc), on the paper's staggered cube, one thread, in alternating rounds: the
host's speed drifts by tens of per cent within minutes (docs/dem.md), so each round times both
back to back and the figure is the median of the per-round ratios.

  bench/kernel_compare.py [--bench build/bench/dem/bench_dem] [--rounds 5] [--threads 1]
"""
import argparse
import json
import os
import statistics
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rate(bench, name, threads):
    p = subprocess.run([bench, f"--benchmark_filter=^{name}$", "--benchmark_min_time=1",
                        "--benchmark_format=json"], capture_output=True, text=True, check=True,
                       env=dict(os.environ, OMP_NUM_THREADS=str(threads)))
    return json.loads(p.stdout)["benchmarks"][0]["bond_steps_per_s"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "bench", "dem", "bench_dem"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    for law, arg in (("standard", 0), ("improved", 1)):
        new, old = [], []
        for _ in range(args.rounds):
            new.append(rate(args.bench, f"BM_BondKernel/{arg}", args.threads))
            old.append(rate(args.bench, f"BM_BondKernelLegacy/{arg}", args.threads))
        ratios = [n / o for n, o in zip(new, old)]
        print(f"{law}: components {statistics.median(new) / 1e6:.1f} M bond-steps/s "
              f"(range {min(new) / 1e6:.1f}-{max(new) / 1e6:.1f}), before "
              f"{statistics.median(old) / 1e6:.1f} M ({min(old) / 1e6:.1f}-{max(old) / 1e6:.1f}); "
              f"median ratio {statistics.median(ratios):.3f} over {args.rounds} rounds, "
              f"{args.threads} thread(s)")


if __name__ == "__main__":
    main()
