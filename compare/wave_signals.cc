#include "compare/wave_signals.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace demfem::compare {

namespace {
void check_lengths(const std::vector<double>& time, const std::vector<double>& signal) {
  if (time.size() != signal.size())
    throw std::invalid_argument("a history has " + std::to_string(time.size()) + " times and " +
                                std::to_string(signal.size()) + " values");
}
}  // namespace

double interpolate(const std::vector<double>& time, const std::vector<double>& signal, double t) {
  check_lengths(time, signal);
  if (time.empty()) return std::nan("");
  if (t <= time.front()) return signal.front();
  if (t >= time.back()) return signal.back();
  const auto hi = std::size_t(std::upper_bound(time.begin(), time.end(), t) - time.begin());
  const std::size_t lo = hi - 1;
  const double w = (t - time[lo]) / (time[hi] - time[lo]);
  return (1 - w) * signal[lo] + w * signal[hi];
}

double half_peak_arrival(const std::vector<double>& time, const std::vector<double>& signal,
                         double window_end) {
  check_lengths(time, signal);
  double peak = 0;
  for (std::size_t n = 0; n < time.size() && time[n] <= window_end; ++n)
    peak = std::max(peak, signal[n]);
  if (!(peak > 0)) return std::nan("");
  const double level = 0.5 * peak;
  for (std::size_t n = 1; n < time.size() && time[n] <= window_end; ++n)
    if (signal[n - 1] < level && signal[n] >= level)
      return time[n - 1] +
             (level - signal[n - 1]) / (signal[n] - signal[n - 1]) * (time[n] - time[n - 1]);
  return signal.empty() || signal[0] < level ? std::nan("") : time[0];
}

double peak_arrival(const std::vector<double>& time, const std::vector<double>& signal,
                    double window_end) {
  check_lengths(time, signal);
  std::size_t best = 0;
  bool found = false;
  for (std::size_t n = 0; n < time.size() && time[n] <= window_end; ++n)
    if (signal[n] > 0 && (!found || signal[n] > signal[best])) best = n, found = true;
  if (!found) return std::nan("");
  if (best == 0 || best + 1 >= time.size() || time[best + 1] > window_end) return time[best];
  // Vertex of the parabola through the three samples (uniform spacing assumed locally).
  const double a = signal[best - 1], b = signal[best], c = signal[best + 1];
  const double denominator = a - 2 * b + c;
  const double shift = denominator < 0 ? 0.5 * (a - c) / denominator : 0.0;
  return time[best] + shift * 0.5 * (time[best + 1] - time[best - 1]);
}

double centroid_arrival(const std::vector<double>& time, const std::vector<double>& signal,
                        double window_end) {
  check_lengths(time, signal);
  double moment = 0, area = 0;
  for (std::size_t n = 1; n < time.size() && time[n] <= window_end; ++n) {
    const double h = time[n] - time[n - 1];
    moment += 0.5 * h * (time[n - 1] * signal[n - 1] + time[n] * signal[n]);
    area += 0.5 * h * (signal[n - 1] + signal[n]);
  }
  return area != 0 ? moment / area : std::nan("");
}

double fitted_speed(const std::vector<double>& position, const std::vector<double>& arrival) {
  if (position.size() != arrival.size())
    throw std::invalid_argument("positions and arrivals differ in number");
  double st = 0, sz = 0, n = 0;
  for (std::size_t k = 0; k < position.size(); ++k)
    if (std::isfinite(arrival[k])) st += arrival[k], sz += position[k], n += 1;
  if (n < 2) return std::nan("");
  st /= n, sz /= n;
  double stt = 0, stz = 0;
  for (std::size_t k = 0; k < position.size(); ++k)
    if (std::isfinite(arrival[k])) {
      stt += (arrival[k] - st) * (arrival[k] - st);
      stz += (arrival[k] - st) * (position[k] - sz);
    }
  return stt > 0 ? stz / stt : std::nan("");
}

double relative_l2_error(const std::vector<double>& time_a, const std::vector<double>& a,
                         const std::vector<double>& time_b, const std::vector<double>& b,
                         double window_end) {
  check_lengths(time_a, a);
  check_lengths(time_b, b);
  if (time_b.empty()) return std::nan("");
  double difference = 0, reference = 0;
  for (std::size_t n = 0; n < time_a.size(); ++n) {
    const double t = time_a[n];
    if (t > window_end || t < time_b.front() || t > time_b.back()) continue;
    const double r = interpolate(time_b, b, t);
    difference += (a[n] - r) * (a[n] - r);
    reference += r * r;
  }
  return reference > 0 ? std::sqrt(difference / reference) : std::nan("");
}

}  // namespace demfem::compare
