#include "dem/wave_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace demfem::dem {

namespace {

// The component of a vector the pulse moves: z (axial) or x (transverse).
double& pulse_component(Vec3& v, WaveDirection d) {
  return d == WaveDirection::axial ? v.z : v.x;
}
double pulse_component(const Vec3& v, WaveDirection d) {
  return d == WaveDirection::axial ? v.z : v.x;
}

// Keeps only the pulse's component (one_dimensional constraint).
Vec3 only_pulse_component(const Vec3& v, WaveDirection d) {
  Vec3 r{};
  pulse_component(r, d) = pulse_component(v, d);
  return r;
}

// A station's average: the hat weight 1 − |z − z_k| / w of every sphere within w of it (on a
// lattice of layer spacing w, the linear interpolation between the two layers around z_k).
struct StationWeights {
  std::vector<int> sphere;
  std::vector<double> weight;  // normalised to a sum of 1
};

std::vector<StationWeights> station_weights(const UcsModel& model, const WaveOptions& o) {
  std::vector<StationWeights> out(o.station_z.size());
  for (std::size_t k = 0; k < o.station_z.size(); ++k) {
    double total = 0;
    for (std::size_t i = 0; i < model.spheres(); ++i) {
      const double w =
          1.0 - std::abs(model.packing.position[i].z - o.station_z[k]) / o.station_width;
      if (w <= 0) continue;
      out[k].sphere.push_back(int(i));
      out[k].weight.push_back(w);
      total += w;
    }
    if (!(total > 0))
      throw std::invalid_argument("station at z = " + std::to_string(o.station_z[k]) +
                                  " m has no sphere within " + std::to_string(o.station_width) +
                                  " m");
    for (double& w : out[k].weight) w /= total;
  }
  return out;
}

}  // namespace

double chain_dispersion_omega(double spring, double mass, double spacing, double wavenumber) {
  return 2.0 * std::sqrt(spring / mass) * std::abs(std::sin(0.5 * wavenumber * spacing));
}

WaveResult run_wave(const UcsModel& model, const WaveOptions& o, const WaveProgress& progress) {
  if (!model.wall_bonds.empty())
    throw std::invalid_argument("a struck bar has no platens: wall bonds are not supported");
  if (o.constraint == WaveConstraint::free_sides && o.direction == WaveDirection::transverse)
    throw std::invalid_argument("free sides carry only an axial pulse");
  const auto start = std::chrono::steady_clock::now();
  WaveResult r;
  r.state = initial_state(model);
  DemState& s = r.state;
  const std::size_t ns = model.spheres();
  const WaveDirection dir = o.direction;
  const bool one_d = o.constraint == WaveConstraint::one_dimensional;
  r.critical_time_step = critical_time_step(model);
  const double dt = o.time_step_factor * r.critical_time_step;
  r.time_step = dt;
  if (!(dt > 0)) throw std::invalid_argument("the bond network has no stiffness");
  const long steps = long(std::ceil(o.end_time / dt));
  const long record_every = std::max(1L, long(std::floor(o.record_interval / dt)));
  const std::vector<StationWeights> stations = station_weights(model, o);
  std::vector<char> driven(ns, 0);
  for (std::size_t i = 0; i < ns; ++i) driven[i] = model.platen[i] < 0;
  r.driven_spheres = std::count(driven.begin(), driven.end(), 1);
  if (r.driven_spheres == 0) throw std::invalid_argument("no sphere lies on the struck end z = 0");
  r.displacement.assign(stations.size(), {});
  r.velocity.assign(stations.size(), {});
  for (const StationWeights& w : stations) r.station_spheres.push_back(int(w.sphere.size()));
  double scale = pulse_displacement(o.pulse, o.pulse.duration);
  if (!o.initial_displacement.empty()) {
    if (o.initial_displacement.size() != ns)
      throw std::invalid_argument(
          "initial displacement: " + std::to_string(o.initial_displacement.size()) +
          " vectors for " + std::to_string(ns) + " spheres");
    for (std::size_t i = 0; i < ns; ++i)
      if (!driven[i]) {
        s.u[i] = one_d ? only_pulse_component(o.initial_displacement[i], dir)
                       : o.initial_displacement[i];
        scale = std::max(scale, norm(s.u[i]));
      }
  }
  const double blowup = o.blowup_factor * std::max(scale, 1e-300);
  const std::size_t nb = model.bonds.size();

  std::vector<Vec3> v_before(ns);
  double work = 0;
  long n = 0;
  for (; n <= steps; ++n) {
    if (o.stop && *o.stop) {
      r.interrupted = true;
      break;
    }
    const double t = double(n) * dt;
    evaluate_bond_forces(model, s, dt, false);
    // The driven end moves by U(t_{n+1}) − U(t_n) in the step, so that it sits exactly on U.
    const double driven_velocity =
        (pulse_displacement(o.pulse, t + dt) - pulse_displacement(o.pulse, t)) / dt;
    const bool record = n % record_every == 0;
    double kinetic = 0, elastic = 0, power = 0;
    for (std::size_t i = 0; i < ns; ++i) {
      v_before[i] = s.v[i];
      Vec3 v = s.v[i] + (dt / model.mass[i]) * s.force[i];
      if (one_d) v = only_pulse_component(v, dir);
      if (driven[i]) {
        pulse_component(v, dir) = driven_velocity;
        // The driver supplies what the bonds do not: m a − F, in the driven component.
        const double a = (pulse_component(v, dir) - pulse_component(v_before[i], dir)) / dt;
        const double f = model.mass[i] * a - pulse_component(s.force[i], dir);
        power += f * 0.5 * (pulse_component(v, dir) + pulse_component(v_before[i], dir));
      }
      s.v[i] = v;
      if (record) {  // the energies are only read on the samples
        kinetic += 0.5 * model.mass[i] * dot(v_before[i], v);
        elastic -= 0.5 * dot(s.force[i], s.u[i]);
      }
    }
    if (record) {
      r.time.push_back(t);
      for (std::size_t k = 0; k < stations.size(); ++k) {
        double u = 0, v = 0;
        for (std::size_t m = 0; m < stations[k].sphere.size(); ++m) {
          const std::size_t i = std::size_t(stations[k].sphere[m]);
          u += stations[k].weight[m] * pulse_component(s.u[i], dir);
          v += stations[k].weight[m] * 0.5 *
               (pulse_component(v_before[i], dir) + pulse_component(s.v[i], dir));
        }
        r.displacement[k].push_back(u);
        r.velocity[k].push_back(v);
      }
      r.kinetic_energy.push_back(kinetic);
      r.elastic_energy.push_back(elastic);
      r.boundary_work.push_back(work);
    }
    work += dt * power;
    double umax = 0;
    for (std::size_t i = 0; i < ns; ++i) {
      s.u[i] += dt * s.v[i];
      umax = std::max(umax, std::abs(s.u[i].x) + std::abs(s.u[i].y) + std::abs(s.u[i].z));
    }
    if (model.options.law.rotations)
      for (std::size_t i = 0; i < ns; ++i) s.omega[i] += (dt / model.inertia[i]) * s.moment[i];
    if (!std::isfinite(umax) || umax > blowup) {
      r.stable = false;
      r.unstable_step = n + 1;
      r.instability = !std::isfinite(umax) ? "non-finite displacement"
                                           : "displacement grew beyond " +
                                                 std::to_string(o.blowup_factor) + " x the pulse's";
      ++n;
      break;
    }
    if (progress && (n + 1) % 500 == 0) progress(n + 1, steps + 1);
  }
  r.steps = n;
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.bond_steps_per_second = r.wall_seconds > 0 ? double(n) * double(nb) / r.wall_seconds : 0;
  return r;
}

}  // namespace demfem::dem
