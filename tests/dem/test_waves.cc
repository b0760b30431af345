// Waves (Appendix B): the pulse, the continuum's exact bar, the lattice dispersion relation and
// the energy of the undamped scheme, against hand-computed values (docs/waves.md).
#include <gtest/gtest.h>

#include <cmath>

#include "common/struck_bar.h"
#include "dem/area_models.h"
#include "dem/bonds.h"
#include "dem/packing.h"
#include "dem/wave_solver.h"

using namespace demfem;
using namespace demfem::dem;

namespace {
constexpr double pi = 3.14159265358979323846;

// N + 1 equal spheres in a line along z at spacing a, one bond of area A between neighbours:
// sphere 0 is the driven end, sphere N the free end.
UcsModel chain(int N, double a, double A, double E) {
  Packing p;
  p.box.size = {a, a, N * a};
  for (int n = 0; n <= N; ++n) {
    p.position.push_back({0.0, 0.0, n * a});
    p.radius.push_back(0.5 * a);
  }
  const BondList b = find_bonds(p, 1e-6);
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = false;
  o.mass = MassModel::sphere;
  return make_ucs_model(p, b, std::vector<double>(b.size(), A), Material{E, 0.25, 2500}, o);
}

// ω from the zero crossings of a history sampled at spacing dt: π / (mean time between them).
double crossing_frequency(const std::vector<double>& u, double dt) {
  std::vector<double> crossings;
  for (std::size_t n = 1; n < u.size(); ++n)
    if ((u[n - 1] < 0) != (u[n] < 0))
      crossings.push_back(dt * (double(n - 1) + u[n - 1] / (u[n - 1] - u[n])));
  if (crossings.size() < 3) return std::nan("");
  return pi * double(crossings.size() - 1) / (crossings.back() - crossings.front());
}

// A small cartesian bar struck on z = 0.
UcsModel cartesian_bar(bool improved, MassModel mass) {
  const Packing p = cartesian_packing({{0.04, 0.04, 0.4}}, 0.02, 0.02);  // 3 x 3 x 21
  const BondList b = find_bonds(p, 1e-6);
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = improved;
  o.mass = mass;
  return make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, 0.2, 2500}, o);
}

WaveOptions bar_pulse(WaveDirection direction, WaveConstraint constraint) {
  WaveOptions o;
  o.direction = direction;
  o.constraint = constraint;
  o.pulse = {1e-4, 0.05};
  o.end_time = 1.5e-3;
  o.station_z = {0.1, 0.2};
  o.station_width = 0.02;
  return o;
}

// Total (kinetic + elastic) against the driver's work, after the pulse: the largest relative
// change, and the final mismatch.
std::pair<double, double> energy_after_pulse(const WaveResult& r, double duration) {
  std::size_t first = 0;
  while (r.time[first] < duration) ++first;
  const double start = r.kinetic_energy[first] + r.elastic_energy[first];
  double drift = 0;
  for (std::size_t n = first; n < r.time.size(); ++n)
    drift = std::max(drift, std::abs(r.kinetic_energy[n] + r.elastic_energy[n] - start) / start);
  const double work = r.boundary_work.back();
  return {drift, std::abs(r.kinetic_energy.back() + r.elastic_energy.back() - work) / work};
}

}  // namespace

TEST(Pulse, VelocityAndDisplacementByHand) {
  const WavePulse p{2e-4, 0.3};
  EXPECT_DOUBLE_EQ(pulse_velocity(p, 1e-4), 0.3);       // sin²(π/2)
  EXPECT_NEAR(pulse_velocity(p, 0.5e-4), 0.15, 1e-15);  // sin²(π/4) = 1/2
  EXPECT_EQ(pulse_velocity(p, -1e-6), 0.0);
  EXPECT_EQ(pulse_velocity(p, 2e-4), 0.0);
  EXPECT_NEAR(pulse_displacement(p, 2e-4), 0.3 * 2e-4 / 2, 1e-18);  // the area v T / 2
  EXPECT_NEAR(pulse_displacement(p, 1e-4), 0.3 * 1e-4 / 2, 1e-18);  // half of it, by symmetry
  EXPECT_NEAR(pulse_displacement(p, 5e-4), 0.3 * 2e-4 / 2, 1e-18);  // held after the pulse
  // U' = v, by central differences.
  for (double t : {0.3e-4, 0.7e-4, 1.6e-4}) {
    const double h = 1e-9;
    EXPECT_NEAR((pulse_displacement(p, t + h) - pulse_displacement(p, t - h)) / (2 * h),
                pulse_velocity(p, t), 1e-6);
  }
}

TEST(ContinuumSpeeds, ByHand) {
  // E = 1e9, ν = 0.25, ρ = 2500: M = 1.2e9, G = 4e8.
  EXPECT_NEAR(
      continuum_wave_speed(1e9, 0.25, 2500, WaveDirection::axial, WaveConstraint::one_dimensional),
      std::sqrt(1.2e9 / 2500), 1e-9);
  EXPECT_NEAR(continuum_wave_speed(1e9, 0.25, 2500, WaveDirection::transverse,
                                   WaveConstraint::one_dimensional),
              400.0, 1e-9);
  EXPECT_NEAR(
      continuum_wave_speed(1e9, 0.25, 2500, WaveDirection::axial, WaveConstraint::free_sides),
      std::sqrt(4e5), 1e-9);
}

TEST(DAlembert, HeldAndFreeEnds) {
  const WavePulse p{1e-3, 1.0};
  const double c = 1000, L = 2.0;  // L / c = 2 ms: several passes in 15 ms
  for (double t : {0.5e-3, 3e-3, 7.7e-3, 14e-3}) {
    // The driven end follows U(t).
    EXPECT_NEAR(dalembert_bar_displacement(p, c, L, 0.0, t), pulse_displacement(p, t), 1e-15);
    // The free end carries no strain: ∂u/∂z = 0.
    const double h = 1e-6;
    EXPECT_NEAR((dalembert_bar_displacement(p, c, L, L, t) -
                 dalembert_bar_displacement(p, c, L, L - h, t)) /
                    h,
                0.0, 1e-5);
  }
  // Before the front arrives, nothing; the incident wave alone before the first reflection.
  EXPECT_EQ(dalembert_bar_displacement(p, c, L, 1.0, 0.9e-3), 0.0);
  EXPECT_NEAR(dalembert_bar_displacement(p, c, L, 1.0, 1.5e-3), pulse_displacement(p, 0.5e-3),
              1e-15);
  // The free end doubles the displacement once the pulse has passed it (2 U(T) at z = L).
  EXPECT_NEAR(dalembert_bar_displacement(p, c, L, L, 3.5e-3), 2 * pulse_displacement(p, 1e-3),
              1e-15);
  // The velocity is the time derivative of the displacement.
  const double h = 1e-9;
  EXPECT_NEAR((dalembert_bar_displacement(p, c, L, 0.7, 5e-3 + h) -
               dalembert_bar_displacement(p, c, L, 0.7, 5e-3 - h)) /
                  (2 * h),
              dalembert_bar_velocity(p, c, L, 0.7, 5e-3), 1e-5);
}

// A held-free chain's normal modes are u_n = sin(n θ_j), θ_j = (2j − 1) π / (2N + 1): its own
// dispersion relation sampled at k = θ_j / a. Started in one, the free end oscillates at
// ω(θ_j / a) = 2 √(k/m) sin(θ_j / 2), as leapfrog sees it: ω_dt = (2/dt) asin(ω dt / 2).
TEST(WaveSolver, ChainModesFollowTheLatticeDispersionRelation) {
  const int N = 24;
  const double a = 0.01, A = 1e-4, E = 1e9;
  const UcsModel m = chain(N, a, A, E);
  const double k = m.kn[0], mass = m.mass[0];
  ASSERT_NEAR(k, E * A / a, 1e-6 * k);
  ASSERT_NEAR(mass, 2500 * pi * a * a * a / 6, 1e-12 * mass);
  for (int j : {1, 6, 12, 20}) {
    const double theta = (2 * j - 1) * pi / (2 * N + 1);
    WaveOptions o;
    o.pulse = {1.0, 0.0};  // the driven end stays where it is
    o.station_z = {N * a};
    o.station_width = 0.5 * a;  // the free end alone
    o.initial_displacement.resize(m.spheres());
    for (int n = 0; n <= N; ++n) o.initial_displacement[n] = {0.0, 0.0, 1e-9 * std::sin(n * theta)};
    const double omega = chain_dispersion_omega(k, mass, a, theta / a);
    o.end_time = 30 * 2 * pi / omega;
    const WaveResult r = run_wave(m, o);
    ASSERT_TRUE(r.stable);
    const double dt = r.time_step;
    const double leapfrog = 2 / dt * std::asin(0.5 * omega * dt);
    const double measured = crossing_frequency(r.displacement[0], dt);
    EXPECT_NEAR(measured / leapfrog, 1.0, 2e-4) << "mode " << j;
    // The lattice is dispersive: the short modes are slower than the long-wave c k (mode 12:
    // sin(θ/2) / (θ/2) = 0.912), which the test tells apart from leapfrog's own error.
    const double long_wave = a * std::sqrt(k / mass) * theta / a;
    if (j >= 12) {
      EXPECT_LT(measured / long_wave, 0.95) << "mode " << j;
    } else if (j == 1) {
      EXPECT_NEAR(measured / long_wave, 1.0, 1e-3);
    }
  }
}

// With the standard law the bond forces derive from a quadratic energy: once the pulse is over,
// leapfrog keeps ½ m v₋·v₊ + ½ uᵀKu constant up to the geometric non-linearity of the current
// normals (strains of 1e-4 here), and equal to the work the driver did.
TEST(WaveSolver, UndampedStandardLawConservesEnergy) {
  for (WaveConstraint c : {WaveConstraint::one_dimensional, WaveConstraint::free_sides}) {
    const UcsModel m = cartesian_bar(false, MassModel::representative);
    const WaveOptions o = bar_pulse(WaveDirection::axial, c);
    const WaveResult r = run_wave(m, o);
    ASSERT_TRUE(r.stable);
    const auto [drift, mismatch] = energy_after_pulse(r, o.pulse.duration);
    EXPECT_LT(drift, 1e-6) << int(c);
    EXPECT_LT(mismatch, 1e-3) << int(c);
  }
  const UcsModel m = cartesian_bar(false, MassModel::representative);
  const WaveOptions o = bar_pulse(WaveDirection::transverse, WaveConstraint::one_dimensional);
  const WaveResult r = run_wave(m, o);
  const auto [drift, mismatch] = energy_after_pulse(r, o.pulse.duration);
  EXPECT_LT(drift, 1e-6);
  EXPECT_LT(mismatch, 1e-3);
}

// The improved law's Poisson term reads the stress of the previous step: in a dynamic run that
// lag feeds energy in, at a rate that falls with the time step (docs/waves.md).
TEST(WaveSolver, LaggedPoissonTermGainsEnergyAtARateThatFallsWithTheStep) {
  const UcsModel m = cartesian_bar(true, MassModel::representative);
  WaveOptions o = bar_pulse(WaveDirection::axial, WaveConstraint::one_dimensional);
  const double coarse = energy_after_pulse(run_wave(m, o), o.pulse.duration).first;
  o.time_step_factor /= 2;
  const double fine = energy_after_pulse(run_wave(m, o), o.pulse.duration).first;
  EXPECT_GT(coarse, 1e-3);
  EXPECT_LT(fine, 0.75 * coarse);
}

TEST(WaveSolver, RefusesWhatItCannotRun) {
  const UcsModel m = cartesian_bar(false, MassModel::sphere);
  WaveOptions o = bar_pulse(WaveDirection::transverse, WaveConstraint::free_sides);
  EXPECT_THROW(run_wave(m, o), std::invalid_argument);
  o = bar_pulse(WaveDirection::axial, WaveConstraint::one_dimensional);
  o.station_z = {0.5};  // beyond the bar's 0.4 m: no sphere within reach
  EXPECT_THROW(run_wave(m, o), std::invalid_argument);
}
