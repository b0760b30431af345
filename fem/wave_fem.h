// The elastodynamic continuum reference for the wave scenes (issue 18, the paper's Appendix B): a
// deal.II model of a prismatic bar struck on one end by a smooth velocity pulse, integrated in time
// with the explicit central-difference (leapfrog) scheme and a lumped mass, recorded at receiver
// stations along the bar.
//
// Like fem/ucs_fem.h this header includes no deal.II header; everything deal.II lives in
// fem/wave_fem.cc. docs/fem.md ("The elastodynamic bar") describes the method.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "common/struck_bar.h"

namespace demfem::fem {

// The pulse, its direction and the constraint are those every model of the bar shares
// (common/struck_bar.h): demfem::WaveDirection, WaveConstraint, WavePulse, pulse_velocity,
// pulse_displacement.
using demfem::WaveConstraint;
using demfem::WaveDirection;
using demfem::WavePulse;

// The error keys of validate() are given with each field.
struct WaveBarParameters {
  std::array<double, 3> box{0.1, 0.1, 1.0};  // [0,Lx]x[0,Ly]x[0,Lz], m (specimen.size); driven
                                             // end z = 0, far end z = Lz traction-free
  double E = 0;                              // Pa (material.E)
  double nu = 0;                             // - (material.nu)
  double density = 0;                        // kg/m^3 (material.density)
  WaveDirection direction = WaveDirection::axial;               // (load.direction)
  WaveConstraint constraint = WaveConstraint::one_dimensional;  // (load.constraint)
  WavePulse pulse;                                              // (load.duration, ...)
  double end_time = 0;                                          // s (load.end_time)
  std::vector<double> station_z;  // receiver heights in [0, Lz] (load.stations)
  // Target cell edge (fem.cell_size); 0: the pulse length c T / 20 (c = wave_speed()). The box is
  // divided into round(L / h) cells (at least 1) per axis, except that one_dimensional uses one
  // cell across the section: its field is uniform there.
  double cell_size = 0;
  // dt = factor * the stable step of the scheme (fem.time_step_factor, in (0, 0.9]).
  double time_step_factor = 0.5;
  // Seconds between samples (fem.record_interval); 0: every step. The step is shortened so that
  // the samples fall on steps: t_k = k * record_interval up to end_time.
  double record_interval = 0;
  int degree = 1;        // 1 = Q1, 2 = Q2 (fem.degree)
  bool verbose = false;  // a progress line every tenth of the run on rank 0 (stdout)
  // Raised by a SIGINT/SIGTERM handler (null: never): the run ends with demfem::InterruptedError.
  const volatile int* stop = nullptr;
};

struct WaveBarResult {
  std::vector<double> time;  // sample times, s
  // [station][sample]: the pulse component averaged over the bar's cross-section at the station
  // height (the exact integral of the finite-element field over the plane z = z_s, divided by
  // Lx Ly). Displacement in m, velocity in m/s (the mean of the two half-step velocities).
  std::vector<std::vector<double>> displacement, velocity;
  // Per sample, J. kinetic: 1/2 v^n . M v^n (lumped M, v^n as above); elastic: 1/2 u^n . K u^n;
  // boundary_work: the work of the driven face's reaction, accumulated by the trapezoid rule over
  // the displacement increments. kinetic + elastic equals boundary_work to O(dt^2) (the scheme's
  // own energy is not this sum); discrete_energy is the leapfrog's invariant,
  // 1/2 v^{n-1/2} . M v^{n+1/2} + 1/2 u^n . K u^n = kinetic + elastic - dt^2/8 a^n . M a^n,
  // which equals boundary_work exactly (to round-off) in the undamped scheme.
  std::vector<double> kinetic_energy, elastic_energy, boundary_work, discrete_energy;
  long long cells = 0, dofs = 0;
  long steps = 0;
  double time_step = 0;         // s
  double stable_time_step = 0;  // 2 / sqrt(lambda_max(M^-1 K)), lambda_max by power iteration
  double cell_size = 0;         // the target h that was used, m
  std::array<int, 3> cells_per_axis{0, 0, 0};
  double wall_seconds = 0;
  int n_ranks = 1;
};

// Runs the bar. Collective over MPI_COMM_WORLD, which the caller must have initialised (deal.II's
// Utilities::MPI::MPI_InitFinalize, for p4est). Writes output_dir/fem_wave.h5 atomically (rank 0);
// an empty output_dir writes nothing. Throws demfem::InputError (validate()),
// demfem::InterruptedError when `stop` is raised (checked every 64 steps; nothing is written) and
// demfem::SolverError if the lumped mass is not positive (cannot happen with Q1/Q2 on boxes).
WaveBarResult run_wave_bar(const WaveBarParameters& parameters, const std::string& output_dir);

// The analytic wave speed for the direction and constraint, m/s.
double wave_speed(const WaveBarParameters& parameters);

// The 1D solution by d'Alembert with the images of the held end z = 0 and of the free end z = Lz
// (exact for one_dimensional; the long-pulse bar-wave approximation for free_sides), m and m/s.
double analytic_bar_displacement(const WaveBarParameters& parameters, double z, double t);
double analytic_bar_velocity(const WaveBarParameters& parameters, double z, double t);

// The target cell edge h (cell_size, or c T / 20) and the cells per axis of the model: round(L /
// h), at least 1, and 1 across the section for one_dimensional (validates first).
double wave_cell_size(const WaveBarParameters& parameters);
std::array<int, 3> wave_cells_per_axis(const WaveBarParameters& parameters);

// Throws demfem::InputError naming the key (see WaveBarParameters) for bad or inconsistent values.
void validate(const WaveBarParameters& parameters);

}  // namespace demfem::fem
