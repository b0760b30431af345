// A bonded-DEM specimen ready to solve: packing, bonds, areas, stiffnesses, masses, platens.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dem/bond_kernel.h"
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
// How the platens meet the specimen. `centres` (the paper): the spheres whose centre lies on a
// platen plane are driven, nothing else touches the platens. `cells`: as well, every other
// sphere whose power cell reaches a platen plane is joined to that platen by a wall bond through
// the cell's face on it, and every cell's faces on the box walls close its Eq. 11 volume
// (needs the cells' wall areas: exact areas; docs/dem.md).
enum class PlatenContact { centres, cells };
// Eq. 18's correction A τ − (k_t δ_t)_step: unbounded (the paper), bounded in magnitude by |A τ|,
// or clipped per local component to |A σ'_{k,z'}| (the authors' code).
enum class ShearClip { none, norm, component };
// Eq. 10's Σ l ⊗ F made symmetric by the mean of T and Tᵀ (the paper's reading), or by keeping
// the larger-magnitude of T_ab, T_ba (the authors' code).
enum class Symmetrisation { mean, max_magnitude };
// A skin sphere's lagged stress: its own (Eq. 10), or an inner neighbour's (the authors' code).
enum class SkinStress { own, inner_neighbour };
// Eq. 11's V as it is, or floored at the sphere's own volume (the authors' code).
enum class VolumeFloor { none, sphere };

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
  // false: bonds with a skin sphere get neither extra term, as in the authors' code (method
  // notes §9); true: every bond gets them (the paper is silent).
  bool skin_extra_terms = true;
  ShearClip shear_clip = ShearClip::none;
  Symmetrisation symmetrisation = Symmetrisation::mean;
  SkinStress skin_stress = SkinStress::own;
  SkinRule skin_rule = SkinRule::ball;
  VolumeFloor volume_floor = VolumeFloor::none;
  // Bending and torsion springs, this factor times E I / L0 and G J / L0, on every bond (needs
  // law.rotations; 0: none). The authors' code: 1 in the paper's era, a ROTATIONAL_MOMENT_
  // COEFFICIENT (0 by default, 0.01 in their tests) later (docs/kratos-reading.md §11).
  double rotational_spring_factor = 0.0;
  // γ of a dashpot c = 2 γ √(m k) on every bond, m the pair's reduced mass (0: no dashpot).
  double bond_damping_ratio = 0.0;
  PlatenContact platen_contact = PlatenContact::centres;
  // The explicit kernel's packed bond records, per-end entries and schedule (96 bytes a bond,
  // 0.66 GB at 10^6 spheres): the static solver reads none of them, and builds its model
  // without (run_bond_kernel refuses such a model).
  bool kernel_data = true;
};

// A sphere joined to a platen through its cell's face on the platen plane (platen_contact =
// cells): a bond of that face's area A and length h (centre to plane) whose far end moves with
// the platen. Its normal n points from the centre to the platen; its tangential spring acts only
// with bonded platens, and it has no Eq. 18 term (the platen has no stress of its own).
struct WallBond {
  int sphere = 0;
  std::int8_t side = 0;   // −1 bottom platen (z = 0), +1 top (z = Lz)
  double area = 0;        // m², the cell's face on the platen plane
  double gap = 0;         // h, m: centre to the plane; also the bond's branch |l|
  double kn = 0, kt = 0;  // Eq. 7 and Eq. 16 with L0 = h
};

// Per sphere, its power cell's area on each box plane: x = 0, x = Lx, y = 0, y = Ly, z = 0,
// z = Lz (compare::PowerDiagram::wall_area_by_plane).
using WallAreas = std::vector<std::array<double, 6>>;

// The constants of one bond that its force reads every step, packed in one cache line so that
// the bond pass streams one array instead of seven (the per-bond arrays of UcsModel stay the
// reference; bond_records holds the same values, in bond order).
struct alignas(64) BondRecord {
  int i = 0, j = 0;
  Vec3 offset0;               // X0_j − X0_i
  double initial_length = 0;  // L0
  double area = 0, kn = 0, kt = 0;
};

// One end of a bond in its sphere's list (UcsModel::sphere_bond_ends): the bond, the sign of
// its force on this end (+1 end i, −1 end j: F_j = −F_i) and this end's branch |l|.
struct SphereBondEnd {
  int bond = 0;
  float sign = 1;
  double branch = 0;
};

struct UcsModel {
  Packing packing;
  BondList bonds;
  Material material;
  ModelOptions options;
  // per bond
  std::vector<double> area, kn, kt;        // kt from L0 (small strain)
  std::vector<double> branch_i, branch_j;  // |l| from each centre to the contact point
  // per sphere
  std::vector<double> volume;                         // Eq. 11
  std::vector<std::array<double, 9>> inverse_fabric;  // (Σ A|l| n⊗n)⁻¹ per sphere (fabric)
  std::vector<std::array<double, 9>> inverse_neighbour_fabric;  // (Σ d⊗d)⁻¹ (shear_source strain)
  std::vector<double> mass, inertia;
  std::vector<std::int8_t> platen;  // −1 bottom, +1 top, 0 free
  // How each platen (bottom, top) found its spheres: "centres" (centres on the plane) or
  // "outermost" (no centre on it, platen_contact = centres: the spheres whose ball reaches the
  // plane, acting at their mean centre height; docs/dem.md, "Packings inside walls").
  std::array<const char*, 2> platen_rule{{"centres", "centres"}};
  // The distance between the heights the platens act at, over which the strain is imposed: Lz,
  // or with an outermost platen its spheres' mean centre height.
  double platen_gap = 0;
  std::vector<char> skin;  // the ball reaches a face of the box
  std::vector<int> coordination;
  // Each sphere's bonds, in bond order: entries b (the sphere is end i) or ~b (end j), sphere s
  // owning [sphere_bond_offset[s], sphere_bond_offset[s + 1]). Lets forces be gathered, not
  // scattered (deterministic in parallel).
  std::vector<int> sphere_bond_offset, sphere_bonds;
  std::vector<SphereBondEnd> sphere_bond_ends;  // the same entries, with sign and |l|
  std::vector<BondRecord> bond_records;         // per bond, in bond order
  // Wall bonds (platen_contact = cells), sorted by sphere; sphere s owns
  // [sphere_wall_offset[s], sphere_wall_offset[s + 1]) (all zero without wall bonds).
  std::vector<WallBond> wall_bonds;
  std::vector<int> sphere_wall_offset;
  // skin_stress = inner_neighbour: the sphere whose stress each skin sphere takes (−1: its own).
  std::vector<int> stress_donor;
  std::vector<int> donor_spheres;  // the skin spheres that take a donor's stress, ascending
  // Per bond, only when chosen: dashpot coefficients (N s/m), rotational springs (N m/rad).
  std::vector<double> dashpot_normal, dashpot_tangential;    // N s/m
  std::vector<double> bending_stiffness, torsion_stiffness;  // N m/rad
  std::vector<double> dashpot_bending, dashpot_torsion;      // N m s/rad (springs + dashpot)
  BondKernel kernel;        // the law's components, resolved from `options` (dem/bond_kernel.h)
  KernelSchedule schedule;  // the order the kernel visits the bonds in (dem/bond_kernel.h)

  std::size_t spheres() const { return packing.size(); }
  // X0_j − X0_i of bond b, from the positions where it is read: a stored copy would cost 24
  // bytes a bond (160 MB at 10^6 spheres), and the difference is the same bits either way.
  Vec3 offset0(std::size_t b) const {
    return packing.position[std::size_t(bonds.j[b])] - packing.position[std::size_t(bonds.i[b])];
  }
};

// Builds stiffnesses, Eq. 11 volumes, masses and platen flags; areas are given per bond.
// `wall_areas` (per sphere, or empty) is required by platen_contact = cells and unused otherwise.
UcsModel make_ucs_model(Packing packing, BondList bonds, std::vector<double> areas,
                        const Material& material, const ModelOptions& options,
                        const WallAreas& wall_areas = {});

// From the model's bonds and per-bond arrays: coordination, each sphere's bond list
// (sphere_bond_offset, sphere_bonds, sphere_bond_ends, in bond order), the packed bond records
// and the kernel's schedule. make_ucs_model calls it; so does a rank's part (dem/partition.h).
void index_sphere_bonds(UcsModel& model);

// The wall bond's normal: from the centre to the platen of `side` (−1 bottom, +1 top).
inline Vec3 wall_normal(std::int8_t side) {
  return {0.0, 0.0, double(side)};
}

// Eq. 6 for a wall bond: F_n = k_n δ_n + Poisson term from the sphere's own stress, with
// δ_n = (u_i − u_platen)·n (compression positive). Returns the force on the sphere, plus the
// tangential spring toward the platen's (fixed) position when the platens are bonded.
Vec3 wall_bond_force(const WallBond& wall, const UcsModel& model, Vec3 u, double platen_uz,
                     const SymTensor& stress, double& normal_force);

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

// skin_stress = inner_neighbour: which inner sphere's stress each skin sphere takes (fills
// stress_donor and donor_spheres from `skin`; make_ucs_model calls it).
void choose_stress_donors(UcsModel& model);

// skin_stress = inner_neighbour: once every sphere has its own stress, each skin sphere takes its
// donor's (the donors are inner spheres, so the order does not matter).
inline void take_donor_stresses(const UcsModel& model, std::vector<SymTensor>& stress) {
  for (const int s : model.donor_spheres)
    stress[std::size_t(s)] = stress[std::size_t(model.stress_donor[std::size_t(s)])];
}

}  // namespace demfem::dem
