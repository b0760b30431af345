// What a scene will cost, known before anything is allocated: spheres, bonds, neighbour-grid
// cells, FEM degrees of freedom and the memory of each stage, checked against the memory this
// machine has available (or the scene's limits.memory_gib). Counts are doubles: a scene may ask
// for more than any integer type holds, and that must be refused, not overflowed.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/scene.h"

namespace demfem {

struct CostEstimate {
  double spheres = 0, bonds = 0, grid_cells = 0, fem_dofs = 0;
  // Bytes each stage holds at its peak; the run's peak is the packing plus the largest stage.
  double packing_bytes = 0, dem_bytes = 0, areas_bytes = 0, fem_bytes = 0;
  double peak_bytes = 0;
  std::string sphere_key;  // the scene key that sets the sphere count ("packing.diameter", ...)
  std::string fem_key;     // the one that sets the FEM size ("fem.initial_refinement")
};

// `areas`: whether the run builds the power diagram; `fem`: whether it runs the FEM stage.
CostEstimate estimate_cost(const Scene& scene, bool dem, bool areas, bool fem);

// Bytes available to this process: MemAvailable, lowered by a cgroup limit if there is one.
double available_memory_bytes();

// Throws InputError naming the key that sets the size and the estimate when the estimate
// exceeds limits.memory_gib (if set) or the available memory.
void check_cost(const Scene& scene, const CostEstimate& estimate);

nlohmann::json cost_json(const CostEstimate& estimate);

}  // namespace demfem
