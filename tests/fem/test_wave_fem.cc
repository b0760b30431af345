// The elastodynamic bar (fem/wave_fem.h) against what is known exactly: the d'Alembert solution of
// the 1D bar (one_dimensional is that problem, discretised), second-order convergence, the
// discrete energy balance of the undamped leapfrog, the energy a velocity pulse puts into a bar,
// the stable step of the 1D lumped chain, the bar wave of free_sides, the error paths. Every test
// is collective and also runs on two ranks (ctest fem_tests_two_ranks).
#include <gtest/gtest.h>
#include <mpi.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "common/errors.h"
#include "common/h5file.h"
#include "fem/wave_fem.h"

namespace {

using demfem::fem::WaveBarParameters;
using demfem::fem::WaveBarResult;
using demfem::fem::WaveConstraint;
using demfem::fem::WaveDirection;

constexpr double pi = 3.14159265358979323846;

// A steel-like bar of the size, 0.1 x 0.1 x 1 m, with a pulse 0.2 m long (so 20 cells a
// pulse length by default) and stations at the driven end's neighbourhood, mid-length, near and
// at the free end. The window, 1.9 L / c, lets the reflection from the free end come back past
// every station but the first (the image terms of analytic_bar_displacement).
WaveBarParameters bar(WaveDirection direction, WaveConstraint constraint, double pulse_length) {
  WaveBarParameters p;
  p.box = {0.1, 0.1, 1.0};
  p.E = 2.1e11;
  p.nu = 0.3;
  p.density = 7850;
  p.direction = direction;
  p.constraint = constraint;
  const double c = demfem::fem::wave_speed(p);
  p.pulse.duration = pulse_length / c;
  p.pulse.peak_velocity = 0.5;
  p.end_time = 1.9 * p.box[2] / c;
  p.station_z = {0.1, 0.5, 0.8, 1.0};
  p.record_interval = p.end_time / 400;  // the same sample times on every mesh
  return p;
}

struct Errors {
  double displacement, velocity;  // relative L2 over all stations and samples
};

Errors relative_l2(const WaveBarParameters& p, const WaveBarResult& r, double t_max = 1e300) {
  double du = 0, nu = 0, dv = 0, nv = 0;
  for (std::size_t s = 0; s < p.station_z.size(); ++s)
    for (std::size_t k = 0; k < r.time.size(); ++k) {
      if (r.time[k] > t_max) break;
      const double u = demfem::fem::analytic_bar_displacement(p, p.station_z[s], r.time[k]);
      const double v = demfem::fem::analytic_bar_velocity(p, p.station_z[s], r.time[k]);
      du += std::pow(r.displacement[s][k] - u, 2);
      nu += u * u;
      dv += std::pow(r.velocity[s][k] - v, 2);
      nv += v * v;
    }
  return {std::sqrt(du / nu), std::sqrt(dv / nv)};
}

void expect_well_formed(const WaveBarParameters& p, const WaveBarResult& r) {
  ASSERT_EQ(r.displacement.size(), p.station_z.size());
  ASSERT_EQ(r.velocity.size(), p.station_z.size());
  ASSERT_EQ(r.time.size(), 401u);
  EXPECT_NEAR(r.time.back(), p.end_time, 1e-12 * p.end_time);
  for (std::size_t s = 0; s < p.station_z.size(); ++s) {
    ASSERT_EQ(r.displacement[s].size(), r.time.size());
    ASSERT_EQ(r.velocity[s].size(), r.time.size());
  }
  EXPECT_LE(r.time_step, p.time_step_factor * r.stable_time_step * (1 + 1e-12));
  EXPECT_EQ(r.steps, std::lround(p.end_time / r.time_step));
}

// Halving h (and with it dt, at the same fraction of the stable step) must cut the error by about
// 4; the test asks for 3. Measured (Q1, factor 0.5, 20 -> 40 cells a pulse length, 1 and 2 ranks
// alike): displacement 4.60e-3 -> 1.16e-3 (x3.97), velocity 6.9e-2 -> 1.9e-2 (x3.54), the same for
// both directions (the scheme sees only c; the window scales with L / c). The error is the
// lattice's dispersion accumulated over 9.5 pulse lengths of travel. The tolerances on the coarse
// mesh are 1.3x the measured errors.
void check_one_dimensional(WaveDirection direction) {
  auto p = bar(direction, WaveConstraint::one_dimensional, 0.2);
  const auto coarse = demfem::fem::run_wave_bar(p, "");
  expect_well_formed(p, coarse);
  EXPECT_EQ(coarse.cells_per_axis, (std::array<int, 3>{1, 1, 100}));
  const Errors e_coarse = relative_l2(p, coarse);
  EXPECT_LT(e_coarse.displacement, 6e-3);
  EXPECT_LT(e_coarse.velocity, 9e-2);

  p.cell_size = 0.5 * coarse.cell_size;
  const auto fine = demfem::fem::run_wave_bar(p, "");
  expect_well_formed(p, fine);
  EXPECT_EQ(fine.cells_per_axis, (std::array<int, 3>{1, 1, 200}));
  EXPECT_NEAR(fine.time_step / coarse.time_step, 0.5, 0.02);
  const Errors e_fine = relative_l2(p, fine);
  EXPECT_GT(e_coarse.displacement / e_fine.displacement, 3)
      << e_coarse.displacement << " -> " << e_fine.displacement;
  EXPECT_GT(e_coarse.velocity / e_fine.velocity, 3)
      << e_coarse.velocity << " -> " << e_fine.velocity;

  // The reflection alone: the station at 0.5 m after the reflected front has arrived, where the
  // field is the direct wave's plateau plus the image from z = L.
  const double c = demfem::fem::wave_speed(p);
  const double back = 1.5 * p.box[2] / c;  // reflected front at z = 0.5
  double peak = 0, at = 0;
  for (std::size_t k = 0; k < fine.time.size(); ++k)
    if (fine.time[k] > back && std::abs(fine.velocity[1][k]) > peak) {
      peak = std::abs(fine.velocity[1][k]);
      at = fine.time[k];
    }
  // The free end reflects the velocity with its sign: the reflected pulse peaks at v_peak, T / 2
  // after the front (measured: 1.0003 v_peak, 0.2 samples late).
  EXPECT_NEAR(peak / p.pulse.peak_velocity, 1.0, 0.02);
  EXPECT_NEAR(at, back + 0.5 * p.pulse.duration, 2 * p.record_interval);
}

TEST(WaveBar, OneDimensionalAxialMatchesDAlembert) {
  check_one_dimensional(WaveDirection::axial);
}

TEST(WaveBar, OneDimensionalTransverseMatchesDAlembert) {
  check_one_dimensional(WaveDirection::transverse);
}

// The 1D lumped chain's top eigenvalue is 4 c^2 / h^2 (to (pi / 4N)^2), and with one cell across
// a section wider than h the cross-section modes are softer: dt_crit = h / c_P (measured
// 1.00076 h / c_P: the chain's top eigenvalue is just below 4 c^2 / h^2 and the power iteration
// approaches it from below).
TEST(WaveBar, StableStepOfTheOneDimensionalChainIsHOverC) {
  auto p = bar(WaveDirection::axial, WaveConstraint::one_dimensional, 0.2);
  p.end_time = 10 * p.pulse.duration;
  const auto r = demfem::fem::run_wave_bar(p, "");
  const double h = p.box[2] / r.cells_per_axis[2];
  EXPECT_NEAR(r.stable_time_step * demfem::fem::wave_speed(p) / h, 1.0, 1e-2);
}

// The leapfrog's invariant E^n = 1/2 v^{n-1/2} . M v^{n+1/2} + 1/2 u^n . K u^n of the undamped
// scheme equals the boundary work to round-off (measured 4e-14 relative; tolerance 1e-10); the
// work stops growing when the pulse ends; kinetic + elastic (1/2 v.Mv + 1/2 u.Ku at the samples)
// stays within O(dt^2) of it (measured 0.04 %, tolerance 0.2 %); and the work is the energy a
// velocity pulse puts into a semi-infinite bar, rho c A integral of v^2 = rho c A v_peak^2 3 T / 8
// (measured 0.45 % low on 20 cells a pulse length, the lattice's impedance; tolerance 1 %): the
// reflection returns to z = 0 only after 2 L / c > T.
TEST(WaveBar, EnergyBalanceOfTheUndampedScheme) {
  for (const auto constraint : {WaveConstraint::one_dimensional, WaveConstraint::free_sides}) {
    SCOPED_TRACE(constraint == WaveConstraint::one_dimensional ? "one_dimensional" : "free_sides");
    auto p = bar(WaveDirection::axial, constraint, 0.4);
    if (constraint == WaveConstraint::free_sides) p.cell_size = 0.025;  // 4 x 4 x 40 cells
    const auto r = demfem::fem::run_wave_bar(p, "");
    const double W = r.boundary_work.back();
    ASSERT_GT(W, 0);
    bool after_pulse_seen = false;
    double worst_sum = 0;
    for (std::size_t k = 0; k < r.time.size(); ++k) {
      EXPECT_NEAR(r.discrete_energy[k], r.boundary_work[k], 1e-10 * W) << "t = " << r.time[k];
      EXPECT_GE(r.kinetic_energy[k], 0);
      EXPECT_GE(r.elastic_energy[k], -1e-14 * W);
      if (r.time[k] >= p.pulse.duration) {
        EXPECT_NEAR(r.boundary_work[k], W, 1e-12 * W) << "t = " << r.time[k];
        worst_sum =
            std::max(worst_sum, std::abs(r.kinetic_energy[k] + r.elastic_energy[k] - W) / W);
        after_pulse_seen = true;
      }
    }
    EXPECT_TRUE(after_pulse_seen);
    EXPECT_LT(worst_sum, 2e-3);
    // Both forms of energy are present after the pulse: it is a travelling wave.
    const std::size_t mid = r.time.size() / 4;
    EXPECT_GT(r.kinetic_energy[mid], 0.2 * W);
    EXPECT_GT(r.elastic_energy[mid], 0.2 * W);
    if (constraint == WaveConstraint::one_dimensional) {
      const double M = p.E * (1 - p.nu) / ((1 + p.nu) * (1 - 2 * p.nu));
      const double impedance = std::sqrt(M * p.density) * p.box[0] * p.box[1];
      const double v = p.pulse.peak_velocity;
      EXPECT_NEAR(W / (impedance * v * v * 3 * p.pulse.duration / 8), 1.0, 1e-2);
    }
  }
}

// free_sides with a pulse five widths long is the bar wave: its histories follow d'Alembert at
// sqrt(E / rho) (measured velocity error 7.2 % before the reflection on 4 x 4 x 40 cells, about
// what the 1D lattice's dispersion gives on 20 cells a pulse length; tolerance 10 %), and not at
// the P-wave speed of the laterally held bar (measured 78 %).
TEST(WaveBar, FreeSidesCarriesTheBarWave) {
  auto p = bar(WaveDirection::axial, WaveConstraint::free_sides, 0.5);
  p.cell_size = 0.025;
  p.station_z = {0.3, 0.6};
  const auto r = demfem::fem::run_wave_bar(p, "");
  EXPECT_EQ(r.cells_per_axis, (std::array<int, 3>{4, 4, 40}));
  const double bar_speed = std::sqrt(p.E / p.density);
  EXPECT_NEAR(demfem::fem::wave_speed(p), bar_speed, 1e-9 * bar_speed);
  const double before_reflection = p.box[2] / bar_speed;
  const Errors e = relative_l2(p, r, before_reflection);
  EXPECT_LT(e.velocity, 0.1);
  auto laterally_held = p;
  laterally_held.constraint = WaveConstraint::one_dimensional;
  laterally_held.pulse.duration *= bar_speed / demfem::fem::wave_speed(laterally_held);
  const Errors wrong_speed = relative_l2(laterally_held, r, before_reflection);
  EXPECT_GT(wrong_speed.velocity, 5 * e.velocity);
}

// Q2 with the row-sum (here Simpson) lumped mass on the same node spacing as the Q1 coarse mesh
// (h = 0.02, 2727 DoFs): measured displacement 2.8e-4, velocity 7.6e-3, about a tenth of Q1's.
// Tolerances 1.4x the measured errors.
TEST(WaveBar, QuadraticElementsAreMoreAccurate) {
  auto p = bar(WaveDirection::axial, WaveConstraint::one_dimensional, 0.2);
  p.degree = 2;
  p.cell_size = 0.02;
  const auto r = demfem::fem::run_wave_bar(p, "");
  expect_well_formed(p, r);
  const Errors e = relative_l2(p, r);
  EXPECT_LT(e.displacement, 4e-4);
  EXPECT_LT(e.velocity, 1.1e-2);
}

// A raised stop flag ends the run with InterruptedError on every rank, and no file is written.
TEST(WaveBar, StopFlagInterrupts) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::string dir = ::testing::TempDir() + "demfem_wave_stop_np" + std::to_string(size);
  if (rank == 0) {
    ::mkdir(dir.c_str(), 0755);
    std::remove((dir + "/fem_wave.h5").c_str());
  }
  MPI_Barrier(MPI_COMM_WORLD);
  auto p = bar(WaveDirection::axial, WaveConstraint::one_dimensional, 0.2);
  volatile int stop = rank == 0 ? 1 : 0;  // one rank sees the signal first
  p.stop = &stop;
  EXPECT_THROW(demfem::fem::run_wave_bar(p, dir), demfem::InterruptedError);
  if (rank == 0) {
    struct stat info;
    EXPECT_NE(::stat((dir + "/fem_wave.h5").c_str(), &info), 0);
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

TEST(WaveBar, WaveSpeedsByHand) {
  WaveBarParameters p;
  p.E = 1e9;
  p.nu = 0.25;
  p.density = 1000;
  // M = 1e9 * 0.75 / (1.25 * 0.5) = 1.2e9; G = 1e9 / 2.5 = 4e8; E / rho = 1e6.
  p.constraint = WaveConstraint::one_dimensional;
  p.direction = WaveDirection::axial;
  EXPECT_NEAR(demfem::fem::wave_speed(p), 1095.4451150103322, 1e-9);
  p.direction = WaveDirection::transverse;
  EXPECT_NEAR(demfem::fem::wave_speed(p), 632.45553203367586, 1e-9);
  p.constraint = WaveConstraint::free_sides;
  p.direction = WaveDirection::axial;
  EXPECT_NEAR(demfem::fem::wave_speed(p), 1000.0, 1e-9);
}

TEST(WaveBar, PulseAndImagesByHand) {
  WaveBarParameters p;
  p.box = {0.1, 0.1, 2.0};
  p.E = 1e6;
  p.nu = 0.25;
  p.density = 1;
  p.constraint = WaveConstraint::free_sides;  // c = 1000 m/s: L / c = 2 ms
  p.pulse.duration = 1e-4;
  p.pulse.peak_velocity = 2;
  const double T = p.pulse.duration, held = 0.5 * 2 * T;
  using demfem::fem::analytic_bar_displacement;
  using demfem::fem::analytic_bar_velocity;
  EXPECT_NEAR(demfem::pulse_velocity(p.pulse, T / 2), 2.0, 1e-15);
  EXPECT_NEAR(demfem::pulse_velocity(p.pulse, T / 4), 1.0, 1e-15);
  EXPECT_EQ(demfem::pulse_velocity(p.pulse, T), 0.0);
  EXPECT_NEAR(demfem::pulse_displacement(p.pulse, T / 2), 2 * T / 4, 1e-18);
  EXPECT_DOUBLE_EQ(demfem::pulse_displacement(p.pulse, 3 * T), held);
  // z = 0 follows U(t) at all times, the images cancelling there.
  for (const double t : {0.3 * T, 5e-3, 9.1e-3})
    EXPECT_NEAR(analytic_bar_displacement(p, 0, t), demfem::pulse_displacement(p.pulse, t), 1e-15);
  // Before the front, nothing; the direct wave at z = 1 m arrives at 1 ms.
  EXPECT_EQ(analytic_bar_displacement(p, 1.0, 0.999e-3), 0.0);
  EXPECT_NEAR(analytic_bar_velocity(p, 1.0, 1e-3 + T / 2), 2.0, 1e-12);
  // The free end doubles: u(L) = 2 U(t - L / c) until the reflection of the held end returns.
  EXPECT_NEAR(analytic_bar_displacement(p, 2.0, 2e-3 + T / 2), 2 * (2 * T / 4), 1e-15);
  EXPECT_NEAR(analytic_bar_displacement(p, 2.0, 3e-3), 2 * held, 1e-15);
  // Back at z = 1 m after the reflection from the free end: the plateau twice.
  EXPECT_NEAR(analytic_bar_displacement(p, 1.0, 3.5e-3), 2 * held, 1e-15);
  // After the held end's reflection (sign flipped) has passed z = 1 m: direct + free-end image -
  // held-end image, held + held - held.
  EXPECT_NEAR(analytic_bar_displacement(p, 1.0, 5.5e-3), held, 1e-15);
}

TEST(WaveBar, ValidateNamesTheKey) {
  auto good = bar(WaveDirection::axial, WaveConstraint::one_dimensional, 0.2);
  EXPECT_NO_THROW(demfem::fem::validate(good));
  auto expect_key = [&](auto mutate, const std::string& key) {
    auto p = good;
    mutate(p);
    try {
      demfem::fem::validate(p);
      ADD_FAILURE() << "no error for " << key;
    } catch (const demfem::InputError& e) {
      EXPECT_EQ(e.key, key);
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
    EXPECT_THROW(demfem::fem::run_wave_bar(p, ""), demfem::InputError);
  };
  expect_key([](auto& p) { p.box[1] = 0; }, "specimen.size");
  expect_key([](auto& p) { p.E = -1; }, "material.E");
  expect_key([](auto& p) { p.nu = 0.5; }, "material.nu");
  expect_key([](auto& p) { p.density = 0; }, "material.density");
  expect_key(
      [](auto& p) {
        p.constraint = WaveConstraint::free_sides;
        p.direction = WaveDirection::transverse;
      },
      "load.constraint");
  expect_key([](auto& p) { p.pulse.duration = 0; }, "load.duration");
  expect_key([](auto& p) { p.pulse.peak_velocity = std::nan(""); }, "load.peak_velocity");
  expect_key([](auto& p) { p.end_time = -1; }, "load.end_time");
  expect_key([](auto& p) { p.station_z.push_back(1.01); }, "load.stations");
  expect_key([](auto& p) { p.station_z.push_back(-1e-9); }, "load.stations");
  expect_key([](auto& p) { p.cell_size = -0.01; }, "fem.cell_size");
  expect_key([](auto& p) { p.cell_size = 1e-7; }, "fem.cell_size");  // 1e7 cells
  expect_key(
      [](auto& p) {
        p.constraint = WaveConstraint::free_sides;
        p.cell_size = 1e-3;  // 100 x 100 x 1000
      },
      "fem.cell_size");
  expect_key([](auto& p) { p.time_step_factor = 1.0; }, "fem.time_step_factor");
  expect_key([](auto& p) { p.time_step_factor = 0; }, "fem.time_step_factor");
  expect_key([](auto& p) { p.record_interval = 2 * p.end_time; }, "fem.record_interval");
  expect_key([](auto& p) { p.degree = 3; }, "fem.degree");
}

TEST(WaveBar, OutputFileIsCompleteAndAtomic) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::string dir = ::testing::TempDir() + "demfem_wave_output_np" + std::to_string(size);
  if (rank == 0) {
    ::mkdir(dir.c_str(), 0755);
    std::remove((dir + "/fem_wave.h5").c_str());
  }
  MPI_Barrier(MPI_COMM_WORLD);
  auto p = bar(WaveDirection::transverse, WaveConstraint::one_dimensional, 0.2);
  p.end_time *= 0.5;
  p.record_interval = 0;  // every step
  p.station_z = {0.0, 0.3, 1.0};
  const auto r = demfem::fem::run_wave_bar(p, dir);
  EXPECT_EQ(r.time.size(), static_cast<std::size_t>(r.steps + 1));
  EXPECT_EQ(r.n_ranks, size);
  if (rank == 0) {
    demfem::h5::File file(dir + "/fem_wave.h5", demfem::h5::File::Mode::read);
    const std::uint64_t nt = r.time.size();
    EXPECT_EQ(file.shape("/time"), (std::vector<std::uint64_t>{nt}));
    EXPECT_EQ(file.shape("/stations/z"), (std::vector<std::uint64_t>{3}));
    EXPECT_EQ(file.shape("/stations/displacement"), (std::vector<std::uint64_t>{3, nt}));
    EXPECT_EQ(file.shape("/stations/velocity"), (std::vector<std::uint64_t>{3, nt}));
    for (const char* e :
         {"/energy/kinetic", "/energy/elastic", "/energy/boundary_work", "/energy/discrete"})
      EXPECT_EQ(file.shape(e), (std::vector<std::uint64_t>{nt})) << e;
    const auto u = file.read_doubles("/stations/displacement");
    EXPECT_DOUBLE_EQ(u[2 * nt + nt / 2], r.displacement[2][nt / 2]);
    EXPECT_EQ(file.read_attribute_string("/", "direction"), "transverse");
    EXPECT_EQ(file.read_attribute_string("/", "constraint"), "one_dimensional");
    EXPECT_DOUBLE_EQ(file.read_attribute_doubles("/", "time_step")[0], r.time_step);
    EXPECT_DOUBLE_EQ(file.read_attribute_doubles("/", "wave_speed")[0], demfem::fem::wave_speed(p));
    // The driven station is U(t) (to the round-off of the plane weights' partition of unity).
    const double held = 0.5 * p.pulse.peak_velocity * p.pulse.duration;
    for (std::size_t k = 0; k < nt; k += 17)
      EXPECT_NEAR(r.displacement[0][k], demfem::pulse_displacement(p.pulse, r.time[k]),
                  1e-12 * held);
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

}  // namespace
