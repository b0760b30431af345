// The force evaluation of the explicit solver, composed from the law's named components
// (dem/law_components.h) once per run: `resolve_bond_kernel` picks the template instance for
// the model's choices, and the solver calls it every step without looking at a choice again.
#pragma once

#include <string>

namespace demfem::dem {

struct UcsModel;
struct DemState;
struct ModelOptions;

// The two passes of one force evaluation (docs/dem.md, "Parallel forces"): over bonds, then
// over spheres.
struct BondKernel {
  void (*bond_pass)(const UcsModel&, DemState&, double dt, bool store_bond_forces) = nullptr;
  void (*sphere_pass)(const UcsModel&, DemState&) = nullptr;
  // The component of each kind, by its scene name (recorded in summary.json).
  std::string normal, tangential, skin_terms, symmetrisation, rotation, dashpot;
};

// Throws std::invalid_argument for a combination the kernel cannot run.
BondKernel resolve_bond_kernel(const ModelOptions& options);

}  // namespace demfem::dem
