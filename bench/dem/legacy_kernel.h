// The pre-component bond kernel (commit 82a0bad), for timing only (bench/dem/legacy_kernel.cc).
#pragma once

#include "dem/explicit_solver.h"

namespace demfem::dem {

void legacy_evaluate_bond_forces(const UcsModel& model, DemState& state, double dt,
                                 bool store_bond_forces);

}  // namespace demfem::dem
