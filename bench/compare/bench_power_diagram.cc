// One-core timings of compute_power_diagram on the paper's specimens (issue 5 targets:
// cartesian 132,651 spheres < 5 s, staggered 33,201 < 2 s, 100k random < 2 s). The counters
// split the time into the CGAL build and the area pass, and carry the invariant errors so that
// a fast but wrong run cannot pass unnoticed.
#include <benchmark/benchmark.h>

#include <random>

#include "compare/power_diagram.h"
#include "dem/packing.h"

namespace {

using demfem::compare::compute_power_diagram;
using demfem::compare::PowerDiagram;

struct Input {
  std::vector<std::array<double, 3>> centres;
  std::vector<double> radii;
  std::array<double, 3> box;
};

Input from_packing(const demfem::dem::Packing& p) {
  Input in;
  for (const auto& x : p.position) in.centres.push_back({x.x, x.y, x.z});
  in.radii = p.radius;
  in.box = {p.box.size.x, p.box.size.y, p.box.size.z};
  return in;
}

// Uniform random centres in the 0.5 m cube, radii +-30 % around half the mean spacing (overlaps
// and hidden spheres included): harder for CGAL than a dense packing, which is more regular.
Input random_input(std::size_t count) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Input in;
  in.box = {0.5, 0.5, 0.5};
  const double spacing = std::cbrt(0.125 / double(count));
  for (std::size_t i = 0; i < count; ++i) {
    in.centres.push_back({0.5 * unit(rng), 0.5 * unit(rng), 0.5 * unit(rng)});
    in.radii.push_back(0.5 * spacing * (0.7 + 0.6 * unit(rng)));
  }
  return in;
}

// A jittered cubic lattice (jitter +-20 % of the spacing), closer to a generated DEM packing.
Input jittered_input(int per_side) {
  std::mt19937_64 rng(2025);
  std::uniform_real_distribution<double> jitter(-0.2, 0.2), size(0.7, 1.3);
  Input in;
  in.box = {0.5, 0.5, 0.5};
  const double h = 0.5 / per_side;
  for (int i = 0; i < per_side; ++i)
    for (int j = 0; j < per_side; ++j)
      for (int k = 0; k < per_side; ++k) {
        in.centres.push_back({(i + 0.5 + jitter(rng)) * h, (j + 0.5 + jitter(rng)) * h,
                              (k + 0.5 + jitter(rng)) * h});
        in.radii.push_back(0.5 * h * size(rng));
      }
  return in;
}

void run(benchmark::State& state, const Input& in) {
  PowerDiagram d;
  for (auto _ : state) {
    d = compute_power_diagram(in.centres, in.radii, in.box);
    benchmark::DoNotOptimize(d.faces.data());
  }
  state.counters["spheres"] = double(in.radii.size());
  state.counters["faces"] = double(d.faces.size());
  state.counters["mirrors"] = double(d.mirror_count);
  state.counters["hidden"] = double(d.hidden_count);
  state.counters["build_s"] = d.build_seconds;
  state.counters["area_s"] = d.area_seconds;
  state.counters["volume_err"] = d.volume_error;
  state.counters["wall_err"] = d.wall_area_error;
  state.counters["ok"] = d.invariants_ok ? 1 : 0;
  state.counters["lattice_step"] = d.lattice_step;
}

void BM_Cartesian132651(benchmark::State& state) {
  static const Input in =
      from_packing(demfem::dem::cartesian_packing({{0.5, 0.5, 0.5}}, 0.01, 0.01));
  run(state, in);
}
// The same cube with one centre nudged by 1e-6 d: no longer on a grid, so it takes the general
// path, where CGAL decides the near-degenerate tests in multiprecision (docs/areas.md).
void BM_CartesianOffGrid132651(benchmark::State& state) {
  static const Input in = [] {
    Input i = from_packing(demfem::dem::cartesian_packing({{0.5, 0.5, 0.5}}, 0.01, 0.01));
    i.centres[i.centres.size() / 2][0] += 1e-8;
    return i;
  }();
  run(state, in);
}
void BM_Staggered33201(benchmark::State& state) {
  static const Input in =
      from_packing(demfem::dem::staggered_packing({{0.5, 0.5, 0.5}}, 0.02, 0.02));
  run(state, in);
}
void BM_Random100k(benchmark::State& state) {
  static const Input in = random_input(100000);
  run(state, in);
}
void BM_Jittered103823(benchmark::State& state) {
  static const Input in = jittered_input(47);  // 47^3 = 103,823
  run(state, in);
}

BENCHMARK(BM_Cartesian132651)->Unit(benchmark::kSecond)->Iterations(2);
BENCHMARK(BM_CartesianOffGrid132651)->Unit(benchmark::kSecond)->Iterations(2);
BENCHMARK(BM_Staggered33201)->Unit(benchmark::kSecond)->Iterations(2);
BENCHMARK(BM_Random100k)->Unit(benchmark::kSecond)->Iterations(2);
BENCHMARK(BM_Jittered103823)->Unit(benchmark::kSecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
