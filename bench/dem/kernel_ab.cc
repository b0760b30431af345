// The bond kernel against the one before issue 19 (bench/dem/baseline_kernel.cc) and the scalar
// chunked one that preceded the vectorised bond pass (bench/dem/chunked_kernel.cc) in one
// process, alternating evaluation by evaluation on the staggered cube (220,700 bonds): the
// fastest and the median of each, and the ratios of the fastest, which a loaded host disturbs
// least.
//   OMP_NUM_THREADS=1 build/bench/dem/kernel_ab [evaluations, default 150] [sse2]
// ("sse2": the tool's bond pass in SSE2's lanes even where the processor has AVX2).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench/dem/baseline_kernel.h"
#include "bench/dem/chunked_kernel.h"
#include "dem/area_models.h"

using namespace demfem;
using namespace demfem::dem;

int main(int argc, char** argv) {
  const int evaluations = argc > 1 ? std::max(1, std::atoi(argv[1])) : 150;
  const bool allow_avx2 = !(argc > 2 && std::string(argv[2]) == "sse2");
  for (const bool improved : {false, true}) {
    Packing p = staggered_packing({{0.5, 0.5, 0.5}}, 0.02, 0.02);
    BondList b = find_bonds(p, 1e-6);
    std::vector<double> areas = bond_areas(p, b, AreaOptions{});
    ModelOptions o;
    o.law.poisson_term = o.law.shear_term = improved;
    UcsModel m =
        make_ucs_model(std::move(p), std::move(b), std::move(areas), Material{1e9, 0.2, 2500}, o);
    m.kernel = resolve_bond_kernel(o, allow_avx2);
    DemState now = initial_state(m);
    for (std::size_t i = 0; i < m.spheres(); ++i)
      now.u[i] = now.v[i] = {0, 0, -1e-4 * m.packing.position[i].z};
    DemState before = now, chunked = now;
    BaselineScratch scratch;
    std::vector<double> t_now, t_before, t_chunked;
    using Clock = std::chrono::steady_clock;
    for (int e = 0; e < evaluations; ++e) {
      const auto t0 = Clock::now();
      evaluate_bond_forces(m, now, 1e-6, false);
      const auto t1 = Clock::now();
      baseline_evaluate_bond_forces(m, before, scratch, 1e-6, false);
      const auto t2 = Clock::now();
      chunked_evaluate_bond_forces(m, chunked, 1e-6, false);
      const auto t3 = Clock::now();
      t_now.push_back(std::chrono::duration<double>(t1 - t0).count());
      t_before.push_back(std::chrono::duration<double>(t2 - t1).count());
      t_chunked.push_back(std::chrono::duration<double>(t3 - t2).count());
    }
    for (std::vector<double>* t : {&t_now, &t_before, &t_chunked}) std::sort(t->begin(), t->end());
    const double nb = double(m.bonds.size()) * 1e-6;
    const auto rate = [nb](const std::vector<double>& t, std::size_t k) { return nb / t[k]; };
    const std::size_t mid = t_now.size() / 2;
    std::printf(
        "%s law (%s lanes): new %.1f (median %.1f) M bond-steps/s, baseline %.1f (median %.1f), "
        "chunked %.1f (median %.1f); fastest new/baseline %.3f, new/chunked %.3f\n",
        improved ? "improved" : "standard", m.kernel.lanes.c_str(), rate(t_now, 0),
        rate(t_now, mid), rate(t_before, 0), rate(t_before, mid), rate(t_chunked, 0),
        rate(t_chunked, mid), t_before.front() / t_now.front(), t_chunked.front() / t_now.front());
  }
}
