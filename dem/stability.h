// The stability of the explicit scheme around a state: the leading eigenvalues (multipliers) of
// its linearised one-step operator, by Arnoldi (dem/arnoldi.h). A multiplier μ with |μ| > 1 is a
// mode that grows by |μ| per step whatever the time step's safety margin: what the lagged law's
// feedback adds to the damped dynamics (docs/dem.md, "Stability").
#pragma once

#include <complex>
#include <vector>

#include "dem/explicit_solver.h"

namespace demfem::dem {

struct StepSpectrumOptions {
  // Arnoldi runs on the k-step operator J^k, whose dominant eigenvalues μ^k stand apart from the
  // damped bulk by |μ_1 / μ_2|^k; each multiplier is then recovered from J itself (its Rayleigh
  // quotient on the Ritz vector), so its frequency is not aliased.
  int steps_per_application = 200;
  int wanted = 4;
  int krylov = 24;
  int max_restarts = 6;
  double tolerance = 1e-4;
};

struct StepSpectrum {
  std::vector<std::complex<double>> multipliers;  // per step, by decreasing modulus
  std::vector<double> residuals;                  // of the k-step Ritz pairs
  bool converged = false;
  int steps = 0;  // explicit steps taken in all (operator applications × k)
  double time_step = 0;
  // ln |μ_1| per step (> 0: the leading mode grows) and per second.
  double growth_per_step() const;
  double growth_rate() const { return growth_per_step() / time_step; }
};

// The linearised one-step operator of `model` under `options`, about `reference` with the
// platens held (the hold phase), applied by finite differences in units of the imposed strain.
// The platens' prescribed displacements and the rigid-body motions the frictionless platens
// leave free (x, y translation, rotation about z) are removed from every vector, so that their
// multipliers of exactly 1 do not hide the modes that decide stability.
StepSpectrum explicit_step_spectrum(const UcsModel& model, const ExplicitOptions& options,
                                    const DemState& reference, const StepSpectrumOptions& spectrum);

// The growth rate per step that the run's own history shows: the slope of ln max |u| over the
// checks from the last time the displacement was below `floor_factor` × its final value (a
// least-squares line); NaN (not measurable) when there are fewer than three such checks, as
// for a run that explodes within a few check intervals.
double measured_growth_per_step(const std::vector<ExplicitResult::Check>& history,
                                double floor_factor = 1e-3);

}  // namespace demfem::dem
