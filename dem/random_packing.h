// Random polydisperse sphere packings in the specimen box (issue 3), and the statistics that
// say what a packing achieved. Algorithm, parameters and the paper-specimen reading:
// docs/packings.md.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "dem/bonds.h"
#include "dem/packing.h"

namespace demfem::dem {

enum class SizeDistribution { uniform, lognormal, discrete };

struct RandomPackingParameters {
  Box box{{0.1, 0.1, 0.1}};     // metres; sphere centres end up in [0,Lx]x[0,Ly]x[0,Lz]
  double mean_diameter = 0.01;  // number-weighted mean diameter, metres (ignored for discrete)
  SizeDistribution distribution = SizeDistribution::uniform;
  // uniform: half-width of the diameter range relative to the mean (d in m(1±spread));
  // lognormal: standard deviation of ln d. The drawn diameters are rescaled so that their
  // sample mean is exactly mean_diameter.
  double spread = 0.2;
  std::vector<std::pair<double, double>> discrete;  // (diameter m, number fraction)
  // Porosity by sphere volume clipped to the box (PackingStatistics::porosity_sphere_volume)
  // that sets the sphere count; below the jamming porosity the spheres are forced to overlap.
  double target_porosity = 0.36;
  std::size_t sphere_count = 0;  // > 0: use exactly this many spheres, ignore target_porosity
  std::uint64_t seed = 1;
  // Not used by the generator: the tolerance the consumer should pass to find_bonds with this
  // packing (paper_random_specimen sets the one that gives its coordination).
  double bond_gap_tolerance = 0.0;
  int max_iterations = 20000;     // relaxation iterations (growth included)
  int growth_iterations = 600;    // iterations over which the radii grow to their final size
  double initial_scale = 0.6;     // radii start at this fraction of their final size
  double force_tolerance = 1e-6;  // stop when every sphere's net overlap force < this * mean d
  // Rattlers (docs/packings.md, "Rattlers"): a sphere caged by its neighbours without a gap
  // within bond_gap_tolerance of any of them is moved, once the packing is relaxed, along the
  // line to its nearest neighbour until it touches the first sphere in its way. A rattler
  // carries no force, so the packing's state is unchanged; a packing without one is unchanged.
  bool settle_rattlers = false;
};

// What the generator did; optional output of random_packing.
struct RandomPackingReport {
  int iterations = 0;
  bool converged = false;   // force_tolerance reached before max_iterations
  double max_residual = 0;  // final max net overlap force / mean diameter
  int neighbour_list_builds = 0;
  double seconds = 0;        // wall time of the generation
  int settled_rattlers = 0;  // spheres moved into contact (settle_rattlers)
};

// Dense random packing by growth + overlap relaxation (see docs/packings.md). Deterministic for
// a given parameter set: the result does not depend on the thread count or on the run.
Packing random_packing(const RandomPackingParameters& parameters,
                       RandomPackingReport* report = nullptr);

// The closest honest reading of the paper's random specimen (docs/packings.md): 0.5 m cube,
// 11,511 spheres of number-mean diameter 2 cm, log-normal sizes, porosity 0.25 by clipped
// sphere volume, and the gap tolerance that gives average coordination ≈ 11.
RandomPackingParameters paper_random_specimen();

// The diameters the generator draws for `parameters` (count from sphere_count or from
// target_porosity), in draw order. Exposed for tests and for sizing studies.
std::vector<double> draw_diameters(const RandomPackingParameters& parameters);

struct PackingStatistics {
  std::size_t count = 0;
  std::size_t bond_count = 0;
  // 1 − Σ vol(sphere ∩ box) / vol(box): each sphere's volume clipped to the box (a sphere
  // centred on a face counts half), overlaps between spheres counted twice (as the DEM mass).
  double porosity_sphere_volume = 0;
  // 1 − Σ (4/3)πR³ / vol(box): unclipped, overlaps counted twice (the naive generator figure).
  double porosity_full_spheres = 0;
  // porosity_sphere_volume with each bonded overlap's lens volume counted once (lenses
  // unclipped; triple overlaps ignored): the porosity of the union of the spheres.
  double porosity_overlap_corrected = 0;
  double mean_diameter = 0;    // number-weighted
  double volume_diameter = 0;  // (mean d³)^(1/3)
  double min_diameter = 0, max_diameter = 0;

  double coordination_mean = 0;
  double coordination_interior_mean = 0;            // spheres whose ball does not reach a face
  std::vector<std::size_t> coordination_histogram;  // [k] = number of spheres with k bonds

  // Bond overlap γ = R1 + R2 − L0 relative to the pair's mean radius (R1 + R2)/2.
  double overlap_mean = 0;                // signed mean over all bonds
  double overlap_mean_positive = 0;       // mean over the overlapping bonds only
  double overlap_max = 0;                 // largest γ / ((R1+R2)/2)
  double overlap_max_smaller_radius = 0;  // largest γ / min(R1, R2)
  double gap_max = 0;                     // largest −γ / ((R1+R2)/2) among bonds (0 if none)
  double overlapping_bond_fraction = 0;   // bonds with γ > 1e-6 (R1+R2)/2
  double touching_bond_fraction = 0;      // bonds with |γ| <= 1e-6 (R1+R2)/2

  // Eigenvalues (ascending) of the bond-orientation tensor (1/Nb) Σ n⊗n; isotropic = 1/3 each.
  std::array<double, 3> fabric_eigenvalues{};
  std::array<double, 3> fabric_interior_eigenvalues{};  // bonds between interior spheres

  double face_centre_fraction = 0;  // spheres whose centre lies on a face (within 1e-6 R)
  double face_cut_fraction = 0;     // spheres whose ball crosses a face

  // Centre number density in slabs of wall_profile_bin at distance [k·bin, (k+1)·bin) from the
  // nearest face, divided by the density beyond 3 mean diameters. Bin 0 holds the face layer.
  double wall_profile_bin = 0;
  std::vector<double> wall_profile;
  // Out to 6 mean diameters (or half the smallest side).
  // max |profile − 1| over the bins from 2 mean diameters on: wall-induced layering that
  // reaches further than two layers (0 for a perfectly uniform bulk). Compare it with
  // wall_ordering_noise, the largest relative Poisson noise 1/√(expected count) of those bins.
  double wall_ordering = 0;
  double wall_ordering_noise = 0;
};

PackingStatistics packing_statistics(const Packing& packing, const BondList& bonds);

// Volume of the ball (centre c, radius r) inside the box [0,L]: exact when it crosses at most
// one face, by quadrature otherwise. Exposed for tests.
double ball_volume_in_box(const Vec3& c, double r, const Box& box);

}  // namespace demfem::dem
