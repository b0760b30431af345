// The station-history rules (compare/wave_signals.h) on signals whose answers are known by hand.
#include <gtest/gtest.h>

#include <cmath>

#include "common/struck_bar.h"
#include "compare/wave_signals.h"

using namespace demfem;
using namespace demfem::compare;

namespace {
// The sin² velocity pulse of duration T arriving at t0, sampled at dt up to `end`.
void delayed_pulse(double t0, double T, double dt, double end, std::vector<double>& time,
                   std::vector<double>& v) {
  time.clear();
  v.clear();
  for (double t = 0; t <= end; t += dt) {
    time.push_back(t);
    v.push_back(pulse_velocity(WavePulse{T, 2.0}, t - t0));
  }
}
}  // namespace

TEST(WaveSignals, HalfPeakAndCentroidOfASinSquaredPulse) {
  std::vector<double> t, v;
  delayed_pulse(1e-3, 4e-4, 1e-6, 3e-3, t, v);
  // sin²(π s / T) = 1/2 at s = T / 4; the pulse is symmetric about s = T / 2.
  EXPECT_NEAR(half_peak_arrival(t, v, 3e-3), 1e-3 + 1e-4, 1e-8);
  EXPECT_NEAR(centroid_arrival(t, v, 3e-3), 1e-3 + 2e-4, 1e-9);
  EXPECT_NEAR(peak_arrival(t, v, 3e-3), 1e-3 + 2e-4, 1e-9);
  // Coarse samples (T / 7 apart): the parabola still finds the peak between them.
  std::vector<double> tc, vc;
  delayed_pulse(1.013e-3, 4e-4, 4e-4 / 7, 3e-3, tc, vc);
  EXPECT_NEAR(peak_arrival(tc, vc, 3e-3), 1.013e-3 + 2e-4, 4e-6);
  // A window that closes before the pulse: nothing to pick.
  EXPECT_TRUE(std::isnan(half_peak_arrival(t, v, 0.9e-3)));
}

TEST(WaveSignals, FittedSpeedRemovesTheSourceDelay) {
  const std::vector<double> z{0.1, 0.2, 0.3, 0.4};
  std::vector<double> arrival;
  for (double zk : z) arrival.push_back(5e-5 + zk / 700.0);
  EXPECT_NEAR(fitted_speed(z, arrival), 700.0, 1e-9);
  arrival[2] = std::nan("");  // a station without a pick is left out
  EXPECT_NEAR(fitted_speed(z, arrival), 700.0, 1e-9);
  EXPECT_TRUE(std::isnan(fitted_speed({0.1}, {1e-3})));
}

TEST(WaveSignals, RelativeL2OfAScaledAndAShiftedHistory) {
  std::vector<double> t, v, tb, vb;
  delayed_pulse(1e-3, 4e-4, 1e-6, 3e-3, t, v);
  std::vector<double> scaled = v;
  for (double& x : scaled) x *= 1.03;
  EXPECT_NEAR(relative_l2_error(t, scaled, t, v, 3e-3), 0.03, 1e-12);
  // Against a reference sampled on another grid (interpolated): the same figure.
  delayed_pulse(1e-3, 4e-4, 0.7e-6, 3e-3, tb, vb);
  EXPECT_NEAR(relative_l2_error(t, scaled, tb, vb, 3e-3), 0.03, 2e-4);
  EXPECT_THROW(relative_l2_error(t, v, tb, std::vector<double>(3, 0.0), 3e-3),
               std::invalid_argument);
}

TEST(WaveSignals, InterpolateClampsAtTheEnds) {
  const std::vector<double> t{0.0, 1.0, 2.0}, s{0.0, 10.0, 0.0};
  EXPECT_DOUBLE_EQ(interpolate(t, s, 0.25), 2.5);
  EXPECT_DOUBLE_EQ(interpolate(t, s, 1.5), 5.0);
  EXPECT_DOUBLE_EQ(interpolate(t, s, -1.0), 0.0);
  EXPECT_DOUBLE_EQ(interpolate(t, s, 3.0), 0.0);
}
