#include "dem/explicit_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "dem/contact_law.h"

namespace demfem::dem {

DemState initial_state(const UcsModel& model) {
  DemState s;
  const std::size_t ns = model.spheres(), nb = model.bonds.size();
  s.u.assign(ns, {});
  s.v.assign(ns, {});
  s.force.assign(ns, {});
  if (model.options.law.rotations) {
    s.omega.assign(ns, {});
    s.moment.assign(ns, {});
  }
  s.stress.assign(ns, {});
  s.shear_displacement.assign(nb, {});
  s.previous_spring.assign(nb, {});
  s.normal_force.assign(nb, 0.0);
  s.tangential_force.assign(nb, {});
  s.wall_normal_force.assign(model.wall_bonds.size(), 0.0);
  if (model.options.rotational_spring_factor > 0) s.bond_rotation.assign(nb, {});
  return s;
}

void sync_previous_spring(const UcsModel& model, DemState& state) {
  for (std::size_t b = 0; b < model.bonds.size(); ++b)
    state.previous_spring[b] = model.kt[b] * state.shear_displacement[b];
}

void evaluate_bond_forces(const UcsModel& model, DemState& state, double dt,
                          bool store_bond_forces) {
  run_bond_kernel(model, state, dt, store_bond_forces);
  take_donor_stresses(model, state.stress);
}

double unbalanced_force_ratio(const UcsModel& model, const DemState& s) {
  return unbalanced_force_ratio(model, s, nullptr);
}

double unbalanced_force_ratio(const UcsModel& model, const DemState& s,
                              const RunExchange* exchange) {
  const bool bonded = model.options.platens == Platens::bonded;
  const std::size_t ns = exchange ? exchange->owned_spheres : model.spheres();
  double unbalanced = 0, bond_force = 0;
  for (std::size_t i = 0; i < ns; ++i) {
    Vec3 f = s.force[i];
    if (model.platen[i] != 0) {  // the platens' prescribed directions carry reactions
      f.z = 0;
      if (bonded) f.x = f.y = 0;
    }
    unbalanced += norm(f);
  }
  for (std::size_t b = 0; b < model.bonds.size(); ++b)
    if (!exchange || (*exchange->owned_bond)[b])
      bond_force += std::sqrt(s.normal_force[b] * s.normal_force[b] +
                              dot(s.tangential_force[b], s.tangential_force[b]));
  std::size_t spheres = model.spheres(), bonds = model.bonds.size();
  if (exchange) {
    std::vector<double> sums{unbalanced, bond_force};
    exchange->sum(sums);
    unbalanced = sums[0];
    bond_force = sums[1];
    spheres = exchange->whole->spheres();
    bonds = exchange->whole->bonds.size();
  }
  if (!(bond_force > 0)) return 1.0;
  return (unbalanced / double(std::max<std::size_t>(1, spheres))) /
         (bond_force / double(std::max<std::size_t>(1, bonds)));
}

double critical_time_step(const UcsModel& model) {
  const std::size_t ns = model.spheres();
  std::vector<double> translational(ns, 0.0), rotational(ns, 0.0);
  for (std::size_t b = 0; b < model.bonds.size(); ++b) {
    const int i = model.bonds.i[b], j = model.bonds.j[b];
    const double k = std::max(model.kn[b], model.kt[b]);
    translational[i] += k;
    translational[j] += k;
    rotational[i] += model.kt[b] * model.branch_i[b] * model.branch_i[b];
    rotational[j] += model.kt[b] * model.branch_j[b] * model.branch_j[b];
  }
  for (const WallBond& w : model.wall_bonds) {
    translational[std::size_t(w.sphere)] += std::max(w.kn, w.kt);
    rotational[std::size_t(w.sphere)] += w.kt * w.gap * w.gap;
  }
  double omega2 = 0;
  for (std::size_t s = 0; s < ns; ++s) {
    omega2 = std::max(omega2, 2.0 * translational[s] / model.mass[s]);
    // Rotation rows also couple to the translations of both ends: bound them by twice the
    // rotation-only row sum.
    if (model.options.law.rotations)
      omega2 = std::max(omega2, 4.0 * rotational[s] / model.inertia[s]);
  }
  // The Poisson term stiffens the network from Young's modulus E towards the P-wave modulus
  // M = E (1 − ν) / ((1 + ν)(1 − 2ν)) of the continuum it reproduces; the springs alone do not
  // see that, so the bound is scaled by sqrt(M / E). It vanishes as ν → 0.5.
  // Beyond ν = 0.45 the factor is held at its ν = 0.45 value (3.8): at ν ≥ 0.5 there is no
  // continuum, and a stability study must probe the feedback, not a vanishing time step.
  const double nu = std::min(model.material.nu, 0.45);
  if (model.options.law.poisson_term) omega2 *= std::max(1.0, (1 - nu) / ((1 + nu) * (1 - 2 * nu)));
  return omega2 > 0 ? 2.0 / std::sqrt(omega2) : 0.0;
}

Vec3 global_damping_force(double D, Vec3 force, Vec3 velocity) {
  for (int k = 0; k < 3; ++k) {
    const double fv = force[k] * velocity[k];
    force[k] *= 1.0 - D * double((fv > 0) - (fv < 0));
  }
  return force;
}

double kratos_time_step(const UcsModel& model) {
  constexpr double pi = 3.14159265358979323846;
  double dt = INFINITY;
  for (std::size_t s = 0; s < model.spheres(); ++s)
    dt = std::min(
        dt, 0.34 * std::sqrt(model.mass[s] / (model.material.E * pi * model.packing.radius[s])));
  return model.options.law.rotations ? 0.5 * dt : dt;
}

double fundamental_omega(const UcsModel& model) {
  double total_mass = 0;
  for (double m : model.mass) total_mass += m;
  const double rho = total_mass / model.packing.box.volume();
  const Vec3 L = model.packing.box.size;
  const double longest = std::max({L.x, L.y, L.z});
  constexpr double pi = 3.14159265358979323846;
  return pi * std::sqrt(model.material.E / rho) / longest;
}

namespace {

// Quintic smoothstep: C2 ramp from 0 to 1, so the platens start and stop without a jerk.
double ramp(double t, double duration) {
  if (t >= duration) return 1.0;
  if (t <= 0) return 0.0;
  const double x = t / duration;
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}

}  // namespace

ExplicitStepper::ExplicitStepper(const UcsModel& model, const ExplicitOptions& options,
                                 const UcsModel* whole)
    : model_(model), options_(options) {
  constexpr double pi = 3.14159265358979323846;
  const UcsModel& specimen = whole ? *whole : model;
  critical_time_step_ = dem::critical_time_step(specimen);
  time_step_ = options.time_step_factor * (options.time_step_rule == TimeStepRule::kratos
                                               ? kratos_time_step(specimen)
                                               : critical_time_step_);
  fundamental_omega_ = dem::fundamental_omega(specimen);
  damping_ = 2.0 * options.damping_ratio * fundamental_omega_;
  ramp_time_ = options.ramp_periods * 2.0 * pi / fundamental_omega_;
  const double dt = time_step_, c = damping_;
  keep_ = (1.0 - 0.5 * c * dt) / (1.0 + 0.5 * c * dt);
  gain_ = dt / (1.0 + 0.5 * c * dt);
  platen_travel_ = 0.5 * options.strain * model.platen_gap;  // half the shortening each
  const std::size_t ns = model.spheres();
  inv_mass_.resize(ns);
  inv_inertia_.resize(ns);
  for (std::size_t i = 0; i < ns; ++i) {
    inv_mass_[i] = 1.0 / model.mass[i];
    inv_inertia_[i] = 1.0 / model.inertia[i];
  }
}

double ExplicitStepper::platen_velocity(long step) const {
  const double t = double(step) * time_step_, dt = time_step_;
  return platen_travel_ * (ramp(t + dt, ramp_time_) - ramp(t, ramp_time_)) / dt;
}

void ExplicitStepper::step(DemState& s, double platen_velocity, bool store_bond_forces) const {
  const UcsModel& model = model_;
  const std::size_t ns = model.spheres();
  const double dt = time_step_, keep = keep_, gain = gain_, D = options_.global_damping;
  const bool bonded = model.options.platens == Platens::bonded;
  evaluate_bond_forces(model, s, dt, store_bond_forces);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < ns; ++i) {
    Vec3& v = s.v[i];
    v = keep * v +
        (gain * inv_mass_[i]) * (D > 0 ? global_damping_force(D, s.force[i], v) : s.force[i]);
    if (model.platen[i] != 0) {
      v.z = -model.platen[i] * platen_velocity;  // top (+1) moves down, bottom up
      if (bonded) v.x = v.y = 0.0;
    }
    s.u[i] += dt * v;
  }
  s.platen_travel += dt * platen_velocity;  // as the platen spheres' u_z, bottom up
  if (model.options.law.rotations)
    for (std::size_t i = 0; i < ns; ++i)
      s.omega[i] = keep * s.omega[i] +
                   (gain * inv_inertia_[i]) *
                       (D > 0 ? global_damping_force(D, s.moment[i], s.omega[i]) : s.moment[i]);
}

ExplicitResult run_ucs_explicit(const UcsModel& model, const ExplicitOptions& options,
                                const ProgressCallback& progress,
                                const CheckpointHooks& checkpoints, const RunExchange* exchange) {
  const auto start = std::chrono::steady_clock::now();
  ExplicitResult r;
  r.state = checkpoints.resume_state ? *checkpoints.resume_state : initial_state(model);
  DemState& s = r.state;
  const std::size_t ns = exchange ? exchange->owned_spheres : model.spheres();
  const ExplicitStepper stepper(model, options, exchange ? exchange->whole : nullptr);
  r.critical_time_step = stepper.critical_time_step();
  r.time_step = stepper.time_step();
  r.fundamental_omega = stepper.fundamental_omega();
  r.damping = stepper.damping();
  r.ramp_time = stepper.ramp_time();
  const double dt = r.time_step;
  const Vec3 L = model.packing.box.size;  // a part keeps the whole specimen's box
  const double blowup_limit =
      options.blowup_factor * std::max(options.strain, 1e-12) * std::max({L.x, L.y, L.z});

  double previous_ratio = -1;
  long previous_check = 0;
  long step = checkpoints.resume_state ? checkpoints.resume_step : 0;
  const long first_step = step;
  for (; step < options.max_steps; ++step) {
    if (checkpoints.save) {
      bool stop = checkpoints.stop && *checkpoints.stop;
      if (exchange) stop = exchange->max(stop ? 1.0 : 0.0) > 0;  // every rank stops at one step
      if (stop) {
        sync_previous_spring(model, s);
        checkpoints.save(s, step);
        r.interrupted = true;
        break;
      }
      if (checkpoints.interval > 0 && step > first_step && step % checkpoints.interval == 0) {
        sync_previous_spring(model, s);
        checkpoints.save(s, step);
      }
    }
    // The per-bond forces are only read by the convergence check: stored on its steps.
    stepper.step(s, stepper.platen_velocity(step), (step + 1) % options.check_interval == 0);
    if (exchange) exchange->ghosts(s);

    if ((step + 1) % options.check_interval != 0) continue;
    // Blow-up: non-finite values or displacements far beyond anything the load can cause.
    double umax = 0;
    bool finite = true;
    for (std::size_t i = 0; i < ns; ++i) {
      const double a = std::abs(s.u[i].x) + std::abs(s.u[i].y) + std::abs(s.u[i].z);
      if (!std::isfinite(a)) finite = false;
      umax = std::max(umax, a);
    }
    if (exchange) {
      finite = exchange->max(finite ? 0.0 : 1.0) == 0;
      umax = exchange->max(umax);
    }
    r.history.push_back({step + 1, umax, 0.0});
    if (!finite || umax > blowup_limit) {
      r.stable = false;
      r.unstable_step = step + 1;
      r.instability = !finite ? "non-finite displacement"
                              : "displacement grew beyond " +
                                    std::to_string(options.blowup_factor) + " x the imposed one";
      break;
    }
    if (options.keep_reference_state &&
        umax <= 2.0 * std::max(options.strain, 1e-12) * std::max({L.x, L.y, L.z})) {
      r.reference_state = s;
      r.reference_step = step + 1;
    }
    r.unbalanced_ratio = unbalanced_force_ratio(model, s, exchange);
    r.history.back().unbalanced_ratio = r.unbalanced_ratio;
    const bool ramp_done = double(step + 1) * dt >= r.ramp_time;
    long steps_left = -1;
    if (ramp_done && previous_ratio > r.unbalanced_ratio && r.unbalanced_ratio > 0) {
      const double rate =
          std::log(previous_ratio / r.unbalanced_ratio) / double(step + 1 - previous_check);
      if (rate > 0) steps_left = long(std::log(r.unbalanced_ratio / options.tolerance) / rate);
    } else if (!ramp_done) {
      steps_left = long((r.ramp_time - double(step + 1) * dt) / dt);
    }
    previous_ratio = r.unbalanced_ratio;
    previous_check = step + 1;
    if (progress) progress(step + 1, r.unbalanced_ratio, steps_left);
    if (ramp_done && r.unbalanced_ratio < options.tolerance) {
      r.converged = true;
      ++step;
      break;
    }
  }
  r.steps = step;
  r.ramp_finished = double(step) * dt >= r.ramp_time;
  // Final force evaluation without moving (dt = 0): forces and stresses of the final state.
  if (r.stable && !r.interrupted) evaluate_bond_forces(model, s, 0.0);
  sync_previous_spring(model, s);
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double bonds = double(exchange ? exchange->whole->bonds.size() : model.bonds.size());
  r.bond_steps_per_second =
      r.wall_seconds > 0 ? double(r.steps - first_step) * bonds / r.wall_seconds : 0;
  return r;
}

}  // namespace demfem::dem
