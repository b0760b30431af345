// The force kernel's own data (dem/bond_kernel.h, dem/ucs_model.h): the packed per-bond records
// and per-end entries hold the model's values, the schedule gives each bond to its lower end,
// and the chunked schedule gives the bits of all the bonds first and then all the spheres, on
// any thread count, which are the bits of the kernel before issue 19
// (bench/dem/baseline_kernel.cc).
#include <gtest/gtest.h>

#include <cstring>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "bench/dem/baseline_kernel.h"
#include "dem/area_models.h"
#include "dem/explicit_solver.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

// A staggered block whose lattice is disturbed, so that no two bonds are alike; large enough for
// several of the kernel's sphere chunks on each of three threads.
UcsModel disturbed_model(const ModelOptions& o) {
  Packing p = staggered_packing({{0.2, 0.2, 0.3}}, 0.02, 0.02);  // 3,436 spheres
  for (std::size_t s = 0; s < p.size(); ++s) p.position[s].x += 1e-4 * double((s * 7919) % 13);
  const BondList b = find_bonds(p, 0.05);
  return make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, 0.25, 2500}, o);
}

DemState moving_state(const UcsModel& m) {
  DemState s = initial_state(m);
  for (std::size_t i = 0; i < m.spheres(); ++i) {
    const Vec3 x = m.packing.position[i];
    s.u[i] = {1e-5 * x.y, -2e-5 * x.z, -1e-4 * x.z + 1e-6 * double(i % 5)};
    s.v[i] = {1e-3 * double(i % 3), 0.0, -1e-2 * x.z};
    if (!s.omega.empty()) s.omega[i] = {1e-2 * double(i % 7), 0.0, -1e-2};
  }
  return s;
}

bool same_bits(const void* a, const void* b, std::size_t bytes) {
  return std::memcmp(a, b, bytes) == 0;
}

// Counts the spheres and bonds whose force, stress or δ_t differ in any bit.
long differing(const UcsModel& m, const DemState& a, const DemState& b) {
  long count = 0;
  for (std::size_t s = 0; s < m.spheres(); ++s)
    count += !same_bits(&a.force[s], &b.force[s], sizeof(Vec3)) ||
             !same_bits(&a.stress[s], &b.stress[s], sizeof(SymTensor)) ||
             (!a.moment.empty() && !same_bits(&a.moment[s], &b.moment[s], sizeof(Vec3)));
  for (std::size_t k = 0; k < m.bonds.size(); ++k)
    count += !same_bits(&a.shear_displacement[k], &b.shear_displacement[k], sizeof(Vec3));
  return count;
}

// `evaluations` force evaluations, moving the spheres a little after each by their forces.
template <class Evaluate>
DemState evaluated(const UcsModel& m, int evaluations, Evaluate&& evaluate) {
  DemState s = moving_state(m);
  for (int e = 0; e < evaluations; ++e) {
    evaluate(s, e % 4 == 0);
    for (std::size_t i = 0; i < m.spheres(); ++i) s.u[i] += 1e-9 * s.force[i];
  }
  return s;
}

void set_threads(int threads) {
#ifdef _OPENMP
  omp_set_num_threads(threads);
#else
  (void)threads;
#endif
}

}  // namespace

TEST(KernelLayout, RecordsAndEndsHoldTheModelsValues) {
  const UcsModel m = disturbed_model({});
  ASSERT_EQ(m.bond_records.size(), m.bonds.size());
  for (std::size_t b = 0; b < m.bonds.size(); ++b) {
    const BondRecord& r = m.bond_records[b];
    EXPECT_EQ(r.i, m.bonds.i[b]);
    EXPECT_EQ(r.j, m.bonds.j[b]);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(r.offset0[c], m.offset0(b)[c]);
    EXPECT_EQ(r.initial_length, m.bonds.initial_length[b]);
    EXPECT_EQ(r.area, m.area[b]);
    EXPECT_EQ(r.kn, m.kn[b]);
    EXPECT_EQ(r.kt, m.kt[b]);
  }
  ASSERT_EQ(m.sphere_bond_ends.size(), m.sphere_bonds.size());
  for (std::size_t k = 0; k < m.sphere_bonds.size(); ++k) {
    const int entry = m.sphere_bonds[k];
    const SphereBondEnd& end = m.sphere_bond_ends[k];
    EXPECT_EQ(end.bond, entry >= 0 ? entry : ~entry);
    EXPECT_EQ(end.sign, entry >= 0 ? 1.0f : -1.0f);
    EXPECT_EQ(end.branch,
              entry >= 0 ? m.branch_i[std::size_t(end.bond)] : m.branch_j[std::size_t(end.bond)]);
  }
}

TEST(KernelSchedule, EachBondBelongsToItsLowerEndOnce) {
  const UcsModel m = disturbed_model({});
  const KernelSchedule& k = m.schedule;
  const std::size_t ns = m.spheres();
  ASSERT_EQ(k.own_bond_offset.size(), ns + 1);
  EXPECT_EQ(k.own_bond_offset.front(), 0);
  EXPECT_EQ(std::size_t(k.own_bond_offset.back()), m.bonds.size());
  for (std::size_t s = 0; s < ns; ++s)
    for (int b = k.own_bond_offset[s]; b < k.own_bond_offset[s + 1]; ++b)
      EXPECT_EQ(std::size_t(m.bonds.i[std::size_t(b)]), s);
  ASSERT_EQ(k.lowest_reaching.size(), ns + 1);
  for (std::size_t s = 0; s <= ns; s += 37) {
    int lowest = int(ns);
    for (std::size_t b = 0; b < m.bonds.size(); ++b)
      if (std::size_t(m.bonds.j[b]) >= s) lowest = std::min(lowest, int(m.bonds.i[b]));
    EXPECT_EQ(k.lowest_reaching[s], lowest) << "sphere " << s;
  }
}

TEST(KernelSchedule, BondsInAnotherOrderHaveNone) {
  BondList b;
  b.i = {0, 2};
  b.j = {1, 1};  // the second bond has i > j
  b.initial_length = {1.0, 1.0};
  b.initial_overlap = {0.0, 0.0};
  EXPECT_TRUE(kernel_schedule(b, 3).own_bond_offset.empty());
  b.i = {1, 0};
  b.j = {2, 2};  // i < j, not sorted by i
  EXPECT_TRUE(kernel_schedule(b, 3).own_bond_offset.empty());
  b.i = {0, 1};
  EXPECT_EQ(kernel_schedule(b, 3).own_bond_offset, (std::vector<int>{0, 1, 2, 2}));
}

TEST(KernelSchedule, ChunksGiveTheBitsOfAllBondsThenAllSpheres) {
  // Every law component that changes what the kernel stores or reads.
  std::vector<ModelOptions> variants(6);
  variants[1].law.poisson_term = variants[1].law.shear_term = false;
  variants[2].symmetrisation = Symmetrisation::max_magnitude;
  variants[3].law.rotations = true;
  variants[3].rotational_spring_factor = 1.0;
  variants[3].bond_damping_ratio = 0.1;
  variants[4].skin_extra_terms = false;
  variants[4].stress_relaxation = 0.5;
  variants[5].shear_source = ModelOptions::ShearSource::strain;
  variants[5].law.rotations = true;
  for (std::size_t v = 0; v < variants.size(); ++v) {
    const UcsModel chunked = disturbed_model(variants[v]);
    UcsModel two_passes = chunked;
    two_passes.schedule = {};
    set_threads(1);
    const DemState reference = evaluated(two_passes, 12, [&](DemState& s, bool store) {
      evaluate_bond_forces(two_passes, s, 1e-6, store);
    });
    for (int threads = 1; threads <= 3; ++threads) {
      set_threads(threads);
      const DemState s = evaluated(chunked, 12, [&](DemState& state, bool store) {
        evaluate_bond_forces(chunked, state, 1e-6, store);
      });
      EXPECT_EQ(differing(chunked, s, reference), 0)
          << "variant " << v << ", " << threads << " thread(s)";
    }
  }
  set_threads(1);
}

TEST(KernelBaseline, SameBitsAsTheKernelBeforeIssue19) {
  for (const bool improved : {false, true})
    for (const bool allow_avx2 : {true, false}) {
      ModelOptions o;
      o.law.poisson_term = o.law.shear_term = improved;
      UcsModel m = disturbed_model(o);
      m.kernel = resolve_bond_kernel(o, allow_avx2);
      const DemState now = evaluated(
          m, 12, [&](DemState& s, bool store) { evaluate_bond_forces(m, s, 1e-6, store); });
      BaselineScratch scratch;
      const DemState before = evaluated(m, 12, [&](DemState& s, bool store) {
        baseline_evaluate_bond_forces(m, s, scratch, 1e-6, store);
      });
      EXPECT_GT(m.bonds.size(), 1000u);
      EXPECT_EQ(differing(m, now, before), 0)
          << (improved ? "improved" : "standard") << ", " << m.kernel.lanes << " lanes";
    }
}

// The bond pass in AVX2's lanes and in SSE2's, for every law component (on a processor without
// AVX2 both are SSE2's, and this compares the kernel with itself).
TEST(KernelLanes, Avx2AndSse2GiveTheSameBits) {
  std::vector<ModelOptions> variants(6);
  variants[1].law.poisson_term = variants[1].law.shear_term = false;
  variants[2].shear_clip = ShearClip::norm;
  variants[3].law.rotations = true;
  variants[3].rotational_spring_factor = 1.0;
  variants[3].bond_damping_ratio = 0.1;
  variants[4].skin_extra_terms = false;
  variants[4].shear_clip = ShearClip::component;
  variants[5].shear_source = ModelOptions::ShearSource::strain;
  variants[5].law.rotations = true;
  for (std::size_t v = 0; v < variants.size(); ++v) {
    UcsModel avx2 = disturbed_model(variants[v]);
    UcsModel sse2 = avx2;
    sse2.kernel = resolve_bond_kernel(variants[v], false);
    EXPECT_EQ(sse2.kernel.lanes, "sse2");
    const auto run = [](const UcsModel& m) {
      return evaluated(m, 12,
                       [&](DemState& s, bool store) { evaluate_bond_forces(m, s, 1e-6, store); });
    };
    EXPECT_EQ(differing(avx2, run(avx2), run(sse2)), 0)
        << "variant " << v << ", " << avx2.kernel.lanes << " against sse2";
  }
}
