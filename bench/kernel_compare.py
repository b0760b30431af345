#!/usr/bin/python3
"""The tool's bond kernel against the one before issue 19 (bench/dem/baseline_kernel.cc), on the
paper's staggered cube, in alternating rounds: the host's speed drifts by tens of per cent within
minutes (docs/dem.md), so each round times both back to back, in an order that alternates from
round to round, and the figures are the medians (and ranges) over the rounds, the speed-ups the
medians of the per-round ratios.

  bench/kernel_compare.py [--bench build/bench/dem/bench_dem] [--rounds 5] [--threads 1 2]
                          [--min-time 1] [--laws standard improved]

With several thread counts each round times every kernel at every count; the report gives the
rates per core (rate / threads) and each kernel's speed-up from the first count to the others.
"""
import argparse
import json
import os
import statistics
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KERNELS = (("new", "BM_BondKernel"), ("baseline", "BM_BondKernelBaseline"))
LAWS = {"standard": 0, "improved": 1}


def rate(bench, name, threads, min_time):
    p = subprocess.run([bench, f"--benchmark_filter=^{name}$", f"--benchmark_min_time={min_time}",
                        "--benchmark_format=json"], capture_output=True, text=True, check=True,
                       env=dict(os.environ, OMP_NUM_THREADS=str(threads)))
    return json.loads(p.stdout)["benchmarks"][0]["bond_steps_per_s"]


def spread(values, scale=1e-6):
    return (f"{statistics.median(values) * scale:.1f} "
            f"({min(values) * scale:.1f}-{max(values) * scale:.1f})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "bench", "dem", "bench_dem"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--min-time", type=float, default=1.0)
    ap.add_argument("--laws", nargs="+", choices=sorted(LAWS), default=["standard", "improved"])
    args = ap.parse_args()
    for law in args.laws:
        # rates[kernel][threads] -> one value per round
        rates = {k: {t: [] for t in args.threads} for k, _ in KERNELS}
        for r in range(args.rounds):
            order = KERNELS if r % 2 == 0 else KERNELS[::-1]
            for t in args.threads:
                for kernel, name in order:
                    rates[kernel][t].append(rate(args.bench, f"{name}/{LAWS[law]}", t,
                                                 args.min_time))
        print(f"{law} law, {args.rounds} rounds, M bond-steps/s median (range):")
        for t in args.threads:
            new, old = rates["new"][t], rates["baseline"][t]
            ratios = [n / o for n, o in zip(new, old)]
            print(f"  {t} thread(s): new {spread(new)}, per core {spread([x / t for x in new])}; "
                  f"baseline {spread(old)}, per core {spread([x / t for x in old])}; "
                  f"new/baseline {statistics.median(ratios):.3f} "
                  f"({min(ratios):.3f}-{max(ratios):.3f})")
        first = args.threads[0]
        for t in args.threads[1:]:
            for kernel, _ in KERNELS:
                ups = [b / a for a, b in zip(rates[kernel][first], rates[kernel][t])]
                print(f"  {kernel}: {t} vs {first} thread(s) speed-up {statistics.median(ups):.2f}x "
                      f"({min(ups):.2f}-{max(ups):.2f})")


if __name__ == "__main__":
    main()
