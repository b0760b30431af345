// Numeric range of a scene: the forces, stresses, stiffnesses, masses and time step a run
// computes with follow from E, the density, the sphere size and the strain. When one of them
// (or its square, which norms and energies take) would leave the range of normal doubles, the
// run would underflow to zero or overflow to infinity and then look like an instability of the
// method. Such a scene is refused up front, the failure named for what it is.
#pragma once

#include "common/scene.h"

namespace demfem {

// Each characteristic magnitude must lie in [1e-150, 1e150] (its square then stays a normal
// double). Throws InputError naming the most extreme of the keys it follows from.
void check_numeric_range(const Scene& scene);

}  // namespace demfem
