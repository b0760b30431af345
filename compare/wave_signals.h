// Station histories of a struck bar (Appendix B): arrival times, wave speeds and the error of one
// history against another. Plain arrays in, as the DEM and FEM wave stages wrote them
// (dem_wave.h5, fem_wave.h5); neither model is known here (docs/waves.md).
#pragma once

#include <vector>

namespace demfem::compare {

// The picking rule: the first time the signal reaches half of its largest value within
// [0, window_end] (rising side, linear interpolation between samples). It follows the pulse's
// front, so a dispersive medium shows its speed at the pulse's own wavelengths. NaN where the
// signal never rises (a zero or non-positive peak).
double half_peak_arrival(const std::vector<double>& time, const std::vector<double>& signal,
                         double window_end);

// The time of the signal's largest value within [0, window_end] (a parabola through the sample
// and its neighbours). A dispersed pulse's peak travels near the group speed of its dominant
// wavelengths, while its half-peak front keeps nearer the fastest (long) waves. NaN where the
// signal has no positive peak.
double peak_arrival(const std::vector<double>& time, const std::vector<double>& signal,
                    double window_end);

// ∫ t s dt / ∫ s dt over [0, window_end] (trapezoids): the centroid of a velocity pulse. For any
// linear medium it moves at the long-wave group speed (the first moment of a transfer function is
// its delay at zero frequency), whatever the pulse's length: the reference for the dispersion.
double centroid_arrival(const std::vector<double>& time, const std::vector<double>& signal,
                        double window_end);

// The least-squares slope of position against arrival time: the speed, with the source's own
// delay removed. NaN with fewer than two finite, distinct arrivals.
double fitted_speed(const std::vector<double>& position, const std::vector<double>& arrival);

// ‖a − b‖₂ / ‖b‖₂ over the times of `a` within [0, window_end] ∩ the range of b's times, b
// interpolated linearly. NaN when b is zero there.
double relative_l2_error(const std::vector<double>& time_a, const std::vector<double>& a,
                         const std::vector<double>& time_b, const std::vector<double>& b,
                         double window_end);

// Linear interpolation of (time, signal) at t, clamped to the ends.
double interpolate(const std::vector<double>& time, const std::vector<double>& signal, double t);

}  // namespace demfem::compare
