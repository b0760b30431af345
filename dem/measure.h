// Macro measurements of the UCS test (paper Section 4.2) and field diagnostics.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "dem/explicit_solver.h"
#include "dem/ucs_model.h"

namespace demfem::dem {

// Eq. 25: E_macro = (Σ F_react / (Lx Ly)) / ε_z.
double macro_young_modulus(double reaction_force, double section, double strain);

// Eq. 26 between two sphere centres: ν = −(1 − d_xy,in / d_xy,fin) / (1 − d_z,in / d_z,fin).
// Returns false (ν undefined) when either projection vanishes.
bool poisson_ratio_between(Vec3 initial, Vec3 final, double& nu);

// The q-quantile (0..1) of `values` by linear interpolation between order statistics; the
// vector is reordered. 0 when empty.
double quantile(std::vector<double>& values, double q);

struct UcsMeasurements {
  double strain = 0;                             // ε_z imposed between the platen centre planes
  double reaction_top = 0, reaction_bottom = 0;  // compressive platen forces, N
  double E_macro = 0;                            // Eq. 25 with the mean of both platens
  double nu_diagonal = 0;                        // Eq. 26 on the two most distant centres
  int diagonal_i = -1, diagonal_j = -1;
  double nu_bonds = 0;  // mean of Eq. 26 over inclined bonds
  long inclined_bonds = 0;
  // Robust estimates over the same bonds (Eq. 26 per bond divides by the bond's own axial
  // strain, so nearly horizontal bonds dominate the mean on a random packing): the median, the
  // 10th and 90th percentiles, and a least-squares fit of the lateral and the axial strain to
  // the bonds' elongations, ν = −ε_lat / ε_ax with ε_lat = Σ Δ_xy d_xy / Σ d_xy² and
  // ε_ax = Σ Δ_z d_z / Σ d_z² (Δ the change of a bond's projection, d the projection).
  double nu_bonds_median = 0, nu_bonds_p10 = 0, nu_bonds_p90 = 0, nu_bonds_fit = 0;
  // Side faces' mean lateral displacement: the spheres whose centre lies on the face, or where
  // none does (a packing made inside walls) the outermost ones, whose ball reaches it, over the
  // distance between the two faces' mean centres (docs/dem.md, "Packings inside walls").
  double nu_faces = 0;
  std::array<long, 4> side_face_spheres{};  // x = 0, x = Lx, y = 0, y = Ly
  std::array<const char*, 4> side_face_rule{{"centres", "centres", "centres", "centres"}};
  // Measures that have nothing to be measured on are NaN; here each one's reason.
  std::vector<std::pair<std::string, std::string>> undefined;
  // Interior: least-squares strain of the spheres at least `interior_layers` mean diameters
  // from every face; E_interior is the platen stress over that strain.
  double nu_interior = 0, E_interior = 0;
  double interior_strain_zz = 0;       // compressive strain of the interior fit
  double interior_mean_stress_zz = 0;  // mean Eq. 10 sphere stress of the interior spheres
  long interior_spheres = 0;
  std::vector<double> nu_per_bond;  // 0 where not inclined (see `inclined`)
  std::vector<char> bond_inclined;
  std::vector<double> nu_per_sphere;  // mean of its inclined bonds; 0 if none
};

struct MeasureOptions {
  double strain = 1e-4;
  double bond_inclination_min_deg = 10.0;  // bonds within this angle of horizontal/vertical are
                                           // not "inclined": Eq. 26 is undefined or noisy there
  double interior_layers = 2.0;
  double face_tolerance = 0.05;
};

UcsMeasurements measure_ucs(const UcsModel& model, const DemState& state,
                            const MeasureOptions& options);

}  // namespace demfem::dem
