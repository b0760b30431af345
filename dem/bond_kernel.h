// The force evaluation of the explicit solver, composed from the law's named components
// (dem/law_components.h) once per run: `resolve_bond_kernel` picks the template instance for
// the model's choices, and the solver calls it every step without looking at a choice again.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace demfem::dem {

struct UcsModel;
struct DemState;
struct ModelOptions;
struct BondList;

// The parts of one force evaluation (docs/dem.md, "Parallel forces"), which run_bond_kernel
// schedules over the threads: the bonds' forces, then each sphere's gathered sums.
struct BondKernel {
  // Scratch sized for the evaluation; the displacement gradients (strain source).
  void (*prepare)(const UcsModel&, DemState&) = nullptr;
  // The bonds b in [first, last): their forces.
  void (*bond_range)(const UcsModel&, DemState&, double dt, bool store_bond_forces, long first,
                     long last) = nullptr;
  // The spheres [first, last), once all their bonds are done: net forces, moments, stresses.
  void (*sphere_range)(const UcsModel&, DemState&, long first, long last) = nullptr;
  // The component of each kind, by its scene name (recorded in summary.json).
  std::string normal, tangential, skin_terms, symmetrisation, rotation, dashpot;
  // The SIMD instructions the bond pass runs: "avx2" where the processor has them, they are
  // allowed and the law's lanes vectorise, else "sse2" (any x86-64; "portable" off x86). The
  // same bits either way.
  std::string lanes;
};

// Throws std::invalid_argument for a combination the kernel cannot run. allow_avx2 = false
// keeps the bond pass on SSE2 even where the processor has AVX2 (tests compare the two).
BondKernel resolve_bond_kernel(const ModelOptions& options, bool allow_avx2 = true);

// The order the kernel visits bonds in. With the bonds in BondList's order (i < j, sorted by i)
// each sphere owns the bonds of which it is end i, a contiguous range; a sphere is finished once
// its own bonds are done, since those with a lower end i come earlier. Empty for any other
// order: the kernel then does all bonds, then all spheres.
struct KernelSchedule {
  std::vector<int> own_bond_offset;  // sphere s owns bonds [offset[s], offset[s + 1])
  std::vector<int> lowest_reaching;  // s = 0..N: the lowest end i of a bond whose end j >= s
};

KernelSchedule kernel_schedule(const BondList& bonds, std::size_t spheres);

// One force evaluation with the model's kernel (explicit_solver.h, evaluate_bond_forces).
void run_bond_kernel(const UcsModel& model, DemState& state, double dt, bool store_bond_forces);

}  // namespace demfem::dem
