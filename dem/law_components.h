// The bond law's parts as named, swappable components, the way LAMMPS composes a granular pair
// style from normal, tangential, damping and rolling sub-models: one small class per choice, with
// the name a scene uses for it. The kernel (dem/bond_kernel.cc) is a template over one component
// of each kind, instantiated for every combination and chosen once per run, so that the loop
// over bonds reads as the paper and carries no branch for a choice that is not made.
//
// Each component reads only what it needs from a BondState (the bond's geometry, springs and the
// lagged stress of its surroundings) and returns its part of the force on sphere i. The
// equations themselves live in dem/contact_law.h; this file only chooses between them.
#pragma once

#include <array>

#include "dem/contact_law.h"
#include "dem/vec3.h"

namespace demfem::dem {

// What the normal and tangential components of one bond may read in the bond pass.
struct BondState {
  Vec3 n;              // current unit normal, from i to j
  double indentation;  // δ_n = L0 − L (compression positive)
  double area, kn, kt, nu, G;
  SymTensor stress;     // the bond's lagged stress: the mean of its two spheres' tensors
  Vec3 shear;           // δ_t after this step's increment, in the current tangent plane
  Vec3 previous_shear;  // δ_t of the previous step (not yet projected)
  const std::array<double, 9>* gradient_i = nullptr;  // displacement gradients (strain source)
  const std::array<double, 9>* gradient_j = nullptr;
};

// ---- Normal part (Eqs. 6, 7) ----------------------------------------------------------------

// Standard DEM: F_n = k_n δ_n.
struct SpringNormal {
  static constexpr const char* name = "spring";
  static double force(const BondState& b) { return b.kn * b.indentation; }
};

// Eq. 6: F_n = k_n δ_n + A ν (σ_x' + σ_y'), the Poisson term from the lagged stress.
struct PoissonNormal {
  static constexpr const char* name = "poisson";
  static double force(const BondState& b) {
    return normal_force(b.kn, b.indentation, poisson_force(b.area, b.nu, b.stress, b.n));
  }
};

// ---- Tangential part (Eqs. 15-18) -----------------------------------------------------------

// The spring force k_t δ_t^(n−1) of the previous step, in the current tangent plane (recomputed
// from δ_t, the product it was bit for bit, instead of being stored).
inline Vec3 previous_spring_force(const BondState& b) {
  Vec3 previous = b.kt * b.previous_shear;
  previous -= dot(previous, b.n) * b.n;
  return previous;
}

// Standard DEM: F_t = k_t δ_t.
struct SpringTangential {
  static constexpr const char* name = "spring";
  static constexpr bool needs_gradients = false;
  static Vec3 force(const BondState& b) { return b.kt * b.shear; }
};

// Eq. 18 with the paper's source: ∂u_z'/∂x' = τ/G − δ/L from the lagged stress (Eq. 17).
struct StressShear {
  static constexpr const char* name = "stress";
  static constexpr bool needs_gradients = false;
  static Vec3 force(const BondState& b) {
    return shear_force(b.kt * b.shear, b.area, tangential_traction(b.stress, b.n),
                       previous_spring_force(b));
  }
};

// Eq. 18 with its correction bounded in magnitude by |A τ| (not in the paper).
struct NormBoundedStressShear {
  static constexpr const char* name = "stress_norm_bound";
  static constexpr bool needs_gradients = false;
  static Vec3 force(const BondState& b) {
    return bounded_shear_force(b.kt * b.shear, b.area, tangential_traction(b.stress, b.n),
                               previous_spring_force(b));
  }
};

// Eq. 18 with each local component of its correction clipped to |A σ'_{k,z'}| (the authors'
// code, docs/kratos-reading.md): the clip depends on the local axes, which come from
// contact_local_axes (the authors' construction).
struct ComponentClippedStressShear {
  static constexpr const char* name = "stress_component_clip";
  static constexpr bool needs_gradients = false;
  static Vec3 force(const BondState& b) {
    return component_clipped_shear_force(b.kt * b.shear, b.area, tangential_traction(b.stress, b.n),
                                         previous_spring_force(b), b.n);
  }
};

// Eq. 17's ∂u_z'/∂x' read from the least-squares displacement gradient of the surroundings
// instead of from the lagged stress (no stress feedback).
struct StrainShear {
  static constexpr const char* name = "strain";
  static constexpr bool needs_gradients = true;
  static Vec3 force(const BondState& b);  // dem/bond_kernel.cc (needs the model's gradient)
};

// ---- Where the extra terms apply --------------------------------------------------------------

// Every bond gets both extra terms (the paper is silent about the skin).
struct ExtraTermsEverywhere {
  static constexpr const char* name = "keep";
  static bool applies(char /*skin_i*/, char /*skin_j*/) { return true; }
};

// A bond touching a skin sphere gets neither extra term (the authors' newer code).
struct ExtraTermsOffSkin {
  static constexpr const char* name = "skip";
  static bool applies(char skin_i, char skin_j) { return !(skin_i || skin_j); }
};

// ---- Symmetrisation of Eq. 10's Σ l ⊗ F ------------------------------------------------------

// sym(T) = (T + Tᵀ) / 2, accumulated directly as the symmetric part of each l ⊗ F.
struct MeanSymmetrisation {
  static constexpr const char* name = "mean";
  using Sum = SymTensor;
  static void add(Sum& sum, double branch, Vec3 n, Vec3 force) {
    sum += branch * stress_contribution(n, force);
  }
  static SymTensor symmetric(const Sum& sum) { return sum; }
};

// Each off-diagonal pair keeps the one of T_ab, T_ba larger in magnitude (the authors' code).
struct MaxMagnitudeSymmetrisation {
  static constexpr const char* name = "max_magnitude";
  using Sum = std::array<double, 9>;  // row-major T_ab = Σ l_a F_b
  static void add(Sum& sum, double branch, Vec3 n, Vec3 force) {
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) sum[3 * a + c] += branch * n[a] * force[c];
  }
  static SymTensor symmetric(const Sum& t) { return max_magnitude_symmetric(t); }
};

}  // namespace demfem::dem
