// A bonded-DEM specimen ready to solve: packing, bonds, areas, stiffnesses, masses, platens.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dem/bonds.h"
#include "dem/packing.h"

namespace demfem::dem {

struct Material {
  double E = 1e9;         // Pa
  double nu = 0.2;        // -
  double density = 2500;  // kg/m³
};

struct LawOptions {
  bool poisson_term = true;  // Eq. 6 extra term
  bool shear_term = true;    // Eq. 18 extra term
  bool rotations = false;    // rotational DOFs (contact-point velocity includes ω × l)
};

enum class MassModel { sphere, representative };  // own volume, or ρ V of Eq. 11 (Appendix B)
enum class Platens { frictionless, bonded };

struct ModelOptions {
  LawOptions law;
  MassModel mass = MassModel::sphere;
  double mass_scaling = 1.0;  // uniform factor on every mass (reported)
  Platens platens = Platens::frictionless;
  double face_tolerance = 0.05;  // centre within tol * R of z = 0 / Lz: a platen sphere
  // β in (0, 1]: the lagged sphere stress is relaxed, σ ← β σ_new + (1 − β) σ_old. 1 = literal.
  double stress_relaxation = 1.0;
  // volume: Eq. 10 with V of Eq. 11 (the paper). fabric: (Σ A|l| n⊗n)⁻¹ Σ l⊗F, which recovers
  // the stress s exactly whenever every bond carries A s n, whatever the cell's shape.
  enum class StressEstimate { volume, fabric } stress_estimate = StressEstimate::volume;
  // Where Eq. 17's ∂u_z'/∂x' comes from: `stress`, the paper's τ/G − δ/L from the lagged stress
  // of the surroundings (gain ≈ 1 feedback, method notes §6); or `strain`, the same derivative
  // read from the least-squares displacement gradient of the surroundings (no stress feedback).
  enum class ShearSource { stress, strain } shear_source = ShearSource::stress;
  // false: bonds with a skin sphere (ball reaching a face) get neither extra term, as in the
  // authors' code (method notes §9); true: every bond gets them (the paper is silent).
  bool skin_extra_terms = true;
  // Bound Eq. 18's correction by |A τ| (bounded_shear_force, the authors' code).
  bool bound_shear_term = false;
};

struct UcsModel {
  Packing packing;
  BondList bonds;
  Material material;
  ModelOptions options;
  // per bond
  std::vector<double> area, kn, kt;        // kt from L0 (small strain)
  std::vector<double> branch_i, branch_j;  // |l| from each centre to the contact point
  std::vector<Vec3> offset0;               // X0_j − X0_i
  // per sphere
  std::vector<double> volume;                         // Eq. 11
  std::vector<std::array<double, 9>> inverse_fabric;  // (Σ A|l| n⊗n)⁻¹ per sphere (fabric)
  std::vector<std::array<double, 9>> inverse_neighbour_fabric;  // (Σ d⊗d)⁻¹ (shear_source strain)
  std::vector<double> mass, inertia;
  std::vector<std::int8_t> platen;  // −1 bottom, +1 top, 0 free
  std::vector<char> skin;           // the ball reaches a face of the box
  std::vector<int> coordination;
  // Each sphere's bonds, in bond order: entries b (the sphere is end i) or ~b (end j), sphere s
  // owning [sphere_bond_offset[s], sphere_bond_offset[s + 1]). Lets forces be gathered, not
  // scattered (deterministic in parallel).
  std::vector<int> sphere_bond_offset, sphere_bonds;
  std::vector<double> sphere_bond_branch;  // |l| of the sphere's end, per entry

  std::size_t spheres() const { return packing.size(); }
};

// Builds stiffnesses, Eq. 11 volumes, masses and platen flags; areas are given per bond.
UcsModel make_ucs_model(Packing packing, BondList bonds, std::vector<double> areas,
                        const Material& material, const ModelOptions& options);

// The displacement gradient H_ab = ∂u_a/∂x_b around each sphere: least squares over its bonded
// neighbours, H = (Σ Δu ⊗ d)(Σ d ⊗ d)⁻¹ with d = X_j − X_i (exact for a uniform field). Row-major.
void displacement_gradients(const UcsModel& model, const std::vector<Vec3>& u,
                            std::vector<std::array<double, 9>>& gradient);

// Eq. 17 with ∂u_z'/∂x' from the gradient H̄ of the surroundings: the shear-term correction
// A G (H̄ᵀ n)_t on sphere i (shear_source = strain).
Vec3 strain_shear_correction(const std::array<double, 9>& gradient_i,
                             const std::array<double, 9>& gradient_j, Vec3 n, double area,
                             double G);

// Eq. 10: the sphere's stress from Σ l ⊗ F of its bonds, over V of Eq. 11 (or through the
// inverse fabric with `stress_estimate = fabric`).
SymTensor sphere_stress(const UcsModel& model, std::size_t sphere,
                        const SymTensor& branch_force_sum);

}  // namespace demfem::dem
