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
  return s;
}

void sync_previous_spring(const UcsModel& model, DemState& state) {
  for (std::size_t b = 0; b < model.bonds.size(); ++b)
    state.previous_spring[b] = model.kt[b] * state.shear_displacement[b];
}

void evaluate_bond_forces(const UcsModel& model, DemState& state, double dt,
                          bool store_bond_forces) {
  const long ns = long(model.spheres()), nb = long(model.bonds.size());
  const bool poisson = model.options.law.poisson_term;
  const bool shear = model.options.law.shear_term;
  const bool rotations = model.options.law.rotations;
  const bool skin_terms = model.options.skin_extra_terms;
  const bool bounded = model.options.bound_shear_term;
  const double nu = model.material.nu;
  const bool strain_source =
      shear && model.options.shear_source == ModelOptions::ShearSource::strain;
  if (strain_source) displacement_gradients(model, state.u, state.gradient);
  const double G = shear_modulus(model.material.E, nu);
  const auto* bi = model.bonds.i.data();
  const auto* bj = model.bonds.j.data();
  state.bond_result.resize(std::size_t(nb));          // keeps its storage: no allocation per step
  const bool store = store_bond_forces || rotations;  // the moments need the tangential forces

  // Pass 1, over bonds: each bond's force from its two spheres' state; every write is the
  // bond's own, so the pass runs in parallel without races.
#pragma omp parallel for schedule(static)
  for (long b = 0; b < nb; ++b) {
    const int i = bi[b], j = bj[b];
    const Vec3 d = model.offset0[b] + state.u[j] - state.u[i];
    const double length = norm(d);
    const Vec3 n = (1.0 / length) * d;
    const double li = model.branch_i[b], lj = model.branch_j[b];
    const SymTensor bond_stress = 0.5 * (state.stress[i] + state.stress[j]);
    const bool extra = skin_terms || !(model.skin[i] || model.skin[j]);

    const double indentation = model.bonds.initial_length[b] - length;
    const double fn =
        normal_force(model.kn[b], indentation,
                     poisson && extra ? poisson_force(model.area[b], nu, bond_stress, n) : 0.0);

    // Relative velocity of the contact point (j relative to i).
    Vec3 dv = state.v[j] - state.v[i];
    if (rotations) dv += cross(state.omega[j], -lj * n) - cross(state.omega[i], li * n);
    const Vec3 previous_shear = state.shear_displacement[b];
    Vec3 dt_shear = previous_shear;
    dt_shear -= dot(dt_shear, n) * n;  // keep δ_t in the rotating tangent plane
    dt_shear += dt * (dv - dot(dv, n) * n);
    state.shear_displacement[b] = dt_shear;
    const Vec3 spring = model.kt[b] * dt_shear;
    Vec3 ft = spring;
    if (shear && extra && strain_source) {
      ft = spring +
           strain_shear_correction(state.gradient[i], state.gradient[j], n, model.area[b], G);
    } else if (shear && extra) {
      // The previous step's spring force k_t δ_t, recomputed from δ_t (the same product it
      // was, bit for bit) rather than stored: one array fewer to read and write per step.
      Vec3 previous = model.kt[b] * previous_shear;
      previous -= dot(previous, n) * n;
      const Vec3 traction = tangential_traction(bond_stress, n);
      ft = bounded ? bounded_shear_force(spring, model.area[b], traction, previous)
                   : shear_force(spring, model.area[b], traction, previous);
    }
    if (store) {
      state.normal_force[b] = fn;
      state.tangential_force[b] = ft;
    }
    state.bond_result[b] = {ft - fn * n, n};  // force on i (−this on j), current normal
  }

  // Pass 2, over spheres: each sphere gathers its bonds in the fixed order of its bond list.
  // Nothing is scattered, so the sums are the same, bit for bit, for any number of threads.
  // l_i = li n, l_j = −lj n and F_j = −F_i: both ends add n ⊗ F_i scaled (Eq. 10), and both
  // ends get the moment l n × F_t with their own l.
  const double beta = model.options.stress_relaxation;
#pragma omp parallel for schedule(static)
  for (long s = 0; s < ns; ++s) {
    Vec3 force{}, moment{};
    SymTensor sum{};
    for (int k = model.sphere_bond_offset[s]; k < model.sphere_bond_offset[s + 1]; ++k) {
      const int entry = model.sphere_bonds[k];
      const int b = entry >= 0 ? entry : ~entry;
      const DemState::BondResult& r = state.bond_result[b];
      const double l = model.sphere_bond_branch[k];  // |l| of this end
      const double sign = entry >= 0 ? 1.0 : -1.0;   // the force on j is −F_i
      force += sign * r.force;
      sum += l * stress_contribution(r.normal, r.force);
      if (rotations) moment += l * cross(r.normal, state.tangential_force[b]);
    }
    // Wall bonds, with the lagged stress this sphere had before this evaluation.
    for (int k = model.sphere_wall_offset[s]; k < model.sphere_wall_offset[s + 1]; ++k) {
      const WallBond& w = model.wall_bonds[std::size_t(k)];
      const Vec3 n = wall_normal(w.side);
      const double platen_uz = -double(w.side) * state.platen_travel;
      double fn = 0;
      const Vec3 f = wall_bond_force(w, model, state.u[s], platen_uz, state.stress[s], fn);
      state.wall_normal_force[std::size_t(k)] = fn;
      force += f;
      sum += w.gap * stress_contribution(n, f);
      if (rotations) moment += w.gap * cross(n, f);  // n × n = 0: the tangential part's moment
    }
    state.force[s] = force;
    if (rotations) state.moment[s] = moment;
    // The lagged stress that feeds the next evaluation (Eqs. 6, 18), optionally relaxed: a
    // fraction β of the new value (β = 1 is the paper's scheme). The static answer is the same.
    const SymTensor fresh = sphere_stress(model, std::size_t(s), sum);
    state.stress[s] = beta == 1.0 ? fresh : beta * fresh + (1.0 - beta) * state.stress[s];
  }
}

double unbalanced_force_ratio(const UcsModel& model, const DemState& s) {
  const bool bonded = model.options.platens == Platens::bonded;
  double unbalanced = 0, bond_force = 0;
  for (std::size_t i = 0; i < model.spheres(); ++i) {
    Vec3 f = s.force[i];
    if (model.platen[i] != 0) {  // the platens' prescribed directions carry reactions
      f.z = 0;
      if (bonded) f.x = f.y = 0;
    }
    unbalanced += norm(f);
  }
  for (std::size_t b = 0; b < model.bonds.size(); ++b)
    bond_force += std::sqrt(s.normal_force[b] * s.normal_force[b] +
                            dot(s.tangential_force[b], s.tangential_force[b]));
  if (!(bond_force > 0)) return 1.0;
  return (unbalanced / double(std::max<std::size_t>(1, model.spheres()))) /
         (bond_force / double(std::max<std::size_t>(1, model.bonds.size())));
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

ExplicitResult run_ucs_explicit(const UcsModel& model, const ExplicitOptions& options,
                                const ProgressCallback& progress,
                                const CheckpointHooks& checkpoints) {
  const auto start = std::chrono::steady_clock::now();
  ExplicitResult r;
  r.state = checkpoints.resume_state ? *checkpoints.resume_state : initial_state(model);
  DemState& s = r.state;
  const std::size_t ns = model.spheres();
  const bool rotations = model.options.law.rotations;
  const bool bonded = model.options.platens == Platens::bonded;

  r.critical_time_step = critical_time_step(model);
  r.time_step = options.time_step_factor * r.critical_time_step;
  r.fundamental_omega = fundamental_omega(model);
  r.damping = 2.0 * options.damping_ratio * r.fundamental_omega;
  r.ramp_time = options.ramp_periods * 2.0 * 3.14159265358979323846 / r.fundamental_omega;
  const double dt = r.time_step, c = r.damping;
  const double keep = (1.0 - 0.5 * c * dt) / (1.0 + 0.5 * c * dt);
  const double gain = dt / (1.0 + 0.5 * c * dt);
  const Vec3 L = model.packing.box.size;
  const double platen_travel = 0.5 * options.strain * L.z;  // each platen moves half the shortening
  const double blowup_limit =
      options.blowup_factor * std::max(options.strain, 1e-12) * std::max({L.x, L.y, L.z});

  std::vector<double> inv_mass(ns), inv_inertia(ns);
  for (std::size_t i = 0; i < ns; ++i) {
    inv_mass[i] = 1.0 / model.mass[i];
    inv_inertia[i] = 1.0 / model.inertia[i];
  }
  double previous_ratio = -1;
  long previous_check = 0;
  long step = checkpoints.resume_state ? checkpoints.resume_step : 0;
  const long first_step = step;
  for (; step < options.max_steps; ++step) {
    if (checkpoints.save) {
      if (checkpoints.stop && *checkpoints.stop) {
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
    evaluate_bond_forces(model, s, dt, (step + 1) % options.check_interval == 0);
    const double t = step * dt;
    const double platen_velocity =
        platen_travel * (ramp(t + dt, r.ramp_time) - ramp(t, r.ramp_time)) / dt;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < ns; ++i) {
      Vec3& v = s.v[i];
      v = keep * v + (gain * inv_mass[i]) * s.force[i];
      if (model.platen[i] != 0) {
        v.z = -model.platen[i] * platen_velocity;  // top (+1) moves down, bottom up
        if (bonded) v.x = v.y = 0.0;
      }
      s.u[i] += dt * v;
    }
    s.platen_travel += dt * platen_velocity;  // as the platen spheres' u_z, bottom up
    if (rotations)
      for (std::size_t i = 0; i < ns; ++i) {
        s.omega[i] = keep * s.omega[i] + (gain * inv_inertia[i]) * s.moment[i];
      }

    if ((step + 1) % options.check_interval != 0) continue;
    // Blow-up: non-finite values or displacements far beyond anything the load can cause.
    double umax = 0;
    bool finite = true;
    for (std::size_t i = 0; i < ns; ++i) {
      const double a = std::abs(s.u[i].x) + std::abs(s.u[i].y) + std::abs(s.u[i].z);
      if (!std::isfinite(a)) finite = false;
      umax = std::max(umax, a);
    }
    if (!finite || umax > blowup_limit) {
      r.stable = false;
      r.unstable_step = step + 1;
      r.instability = !finite ? "non-finite displacement"
                              : "displacement grew beyond " +
                                    std::to_string(options.blowup_factor) + " x the imposed one";
      break;
    }
    r.unbalanced_ratio = unbalanced_force_ratio(model, s);
    const bool ramp_done = (step + 1) * dt >= r.ramp_time;
    long steps_left = -1;
    if (ramp_done && previous_ratio > r.unbalanced_ratio && r.unbalanced_ratio > 0) {
      const double rate =
          std::log(previous_ratio / r.unbalanced_ratio) / (step + 1 - previous_check);
      if (rate > 0) steps_left = long(std::log(r.unbalanced_ratio / options.tolerance) / rate);
    } else if (!ramp_done) {
      steps_left = long((r.ramp_time - (step + 1) * dt) / dt);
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
  r.ramp_finished = step * dt >= r.ramp_time;
  // Final force evaluation without moving (dt = 0): forces and stresses of the final state.
  if (r.stable && !r.interrupted) evaluate_bond_forces(model, s, 0.0);
  sync_previous_spring(model, s);
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.bond_steps_per_second =
      r.wall_seconds > 0 ? double(r.steps - first_step) * model.bonds.size() / r.wall_seconds : 0;
  return r;
}

}  // namespace demfem::dem
