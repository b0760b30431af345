// Bond-steps per second of the explicit DEM on the paper's staggered cube (33,201 spheres,
// 220,700 bonds), one core: the bond kernel alone and whole explicit steps, both laws.
//   build/bench/dem/bench_dem --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <vector>

#include "bench/dem/baseline_kernel.h"
#include "dem/area_models.h"
#include "dem/explicit_solver.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

const UcsModel& staggered_model(bool improved) {
  static UcsModel models[2];
  static bool built[2] = {false, false};
  if (!built[improved]) {
    Packing p = staggered_packing({{0.5, 0.5, 0.5}}, 0.02, 0.02);
    BondList b = find_bonds(p, 1e-6);
    std::vector<double> areas = bond_areas(p, b, AreaOptions{});
    ModelOptions o;
    o.law.poisson_term = o.law.shear_term = improved;
    models[improved] =
        make_ucs_model(std::move(p), std::move(b), std::move(areas), Material{1e9, 0.2, 2500}, o);
    built[improved] = true;
  }
  return models[improved];
}

void BM_BondKernel(benchmark::State& state) {
  const UcsModel& m = staggered_model(state.range(0) == 1);
  DemState s = initial_state(m);
  for (std::size_t i = 0; i < m.spheres(); ++i)
    s.u[i] = s.v[i] = {0, 0, -1e-4 * m.packing.position[i].z};
  const double dt = 1e-6;
  for (auto _ : state) {
    evaluate_bond_forces(m, s, dt, false);  // as on 19 of every 20 steps (no check)
    benchmark::DoNotOptimize(s.force.data());
  }
  state.counters["bond_steps_per_s"] =
      benchmark::Counter(double(m.bonds.size()), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(state.range(0) ? "improved" : "standard");
}
BENCHMARK(BM_BondKernel)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The same evaluation by the kernel as it was before issue 19 (bench/dem/baseline_kernel.cc):
// bench/kernel_compare.py times both in alternating rounds.
void BM_BondKernelBaseline(benchmark::State& state) {
  const UcsModel& m = staggered_model(state.range(0) == 1);
  DemState s = initial_state(m);
  BaselineScratch scratch;
  for (std::size_t i = 0; i < m.spheres(); ++i)
    s.u[i] = s.v[i] = {0, 0, -1e-4 * m.packing.position[i].z};
  const double dt = 1e-6;
  for (auto _ : state) {
    baseline_evaluate_bond_forces(m, s, scratch, dt, false);
    benchmark::DoNotOptimize(s.force.data());
  }
  state.counters["bond_steps_per_s"] =
      benchmark::Counter(double(m.bonds.size()), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(state.range(0) ? "improved" : "standard");
}
BENCHMARK(BM_BondKernelBaseline)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_ExplicitSteps(benchmark::State& state) {
  const UcsModel& m = staggered_model(state.range(0) == 1);
  ExplicitOptions o;
  o.max_steps = 200;
  o.tolerance = 1e-30;  // never stops early: a fixed number of whole steps
  long steps = 0;
  for (auto _ : state) {
    ExplicitResult r = run_ucs_explicit(m, o);
    steps += r.steps;
    benchmark::DoNotOptimize(r.state.u.data());
  }
  state.counters["bond_steps_per_s"] =
      benchmark::Counter(double(steps) * m.bonds.size(), benchmark::Counter::kIsRate);
  state.SetLabel(state.range(0) ? "improved" : "standard");
}
BENCHMARK(BM_ExplicitSteps)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3);

// STREAM triad a = b + s c over 3 x 128 MB, on the same OpenMP threads as the DEM: the memory
// bandwidth a bond-step's traffic is measured against (counted as 24 bytes per element moved
// by the program, 32 with the write-allocate of a).
void BM_StreamTriad(benchmark::State& state) {
  const long n = 16L << 20;
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
  for (auto _ : state) {
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; ++i) a[i] = b[i] + 3.0 * c[i];
    benchmark::DoNotOptimize(a.data());
  }
  state.counters["bytes_per_s"] =
      benchmark::Counter(24.0 * double(n), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_StreamTriad)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
