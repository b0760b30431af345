// Today's bond kernel frozen before issue 19 made it faster (bench/dem/baseline_kernel.cc), for
// timing only: bench_dem times the tool's kernel against it in alternating rounds
// (bench/kernel_compare.py).
#pragma once

#include <vector>

#include "dem/explicit_solver.h"

namespace demfem::dem {

// The kernel's own scratch (the tool's DemState no longer holds it).
struct BaselineScratch {
  struct BondResult {
    Vec3 force, normal;  // force on sphere i, current unit normal
  };
  std::vector<BondResult> bond_result;
  std::vector<double> sphere_bond_branch;  // |l| of the sphere's end, per sphere_bonds entry
  std::vector<Vec3> offset0;  // X0_j − X0_i per bond, streamed as the model then stored it
};

// The standard law (both extra terms off) or the improved one (both on), no rotations, no
// dashpot, mean symmetrisation, extra terms everywhere: the two laws BM_BondKernel times.
void baseline_evaluate_bond_forces(const UcsModel& model, DemState& state, BaselineScratch& scratch,
                                   double dt, bool store_bond_forces);

}  // namespace demfem::dem
