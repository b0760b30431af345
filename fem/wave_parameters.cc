// The deal.II-free half of fem/wave_fem.h: the analytic speeds and the d'Alembert solution (from
// common/struck_bar.h, which the DEM shares), and validation. In demfem_fem_parameters so that
// apps/ and compare/ can use them in a build without deal.II. Equation numbers (W1..W6) refer to
// docs/fem.md, "The elastodynamic bar".
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "common/errors.h"
#include "fem/wave_fem.h"

namespace demfem::fem {
namespace {

std::string number(double value) {
  std::ostringstream text;
  text.precision(10);
  text << value;
  return text.str();
}

constexpr double max_cells = 4e6;

// Cells per axis as reals, so that a tiny h cannot overflow an integer before validate() sees it.
std::array<double, 3> cell_counts(const WaveBarParameters& p) {
  const double h = wave_cell_size(p);
  std::array<double, 3> n{1, 1, 1};
  for (int d = 0; d < 3; ++d) {
    const bool across = d < 2 && p.constraint == WaveConstraint::one_dimensional;
    if (!across) n[d] = std::max(1.0, std::round(p.box[d] / h));
  }
  return n;
}

}  // namespace

double wave_cell_size(const WaveBarParameters& p) {
  return p.cell_size > 0 ? p.cell_size : wave_speed(p) * p.pulse.duration / 20;
}

std::array<int, 3> wave_cells_per_axis(const WaveBarParameters& p) {
  validate(p);
  const auto n = cell_counts(p);
  return {static_cast<int>(n[0]), static_cast<int>(n[1]), static_cast<int>(n[2])};
}

// (W1) the continuum's speed for the direction and constraint (common/struck_bar.h).
double wave_speed(const WaveBarParameters& p) {
  return continuum_wave_speed(p.E, p.nu, p.density, p.direction, p.constraint);
}

// (W2, W3, W4) d'Alembert with the images of the held and the free end (common/struck_bar.h).
double analytic_bar_displacement(const WaveBarParameters& p, double z, double t) {
  return dalembert_bar_displacement(p.pulse, wave_speed(p), p.box[2], z, t);
}

double analytic_bar_velocity(const WaveBarParameters& p, double z, double t) {
  return dalembert_bar_velocity(p.pulse, wave_speed(p), p.box[2], z, t);
}

void validate(const WaveBarParameters& p) {
  for (int d = 0; d < 3; ++d)
    if (!(p.box[d] > 0) || !std::isfinite(p.box[d]))
      throw InputError("specimen.size",
                       "every box length must be positive and finite, got " + number(p.box[d]));
  if (!(p.E > 0) || !std::isfinite(p.E))
    throw InputError("material.E", "Young's modulus must be positive, got " + number(p.E));
  if (!(p.nu > -1 && p.nu < 0.5))
    throw InputError("material.nu", "Poisson's ratio must lie in (-1, 0.5), got " + number(p.nu));
  if (!(p.density > 0) || !std::isfinite(p.density))
    throw InputError("material.density", "must be positive, got " + number(p.density));
  if (p.constraint == WaveConstraint::free_sides && p.direction != WaveDirection::axial)
    throw InputError("load.constraint",
                     "free_sides (the bar wave) drives the axial direction only; a transverse "
                     "pulse needs one_dimensional");
  if (!(p.pulse.duration > 0) || !std::isfinite(p.pulse.duration))
    throw InputError("load.duration",
                     "the pulse duration must be positive, got " + number(p.pulse.duration));
  if (!(p.pulse.peak_velocity != 0) || !std::isfinite(p.pulse.peak_velocity))
    throw InputError("load.peak_velocity",
                     "must be non-zero and finite, got " + number(p.pulse.peak_velocity));
  if (!(p.end_time > 0) || !std::isfinite(p.end_time))
    throw InputError("load.end_time", "must be positive, got " + number(p.end_time));
  for (const double z : p.station_z)
    if (!(z >= 0 && z <= p.box[2]))
      throw InputError("load.stations",
                       "station z = " + number(z) + " lies outside [0, " + number(p.box[2]) + "]");
  if (!(p.cell_size >= 0) || !std::isfinite(p.cell_size))
    throw InputError("fem.cell_size",
                     "must be positive (or 0: automatic), got " + number(p.cell_size));
  if (!(p.time_step_factor > 0 && p.time_step_factor <= 0.9))
    throw InputError("fem.time_step_factor",
                     "must lie in (0, 0.9] (the stable step is estimated from below by a power "
                     "iteration), got " +
                         number(p.time_step_factor));
  if (!(p.record_interval >= 0 && p.record_interval <= p.end_time))
    throw InputError("fem.record_interval",
                     "must lie in [0, end_time], got " + number(p.record_interval));
  if (p.degree != 1 && p.degree != 2)
    throw InputError("fem.degree", "must be 1 (Q1) or 2 (Q2), got " + std::to_string(p.degree));
  // The mesh must stay a reference-sized model, not a runaway.
  const auto cells = cell_counts(p);
  const double total = cells[0] * cells[1] * cells[2];
  if (!(total <= max_cells))
    throw InputError("fem.cell_size", "h = " + number(wave_cell_size(p)) + " m gives " +
                                          number(total) + " cells (at most " + number(max_cells) +
                                          "): choose a larger cell_size or a longer pulse");
}

}  // namespace demfem::fem
