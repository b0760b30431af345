// The parts of a distributed run (dem/partition.h): a sphere's Morton key, a partition that owns
// every sphere once in balanced parts, and parts whose owned spheres get the whole model's
// forces and stresses bit for bit from the same state.
#include <gtest/gtest.h>

#include <cstring>

#include "dem/area_models.h"
#include "dem/explicit_solver.h"
#include "dem/partition.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

UcsModel staggered_model(const ModelOptions& o) {
  const double d = 0.02;
  Packing p = staggered_packing({{5 * d, 5 * d, 5 * d}}, d, d);
  BondList b = find_bonds(p, 1e-6);
  AreaOptions ao;
  const std::vector<double> area = bond_areas(p, b, ao);
  return make_ucs_model(p, b, area, Material{1e9, 0.25, 2500}, o);
}

// A state with every field set to something that differs from sphere to sphere.
DemState busy_state(const UcsModel& m) {
  DemState s = initial_state(m);
  for (std::size_t i = 0; i < m.spheres(); ++i) {
    const Vec3 x = m.packing.position[i];
    s.u[i] = {1e-6 * x.y, -2e-6 * x.z, -1e-5 * x.z + 1e-7 * x.x * x.y};
    s.v[i] = {1e-4 * x.x, 0, -3e-4 * x.z};
    if (!s.omega.empty()) s.omega[i] = {1e-3 * x.y, 2e-3 * x.x, 0};
    s.stress[i] = {-1e5 * x.x, 2e4, -1e6 * (1 + x.z), 3e3 * x.y, 1e3, -2e3 * x.x};
  }
  for (std::size_t b = 0; b < m.bonds.size(); ++b)
    s.shear_displacement[b] = {1e-9 * double(b % 7), 0, 1e-9};
  return s;
}

bool same_bits(const Vec3& a, const Vec3& b) {
  return std::memcmp(&a, &b, sizeof(Vec3)) == 0;
}
bool same_bits(const SymTensor& a, const SymTensor& b) {
  return std::memcmp(&a, &b, sizeof(SymTensor)) == 0;
}

}  // namespace

TEST(Partition, MortonKeysFollowTheZOrder) {
  Packing p;
  p.box.size = {1, 1, 1};
  p.position = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  p.radius.assign(5, 0.1);
  const auto k = morton_keys(p);
  const std::uint64_t top = (1u << 21) - 1;  // 21 ones, spread to every third bit
  std::uint64_t spread = 0;
  for (int bit = 0; bit < 21; ++bit) spread |= std::uint64_t(1) << (3 * bit);
  EXPECT_EQ(top, 0x1fffffu);
  EXPECT_EQ(k[0], 0u);
  EXPECT_EQ(k[1], spread);       // x in bits 0, 3, 6, ...
  EXPECT_EQ(k[2], spread << 1);  // y in bits 1, 4, ...
  EXPECT_EQ(k[3], spread << 2);  // z in bits 2, 5, ...
  EXPECT_EQ(k[4], spread | spread << 1 | spread << 2);
}

TEST(Partition, EverySphereOwnedOnceInBalancedParts) {
  const UcsModel m = staggered_model({});
  for (int parts : {1, 2, 3, 7}) {
    const std::vector<int> owner = partition_spheres(m, parts);
    std::vector<double> weight(std::size_t(parts), 0.0);
    double total = 0;
    for (std::size_t s = 0; s < m.spheres(); ++s) {
      ASSERT_GE(owner[s], 0);
      ASSERT_LT(owner[s], parts);
      weight[std::size_t(owner[s])] += 1.0 + m.coordination[s];
      total += 1.0 + m.coordination[s];
    }
    for (double w : weight)  // within one sphere's weight (at most 1 + 14) of an equal share
      EXPECT_NEAR(w, total / parts, 15.0) << parts << " parts";
    std::size_t owned = 0, bonds = 0;
    const PartitionCost cost = partition_cost(m, owner, parts);
    for (int r = 0; r < parts; ++r) {
      const ModelPart part = model_part(m, owner, r);
      // The paper's law: the ghosts are the first bond layer, as the cost counts them.
      EXPECT_EQ(cost.ghosts[std::size_t(r)], long(part.global_sphere.size() - part.owned));
      EXPECT_EQ(cost.owned[std::size_t(r)], long(part.owned));
      EXPECT_LE(cost.neighbours[std::size_t(r)], parts - 1);
      if (parts > 1) {
        EXPECT_GE(cost.neighbours[std::size_t(r)], 1);
      }
      owned += part.owned;
      for (char o : part.owned_bond) bonds += o != 0;
      for (std::size_t k = 0; k < part.owned; ++k)
        EXPECT_EQ(owner[std::size_t(part.global_sphere[k])], r);
    }
    EXPECT_EQ(owned, m.spheres());
    EXPECT_EQ(bonds, m.bonds.size());  // each bond counted by one part
  }
  EXPECT_THROW(partition_spheres(m, 0), std::invalid_argument);
}

// The owned spheres of every part get the whole model's net force and new stress, bit for bit,
// for the paper's law, the strain source (the neighbours' gradients) and the authors' reading
// (rotations with springs, dashpots, donor stresses, max-magnitude symmetrisation).
TEST(Partition, OwnedSpheresGetTheWholeModelsForcesBitForBit) {
  ModelOptions paper;
  ModelOptions strain;
  strain.shear_source = ModelOptions::ShearSource::strain;
  ModelOptions authors;
  authors.law.rotations = true;
  authors.rotational_spring_factor = 0.01;
  authors.bond_damping_ratio = 0.233;
  authors.skin_stress = SkinStress::inner_neighbour;
  authors.symmetrisation = Symmetrisation::max_magnitude;
  authors.skin_extra_terms = false;
  for (const ModelOptions& o : {paper, strain, authors}) {
    const UcsModel m = staggered_model(o);
    DemState whole = busy_state(m);
    const DemState start = whole;
    evaluate_bond_forces(m, whole, 1e-6);
    const std::vector<int> owner = partition_spheres(m, 3);
    for (int r = 0; r < 3; ++r) {
      const ModelPart part = model_part(m, owner, r);
      ASSERT_GE(part.complete, part.owned);
      DemState local = part_state(part, start);
      evaluate_bond_forces(part.model, local, 1e-6);
      for (std::size_t k = 0; k < part.owned; ++k) {
        const std::size_t g = std::size_t(part.global_sphere[k]);
        ASSERT_TRUE(same_bits(local.force[k], whole.force[g])) << "sphere " << g;
        ASSERT_TRUE(same_bits(local.stress[k], whole.stress[g])) << "sphere " << g;
        if (o.law.rotations) {
          ASSERT_TRUE(same_bits(local.moment[k], whole.moment[g]));
        }
      }
      for (std::size_t b = 0; b < part.global_bond.size(); ++b)
        ASSERT_TRUE(same_bits(local.shear_displacement[b],
                              whole.shear_displacement[std::size_t(part.global_bond[b])]));
    }
  }
}
