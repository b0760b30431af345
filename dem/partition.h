// One rank's part of a specimen for the distributed explicit solver (docs/distributed.md): the
// spheres it owns, cut from a space-filling curve, and the ghost spheres around them, as a
// UcsModel of its own that the unchanged bond kernel steps. Nothing here knows about MPI.
#pragma once

#include <cstdint>
#include <vector>

#include "dem/explicit_solver.h"
#include "dem/ucs_model.h"

namespace demfem::dem {

// The Morton (Z-order) key of each sphere centre in the box, 21 bits an axis.
std::vector<std::uint64_t> morton_keys(const Packing& packing);

// The owning part of every sphere: the spheres in Morton order (ties by index), cut into `parts`
// runs of equal bond-end count (each sphere weighs 1 + its coordination, the work it brings).
std::vector<int> partition_spheres(const UcsModel& model, int parts);

// What a partition costs in communication, per part: the ghost spheres it imports each step (the
// first bond layer: the paper's law; the strain source and donor stresses add a second for some
// spheres) and the other parts it imports them from. Without building the parts.
struct PartitionCost {
  std::vector<long> owned, ghosts, neighbours;
};
PartitionCost partition_cost(const UcsModel& model, const std::vector<int>& owner, int parts);

// A part as a model. Local spheres: the owned ones first (ascending global index), then the
// ghosts (ascending). Local bonds: every bond with an end in the complete set, in global order,
// so that an owned sphere gathers the same bonds in the same order as in the whole model and
// its forces and stress are the same bits. The complete set is the owned spheres, plus the first
// ghost layer when the strain source needs the neighbours' gradients, plus the donor of every
// owned skin sphere (skin_stress = inner_neighbour): each has all its bonds here, so every value
// an owned sphere reads within a step is computed here; the other ghosts' values come from their
// owners after each step.
struct ModelPart {
  UcsModel model;
  int rank = 0;
  std::size_t owned = 0;              // local spheres [0, owned) are owned
  std::vector<int> global_sphere;     // local sphere -> whole model's
  std::vector<int> global_bond;       // local bond -> whole model's
  std::vector<char> owned_bond;       // the bond's end i is owned here (each bond once overall)
  std::vector<int> global_wall_bond;  // local wall bond -> whole model's
  std::size_t complete = 0;           // spheres with every bond local (owned included)
};

ModelPart model_part(const UcsModel& whole, const std::vector<int>& owner, int rank);

// The part's share of a whole-model state (to start or resume a run on it).
DemState part_state(const ModelPart& part, const DemState& whole);

}  // namespace demfem::dem
