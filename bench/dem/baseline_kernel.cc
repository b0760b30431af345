// The bond kernel as it was before issue 19 (commit 2d9da25, dem/bond_kernel.cc and
// dem/law_components.h): a bond pass over the model's per-bond arrays in bond order, writing
// each bond's force and normal, then a sphere pass gathering them. Kept, with the law's parts it
// used, only so that bench_dem can time the tool's kernel against it in alternating rounds
// (bench/kernel_compare.py). Not used by the tool. The equations are the tool's own
// (dem/contact_law.h); only the loops and their data layout are frozen here.
#include "bench/dem/baseline_kernel.h"

#include "dem/contact_law.h"

namespace demfem::dem {

namespace {

struct BondState {
  Vec3 n;
  double indentation;
  double area, kn, kt, nu, G;
  SymTensor stress;
  Vec3 shear;
  Vec3 previous_shear;
};

inline Vec3 previous_spring_force(const BondState& b) {
  Vec3 previous = b.kt * b.previous_shear;
  previous -= dot(previous, b.n) * b.n;
  return previous;
}

struct SpringNormal {
  static double force(const BondState& b) { return b.kn * b.indentation; }
};

struct PoissonNormal {
  static double force(const BondState& b) {
    return normal_force(b.kn, b.indentation, poisson_force(b.area, b.nu, b.stress, b.n));
  }
};

struct SpringTangential {
  static Vec3 force(const BondState& b) { return b.kt * b.shear; }
};

struct StressShear {
  static Vec3 force(const BondState& b) {
    return shear_force(b.kt * b.shear, b.area, tangential_traction(b.stress, b.n),
                       previous_spring_force(b));
  }
};

struct ExtraTermsEverywhere {
  static bool applies(char /*skin_i*/, char /*skin_j*/) { return true; }
};

struct MeanSymmetrisation {
  using Sum = SymTensor;
  static void add(Sum& sum, double branch, Vec3 n, Vec3 force) {
    sum += branch * stress_contribution(n, force);
  }
  static SymTensor symmetric(const Sum& sum) { return sum; }
};

template <class Normal, class Tangential, class Extra>
void bond_pass(const UcsModel& model, DemState& state, BaselineScratch& scratch, double dt,
               bool store_bond_forces) {
  const long nb = long(model.bonds.size());
  const double nu = model.material.nu;
  const double G = shear_modulus(model.material.E, nu);
  const auto* bi = model.bonds.i.data();
  const auto* bj = model.bonds.j.data();
  scratch.bond_result.resize(std::size_t(nb));
  const bool store = store_bond_forces;

#pragma omp parallel for schedule(static)
  for (long b = 0; b < nb; ++b) {
    const int i = bi[b], j = bj[b];
    const Vec3 d = scratch.offset0[b] + state.u[j] - state.u[i];
    const double length = norm(d);
    BondState s;
    s.n = (1.0 / length) * d;
    s.indentation = model.bonds.initial_length[b] - length;
    s.area = model.area[b];
    s.kn = model.kn[b];
    s.kt = model.kt[b];
    s.nu = nu;
    s.G = G;
    s.stress = 0.5 * (state.stress[i] + state.stress[j]);
    const bool extra = Extra::applies(model.skin[i], model.skin[j]);

    const double fn = extra ? Normal::force(s) : SpringNormal::force(s);

    Vec3 dv = state.v[j] - state.v[i];
    s.previous_shear = state.shear_displacement[b];
    Vec3 shear = s.previous_shear;
    shear -= dot(shear, s.n) * s.n;
    shear += dt * (dv - dot(dv, s.n) * s.n);
    state.shear_displacement[b] = shear;
    s.shear = shear;
    const Vec3 ft = extra ? Tangential::force(s) : SpringTangential::force(s);

    if (store) {
      state.normal_force[b] = fn;
      state.tangential_force[b] = ft;
    }
    scratch.bond_result[b] = {ft - fn * s.n, s.n};
  }
}

template <class Symmetrisation>
void sphere_pass(const UcsModel& model, DemState& state, const BaselineScratch& scratch) {
  const long ns = long(model.spheres());
  const double beta = model.options.stress_relaxation;
#pragma omp parallel for schedule(static)
  for (long s = 0; s < ns; ++s) {
    Vec3 force{};
    typename Symmetrisation::Sum sum{};
    for (int k = model.sphere_bond_offset[s]; k < model.sphere_bond_offset[s + 1]; ++k) {
      const int entry = model.sphere_bonds[k];
      const int b = entry >= 0 ? entry : ~entry;
      const BaselineScratch::BondResult& r = scratch.bond_result[b];
      const double l = scratch.sphere_bond_branch[k];
      const double sign = entry >= 0 ? 1.0 : -1.0;
      force += sign * r.force;
      Symmetrisation::add(sum, l, r.normal, r.force);
    }
    for (int k = model.sphere_wall_offset[s]; k < model.sphere_wall_offset[s + 1]; ++k) {
      const WallBond& w = model.wall_bonds[std::size_t(k)];
      const Vec3 n = wall_normal(w.side);
      const double platen_uz = -double(w.side) * state.platen_travel;
      double fn = 0;
      const Vec3 f = wall_bond_force(w, model, state.u[s], platen_uz, state.stress[s], fn);
      state.wall_normal_force[std::size_t(k)] = fn;
      force += f;
      Symmetrisation::add(sum, w.gap, n, f);
    }
    state.force[s] = force;
    const SymTensor fresh = sphere_stress(model, std::size_t(s), Symmetrisation::symmetric(sum));
    state.stress[s] = beta == 1.0 ? fresh : beta * fresh + (1.0 - beta) * state.stress[s];
  }
}

}  // namespace

void baseline_evaluate_bond_forces(const UcsModel& model, DemState& state, BaselineScratch& scratch,
                                   double dt, bool store_bond_forces) {
  if (scratch.sphere_bond_branch.size() != model.sphere_bonds.size()) {
    // The model's per-entry branch array as it was (the model now packs it with the entries).
    scratch.sphere_bond_branch.resize(model.sphere_bonds.size());
    for (std::size_t k = 0; k < model.sphere_bonds.size(); ++k) {
      const int entry = model.sphere_bonds[k];
      scratch.sphere_bond_branch[k] =
          entry >= 0 ? model.branch_i[std::size_t(entry)] : model.branch_j[std::size_t(~entry)];
    }
  }
  if (scratch.offset0.size() != model.bonds.size()) {
    // The model's per-bond offsets as they were (the model now computes them where read).
    scratch.offset0.resize(model.bonds.size());
    for (std::size_t b = 0; b < model.bonds.size(); ++b) scratch.offset0[b] = model.offset0(b);
  }
  if (model.options.law.poisson_term)
    bond_pass<PoissonNormal, StressShear, ExtraTermsEverywhere>(model, state, scratch, dt,
                                                                store_bond_forces);
  else
    bond_pass<SpringNormal, SpringTangential, ExtraTermsEverywhere>(model, state, scratch, dt,
                                                                    store_bond_forces);
  sphere_pass<MeanSymmetrisation>(model, state, scratch);
  take_donor_stresses(model, state.stress);
}

}  // namespace demfem::dem
