// The struck bar of Appendix B's wave test, as every model of it sees it: the pulse that drives
// the end z = 0, the continuum's wave speeds and the exact one-dimensional response (d'Alembert).
// Shared by the DEM (dem/wave_solver.h), the FEM (fem/wave_fem.h) and the comparison, so that all
// three drive and judge the same bar (docs/waves.md).
#pragma once

#include <cmath>

namespace demfem {

// The pulse's component: z along the bar (P wave) or x across it (S wave).
enum class WaveDirection { axial, transverse };
// one_dimensional: the body keeps only the pulse's component of motion (uniaxial strain for the
// P wave, simple shear for the S wave), so that the continuum's wave is exactly one-dimensional.
// free_sides: the bar's lateral faces are free (axial only): the bar wave.
enum class WaveConstraint { one_dimensional, free_sides };

// The driven end's velocity v(t) = peak sin²(π t / T) for 0 ≤ t < T, then 0: C1 at both ends,
// its spectrum concentrated below 2 / T.
struct WavePulse {
  double duration = 0;       // T, s
  double peak_velocity = 0;  // m/s
};

// v(t) of the pulse.
inline double pulse_velocity(const WavePulse& p, double t) {
  constexpr double pi = 3.14159265358979323846;
  if (t <= 0 || t >= p.duration) return 0.0;
  const double s = std::sin(pi * t / p.duration);
  return p.peak_velocity * s * s;
}

// U(t) = ∫₀ᵗ v: the driven end's displacement, held at peak · T / 2 once the pulse is over.
inline double pulse_displacement(const WavePulse& p, double t) {
  constexpr double pi = 3.14159265358979323846;
  const double T = p.duration;
  if (t <= 0) return 0.0;
  if (t >= T) return 0.5 * p.peak_velocity * T;
  return p.peak_velocity * (0.5 * t - T / (4.0 * pi) * std::sin(2.0 * pi * t / T));
}

// The continuum's speed: √(M/ρ) with the P-wave modulus M = E (1 − ν) / ((1 + ν)(1 − 2ν))
// (one-dimensional P wave), √(G/ρ) (S wave), √(E/ρ) (the bar wave, for pulses long against the
// bar's width; shorter pulses on free sides are dispersive, Pochhammer–Chree).
inline double continuum_wave_speed(double E, double nu, double density, WaveDirection direction,
                                   WaveConstraint constraint) {
  if (direction == WaveDirection::transverse) return std::sqrt(E / (2.0 * (1.0 + nu)) / density);
  if (constraint == WaveConstraint::free_sides) return std::sqrt(E / density);
  return std::sqrt(E * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu)) / density);
}

// The exact 1D response of a bar [0, L] whose end z = 0 follows U(t) and whose end z = L is
// free: the incident wave and its images, the free end reflecting with the same sign and the
// held end with the opposite one, u = Σₘ (−1)ᵐ [U(t − (2mL + z)/c) + U(t − (2(m+1)L − z)/c)].
inline double dalembert_bar_displacement(const WavePulse& p, double c, double L, double z,
                                         double t) {
  double u = 0, sign = 1;
  for (int m = 0; 2.0 * m * L + z < c * t; ++m, sign = -sign)
    u += sign * (pulse_displacement(p, t - (2.0 * m * L + z) / c) +
                 pulse_displacement(p, t - (2.0 * (m + 1) * L - z) / c));
  return u;
}

// Its velocity, ∂u/∂t.
inline double dalembert_bar_velocity(const WavePulse& p, double c, double L, double z, double t) {
  double v = 0, sign = 1;
  for (int m = 0; 2.0 * m * L + z < c * t; ++m, sign = -sign)
    v += sign * (pulse_velocity(p, t - (2.0 * m * L + z) / c) +
                 pulse_velocity(p, t - (2.0 * (m + 1) * L - z) / c));
  return v;
}

}  // namespace demfem
