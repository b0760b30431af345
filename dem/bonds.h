// Bonds: made once at t = 0 between every pair whose gap is within a tolerance. They never break.
#pragma once

#include <cstdint>
#include <vector>

#include "dem/packing.h"

namespace demfem::dem {

struct BondList {
  std::vector<std::int32_t> i, j;       // sphere indices, i < j, sorted by (i, j) for locality
  std::vector<double> initial_length;   // L0: the stress-free state (method notes §2)
  std::vector<double> initial_overlap;  // γ = R1 + R2 − L0 (negative = gap); enters only Eq. 24
  std::size_t size() const { return i.size(); }
};

// All pairs with gap = L0 − R1 − R2 <= gap_tolerance * (R1 + R2) / 2, by an O(N) cell-list search.
BondList find_bonds(const Packing& packing, double gap_tolerance);

// Number of bonds of each sphere.
std::vector<int> coordination(const BondList& bonds, std::size_t sphere_count);

// Which spheres are "skin", the boundary layer that the authors' code treats apart (it takes the
// flag from its mesher; docs/dem.md, "Readings"): `ball`, the ball reaches a box face (its centre
// within (1 + tolerance) R of one); `centre`, the centre lies on a face (within tolerance R);
// `neighbours`, the authors' optional automatic rule: fewer than 5 bonds, or |Σ R û| > R over
// the unit vectors û to the bonded neighbours (an open, one-sided neighbourhood).
enum class SkinRule { ball, centre, neighbours };
std::vector<char> skin_spheres(const Packing& packing, const BondList& bonds, SkinRule rule,
                               double tolerance);

}  // namespace demfem::dem
