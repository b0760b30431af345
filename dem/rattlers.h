// Rattlers: spheres of a packing that carry no load once it is bonded (docs/packings.md,
// "Rattlers"). A random dense packing always has some: spheres caged by their neighbours
// without touching them (no bond), and small clusters bonded to each other but to nothing that
// reaches a platen. Neither takes part in the UCS test; both are found here and dropped.
#pragma once

#include <cstddef>
#include <vector>

#include "dem/bonds.h"
#include "dem/packing.h"

namespace demfem::dem {

// Whether sphere s's ball reaches the bottom (side −1) or top (+1) platen plane: its centre
// within (1 + tolerance) R of the plane (the `ball` skin rule, on the platens only).
bool reaches_platen(const Packing& packing, std::size_t s, int side, double tolerance);

struct Rattlers {
  std::vector<std::size_t> spheres;  // indices in the packing as given, ascending
  std::size_t unbonded = 0;          // of them: spheres without a bond
  std::size_t detached = 0;          // of them: in bonded pieces that miss a platen
  std::size_t pieces = 0;            // bonded pieces (a piece of one sphere: an unbonded one)
  std::size_t spanning_pieces = 0;   // pieces that reach both platens (kept)
  std::size_t bottom_pieces = 0, top_pieces = 0;    // pieces that reach that platen (bonded or not)
  std::size_t bottom_spheres = 0, top_spheres = 0;  // spheres whose ball reaches that platen
  // removed spheres' volume over all spheres' volume (whole balls, overlaps counted twice)
  double volume_fraction = 0;
};

// The spheres outside every bonded piece that reaches both platens.
Rattlers find_rattlers(const Packing& packing, const BondList& bonds, double tolerance);

// The packing and its bonds without `rattlers.spheres`: the kept spheres in their order, the
// bonds renumbered (still i < j, in the same order).
void remove_spheres(const Rattlers& rattlers, Packing& packing, BondList& bonds);

}  // namespace demfem::dem
