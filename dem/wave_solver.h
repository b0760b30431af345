// Waves (Appendix B): the undamped dynamic response of a bonded bar struck on one end by a short
// smooth velocity pulse, recorded at receiver stations along it. The same bond kernel as the
// UCS runs; no damping of the solver's own, so that the mass model alone sets the wave speed.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "common/struck_bar.h"
#include "dem/explicit_solver.h"
#include "dem/ucs_model.h"

namespace demfem::dem {

// ω(k) = 2 √(k_s / m) |sin(k a / 2)|: the dispersion relation of a chain of masses m joined by
// springs k_s at spacing a (the long-wave speed a √(k_s / m)).
double chain_dispersion_omega(double spring, double mass, double spacing, double wavenumber);

struct WaveOptions {
  WaveDirection direction = WaveDirection::axial;
  WaveConstraint constraint = WaveConstraint::one_dimensional;
  WavePulse pulse;
  double end_time = 0;                 // s
  std::vector<double> station_z;       // receiver heights, m
  double station_width = 0;            // hat half-width of a station's average, m (> 0)
  double time_step_factor = 0.3;       // dt = factor · 2 / ω_max (dem::critical_time_step)
  double record_interval = 0;          // s between samples, rounded down to steps (0: every step)
  double blowup_factor = 100.0;        // |u| > factor · U(T) means the run exploded
  const volatile int* stop = nullptr;  // raised by a signal: the run ends as interrupted
  // Per sphere, the displacement at t = 0 (empty: at rest): a mode shape, for the lattice
  // dispersion test. The driven end keeps U(t) whatever is given for it.
  std::vector<Vec3> initial_displacement;
};

struct WaveResult {
  std::vector<double> time;  // per sample
  // [station][sample]: the pulse's component of the stations' hat-weighted mean displacement and
  // velocity (velocity at the sample's time: the mean of the two half steps around it).
  std::vector<std::vector<double>> displacement, velocity;
  std::vector<int> station_spheres;  // spheres with a non-zero weight, per station
  // Per sample: kinetic ½ m v₋·v₊ (the half steps around it: with a symmetric stiffness, the sum
  // with the elastic part is exactly conserved by the leapfrog scheme), elastic −½ Σ F·u
  // (= ½ uᵀ K u of the linearised law), and the work the driver has done on the driven end.
  std::vector<double> kinetic_energy, elastic_energy, boundary_work;
  long steps = 0;
  long driven_spheres = 0;
  double time_step = 0, critical_time_step = 0;
  bool stable = true, interrupted = false;
  long unstable_step = -1;
  std::string instability;
  double wall_seconds = 0, bond_steps_per_second = 0;
  DemState state;  // at the end
};

// Called every few hundred steps with the step and the total (for a terminal progress line).
using WaveProgress = std::function<void(long step, long total)>;

// The spheres the pulse drives: those the model puts on the bottom platen (z = 0).
// Runs the struck bar: the driven end follows U(t) in the pulse's component (held at 0 in the
// others with one_dimensional; free in them with free_sides); the far end is free.
WaveResult run_wave(const UcsModel& model, const WaveOptions& options,
                    const WaveProgress& progress = {});

}  // namespace demfem::dem
