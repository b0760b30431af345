// The bond kernel as it was before the law's parts became components (commit 82a0bad,
// dem/explicit_solver.cc: six runtime flags tested per bond), kept only so that bench_dem can
// time today's kernel against it in alternating rounds (bench/kernel_compare.py). Not used by
// the tool.
#include "bench/dem/legacy_kernel.h"

#include "dem/contact_law.h"

namespace demfem::dem {

void legacy_evaluate_bond_forces(const UcsModel& model, DemState& state, double dt,
                                 bool store_bond_forces) {
  const long ns = long(model.spheres()), nb = long(model.bonds.size());
  const bool poisson = model.options.law.poisson_term;
  const bool shear = model.options.law.shear_term;
  const bool rotations = model.options.law.rotations;
  const bool skin_terms = model.options.skin_extra_terms;
  const bool bounded = model.options.shear_clip == ShearClip::norm;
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

}  // namespace demfem::dem
