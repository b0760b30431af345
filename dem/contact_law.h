// The bond's contact law (paper Sections 3.1, 3.2), one small function per equation.
// Conventions (method notes §2, §5): n points from sphere i to sphere j; the normal force F_n is
// compression-positive (δ_n = L0 − L > 0 when compressed); stresses are tension-positive; the
// force "on i" is what bond (i, j) applies to sphere i. Standard DEM = both extra terms off.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "dem/vec3.h"

namespace demfem::dem {

// G = E / (2 (1 + ν))
inline double shear_modulus(double E, double nu) {
  return E / (2.0 * (1.0 + nu));
}

// Eq. 7: k_n = A E / L0
inline double normal_stiffness(double area, double E, double initial_length) {
  return area * E / initial_length;
}

// Eq. 16: k_t = A G / L
inline double tangential_stiffness(double area, double G, double length) {
  return area * G / length;
}

// Eqs. 8-9: σ_x' + σ_y', the normal stresses on the two planes that contain the bond axis.
// Their sum is tr σ − nᵀσn, so no tangential basis is needed.
inline double lateral_stress_sum(const SymTensor& stress, Vec3 n) {
  return stress.trace() - dot(n, stress * n);
}

// Eq. 6, the Poisson term A ν (σ_x' + σ_y'), in the compression-positive normal force:
// with tension-positive σ it enters as F_n = k_n δ_n − A ν (tr σ − nᵀσn).
inline double poisson_force(double area, double nu, const SymTensor& stress, Vec3 n) {
  return -area * nu * lateral_stress_sum(stress, n);
}

// Eq. 6: F_n = k_n δ_n + Poisson term (compression positive).
inline double normal_force(double kn, double normal_indentation, double poisson) {
  return kn * normal_indentation + poisson;
}

// Eq. 19 for the two shear components at once: τ = (I − nnᵀ) σ n, the tangential traction of
// the surroundings on the plane normal to the bond.
inline Vec3 tangential_traction(const SymTensor& stress, Vec3 n) {
  const Vec3 t = stress * n;
  return t - dot(t, n) * n;
}

// Eq. 18: F_t = k_t δ_t + A G (τ/G − δ_t/L)_step. With "step" the previous step this is
// k_t δ_t^n + A τ^(n−1) − (k_t δ_t)^(n−1): the stress of the surroundings replaces the spring
// force accumulated up to the previous step. Returns the force on sphere i.
inline Vec3 shear_force(Vec3 spring_force, double area, Vec3 previous_traction,
                        Vec3 previous_spring_force) {
  return spring_force + area * previous_traction - previous_spring_force;
}

// Eq. 18's correction A τ − (k_t δ_t)_step, bounded in magnitude by |A τ| (the choice of the
// authors' code, Kratos DEM_KDEM, method notes §9; not in the paper). Returns the force on i
// with the bound applied.
inline Vec3 bounded_shear_force(Vec3 spring_force, double area, Vec3 previous_traction,
                                Vec3 previous_spring_force) {
  const Vec3 target = area * previous_traction;
  Vec3 correction = target - previous_spring_force;
  const double limit = norm(target), size = norm(correction);
  if (size > limit) correction = (limit / size) * correction;
  return spring_force + correction;
}

// The contact's local axes e_x', e_y' across the normal n (e_z' = n), built as the authors' code
// builds them (docs/kratos-reading.md): e_x' from the largest of n's first two components, so
// that it is well conditioned, then e_y' = n × e_x'.
inline std::array<Vec3, 2> contact_local_axes(Vec3 n) {
  Vec3 ex;
  if (std::abs(n.x) >= 0.577)
    ex = {-n.y, n.x, 0.0};
  else if (std::abs(n.y) >= 0.577)
    ex = {0.0, -n.z, n.y};
  else
    ex = {n.z, 0.0, -n.x};
  ex = (1.0 / norm(ex)) * ex;
  return {ex, cross(n, ex)};
}

// Eq. 18's correction A τ − (k_t δ_t)_step with each local component clipped to the magnitude
// of the same component of A τ (the authors' code, docs/kratos-reading.md; not in the paper).
// Returns the force on i. Unlike bounded_shear_force the result depends on the local axes.
inline Vec3 component_clipped_shear_force(Vec3 spring_force, double area, Vec3 previous_traction,
                                          Vec3 previous_spring_force, Vec3 n) {
  const Vec3 target = area * previous_traction;
  const Vec3 correction = target - previous_spring_force;
  Vec3 clipped{};
  for (const Vec3& e : contact_local_axes(n)) {
    const double limit = std::abs(dot(target, e));
    clipped += std::clamp(dot(correction, e), -limit, limit) * e;
  }
  return spring_force + clipped;
}

// Eq. 10 (one contact): the contribution l ⊗ F of a contact to Σ l_i ⊗ F_i, symmetrised.
inline SymTensor stress_contribution(Vec3 branch, Vec3 force) {
  return symmetric_outer(branch, force);
}

// Eq. 10's symmetrisation in the authors' code (docs/kratos-reading.md): of each off-diagonal
// pair T_ab, T_ba of T = Σ l ⊗ F, the one larger in magnitude (the mean is the paper's reading).
inline SymTensor max_magnitude_symmetric(const std::array<double, 9>& t) {
  auto larger = [](double a, double b) { return std::abs(a) >= std::abs(b) ? a : b; };
  return {t[0], t[4], t[8], larger(t[5], t[7]), larger(t[2], t[6]), larger(t[1], t[3])};
}

// Eq. 11 (one contact): A |l| / 3, its contribution to the averaging volume V.
inline double volume_contribution(double area, double branch_length) {
  return area * branch_length / 3.0;
}

// Branch length |l|: centre to contact point, R − γ/2 with γ = R1 + R2 − L the overlap, so that
// the two branches add up to L (method notes §9: l = (R + gap/2) n).
inline double branch_length(double radius, double overlap) {
  return radius - 0.5 * overlap;
}

}  // namespace demfem::dem
