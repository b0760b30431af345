// The bond kernel of main before issue 19's vectorised bond pass (bench/dem/chunked_kernel.cc),
// for timing only: kernel_ab times the tool's kernel against it and against the kernel before
// issue 19 (bench/dem/baseline_kernel.h) in alternating rounds.
#pragma once

#include "dem/explicit_solver.h"

namespace demfem::dem {

// The standard law (both extra terms off) or the improved one (both on), no rotations, no
// dashpot, mean symmetrisation, extra terms everywhere: the two laws kernel_ab times.
void chunked_evaluate_bond_forces(const UcsModel& model, DemState& state, double dt,
                                  bool store_bond_forces);

}  // namespace demfem::dem
