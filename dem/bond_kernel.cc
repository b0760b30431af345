#include "dem/bond_kernel.h"

#include <stdexcept>
#include <tuple>
#include <type_traits>

#include "dem/explicit_solver.h"
#include "dem/law_components.h"

namespace demfem::dem {

Vec3 StrainShear::force(const BondState& b) {
  return b.kt * b.shear + strain_shear_correction(*b.gradient_i, *b.gradient_j, b.n, b.area, b.G);
}

namespace {

// ---- Rotational degrees of freedom -------------------------------------------------------------

// Translations only: the contact point moves with the centres.
struct NoRotation {
  static constexpr const char* name = "off";
  static constexpr bool on = false, springs = false;
};

// Rotations: the contact-point velocity has the ω × l terms, tangential forces make moments.
struct FreeRotation {
  static constexpr const char* name = "free";
  static constexpr bool on = true, springs = false;
};

// Rotations resisted by bending and torsion springs on every bond (the authors' code).
struct SpringRotation {
  static constexpr const char* name = "springs";
  static constexpr bool on = true, springs = true;
};

// ---- Bond dashpot -------------------------------------------------------------------------------

struct NoDashpot {
  static constexpr const char* name = "off";
  static constexpr bool on = false;
};

// A viscous dashpot on every bond, c = 2 γ √(m k) in each direction (the authors' code). Its force
// enters the spheres' net forces, not their stress (Eq. 10 sums the elastic forces).
struct BondDashpot {
  static constexpr const char* name = "dashpot";
  static constexpr bool on = true;
};

// ---- The two passes ----------------------------------------------------------------------------

template <class Normal, class Tangential, class Extra, class Rotation, class Dashpot>
void bond_pass(const UcsModel& model, DemState& state, double dt, bool store_bond_forces) {
  const long nb = long(model.bonds.size());
  if constexpr (Tangential::needs_gradients) displacement_gradients(model, state.u, state.gradient);
  const double nu = model.material.nu;
  const double G = shear_modulus(model.material.E, nu);
  const auto* bi = model.bonds.i.data();
  const auto* bj = model.bonds.j.data();
  state.bond_result.resize(std::size_t(nb));  // keeps its storage: no allocation per step
  if constexpr (Dashpot::on) state.damping_force.resize(std::size_t(nb));
  if constexpr (Rotation::springs) state.bond_moment.resize(std::size_t(nb));
  const bool store = store_bond_forces || Rotation::on;  // the moments need the tangential forces

  // Each bond's force from its two spheres' state; every write is the bond's own, so the pass
  // runs in parallel without races.
#pragma omp parallel for schedule(static)
  for (long b = 0; b < nb; ++b) {
    const int i = bi[b], j = bj[b];
    const Vec3 d = model.offset0[b] + state.u[j] - state.u[i];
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

    // Relative velocity of the contact point (j relative to i).
    Vec3 dv = state.v[j] - state.v[i];
    if constexpr (Rotation::on) {
      const double li = model.branch_i[b], lj = model.branch_j[b];
      dv += cross(state.omega[j], -lj * s.n) - cross(state.omega[i], li * s.n);
    }
    s.previous_shear = state.shear_displacement[b];
    Vec3 shear = s.previous_shear;
    shear -= dot(shear, s.n) * s.n;  // keep δ_t in the rotating tangent plane
    shear += dt * (dv - dot(dv, s.n) * s.n);
    state.shear_displacement[b] = shear;
    s.shear = shear;
    if constexpr (Tangential::needs_gradients) {
      s.gradient_i = &state.gradient[std::size_t(i)];
      s.gradient_j = &state.gradient[std::size_t(j)];
    }
    const Vec3 ft = extra ? Tangential::force(s) : SpringTangential::force(s);

    if (store) {
      state.normal_force[b] = fn;
      state.tangential_force[b] = ft;
    }
    state.bond_result[b] = {ft - fn * s.n, s.n};  // force on i (−this on j), current normal
    if constexpr (Dashpot::on) {
      // On i, against the relative velocity of i with respect to j.
      const double dvn = dot(dv, s.n);
      state.damping_force[b] =
          model.dashpot_normal[b] * dvn * s.n + model.dashpot_tangential[b] * (dv - dvn * s.n);
    }
    if constexpr (Rotation::springs) {
      // Relative rotation of j with respect to i, accumulated; split into torsion (along n)
      // and bending (across n), each resisted by its spring. The moment on i (−this on j).
      const Vec3 spin = state.omega[j] - state.omega[i];
      Vec3& theta = state.bond_rotation[b];
      theta += dt * spin;
      const Vec3 torsion = dot(theta, s.n) * s.n;
      state.bond_moment[b] =
          model.bending_stiffness[b] * (theta - torsion) + model.torsion_stiffness[b] * torsion;
      if constexpr (Dashpot::on) {
        const Vec3 twist = dot(spin, s.n) * s.n;
        state.bond_moment[b] +=
            model.dashpot_bending[b] * (spin - twist) + model.dashpot_torsion[b] * twist;
      }
    }
  }
}

template <class Symmetrisation, class Rotation, class Dashpot>
void sphere_pass(const UcsModel& model, DemState& state) {
  const long ns = long(model.spheres());
  // Each sphere gathers its bonds in the fixed order of its bond list. Nothing is scattered, so
  // the sums are the same, bit for bit, for any number of threads. l_i = li n, l_j = −lj n and
  // F_j = −F_i: both ends add n ⊗ F_i scaled (Eq. 10), and both ends get the moment l n × F_t
  // with their own l.
  const double beta = model.options.stress_relaxation;
#pragma omp parallel for schedule(static)
  for (long s = 0; s < ns; ++s) {
    Vec3 force{}, moment{};
    typename Symmetrisation::Sum sum{};
    for (int k = model.sphere_bond_offset[s]; k < model.sphere_bond_offset[s + 1]; ++k) {
      const int entry = model.sphere_bonds[k];
      const int b = entry >= 0 ? entry : ~entry;
      const DemState::BondResult& r = state.bond_result[b];
      const double l = model.sphere_bond_branch[k];  // |l| of this end
      const double sign = entry >= 0 ? 1.0 : -1.0;   // the force on j is −F_i
      force += sign * r.force;
      if constexpr (Dashpot::on) force += sign * state.damping_force[b];
      Symmetrisation::add(sum, l, r.normal, r.force);
      if constexpr (Rotation::on) moment += l * cross(r.normal, state.tangential_force[b]);
      if constexpr (Rotation::springs) moment += sign * state.bond_moment[b];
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
      Symmetrisation::add(sum, w.gap, n, f);
      if constexpr (Rotation::on) moment += w.gap * cross(n, f);  // n × n = 0
    }
    state.force[s] = force;
    if constexpr (Rotation::on) state.moment[s] = moment;
    // The lagged stress that feeds the next evaluation (Eqs. 6, 18), optionally relaxed: a
    // fraction β of the new value (β = 1 is the paper's scheme). The static answer is the same.
    const SymTensor fresh = sphere_stress(model, std::size_t(s), Symmetrisation::symmetric(sum));
    state.stress[s] = beta == 1.0 ? fresh : beta * fresh + (1.0 - beta) * state.stress[s];
  }
}

// ---- Choosing one instance per run --------------------------------------------------------------

template <class T>
struct Tag {
  using type = T;
};

// Calls f(Tag<T>{}) for the T among Ts at `index` (the enum's value) and returns its result.
template <class... Ts, class F>
auto choose(int index, F&& f) {
  using Result = decltype(f(Tag<std::tuple_element_t<0, std::tuple<Ts...>>>{}));
  Result result{};
  int k = 0;
  bool found = false;
  ((k++ == index ? (result = f(Tag<Ts>{}), found = true) : false), ...);
  if (!found) throw std::invalid_argument("unknown law component");
  return result;
}

using BondPass = void (*)(const UcsModel&, DemState&, double, bool);
using SpherePass = void (*)(const UcsModel&, DemState&);

int normal_index(const ModelOptions& o) {
  return o.law.poisson_term ? 1 : 0;
}

int tangential_index(const ModelOptions& o) {
  if (!o.law.shear_term) return 0;
  if (o.shear_source == ModelOptions::ShearSource::strain) return 4;
  switch (o.shear_clip) {
    case ShearClip::none:
      return 1;
    case ShearClip::norm:
      return 2;
    case ShearClip::component:
      return 3;
  }
  return 1;
}

int rotation_index(const ModelOptions& o) {
  return !o.law.rotations ? 0 : o.rotational_spring_factor > 0 ? 2 : 1;
}

}  // namespace

BondKernel resolve_bond_kernel(const ModelOptions& o) {
  if (o.shear_source == ModelOptions::ShearSource::strain && o.shear_clip != ShearClip::none)
    throw std::invalid_argument("a shear clip bounds the stress source's correction only");
  if (o.rotational_spring_factor > 0 && !o.law.rotations)
    throw std::invalid_argument("rotational springs need rotational degrees of freedom");
  BondKernel k;
  const int extra = o.skin_extra_terms ? 0 : 1, dashpot = o.bond_damping_ratio > 0 ? 1 : 0;
  const int symmetrisation = o.symmetrisation == Symmetrisation::max_magnitude ? 1 : 0;
  // Each level picks one component and records its name; the innermost returns the instance.
  k.bond_pass = choose<SpringNormal, PoissonNormal>(normal_index(o), [&](auto normal) {
    using N = typename decltype(normal)::type;
    k.normal = N::name;
    return choose<SpringTangential, StressShear, NormBoundedStressShear,
                  ComponentClippedStressShear, StrainShear>(
        tangential_index(o), [&](auto tangential) {
          using T = typename decltype(tangential)::type;
          k.tangential = T::name;
          return choose<ExtraTermsEverywhere, ExtraTermsOffSkin>(extra, [&](auto skin) {
            using S = typename decltype(skin)::type;
            k.skin_terms = S::name;
            return choose<NoRotation, FreeRotation, SpringRotation>(
                rotation_index(o), [&](auto rot) {
                  using R = typename decltype(rot)::type;
                  k.rotation = R::name;
                  return choose<NoDashpot, BondDashpot>(dashpot, [&](auto damp) {
                    using D = typename decltype(damp)::type;
                    k.dashpot = D::name;
                    return BondPass(&bond_pass<N, T, S, R, D>);
                  });
                });
          });
        });
  });
  k.sphere_pass =
      choose<MeanSymmetrisation, MaxMagnitudeSymmetrisation>(symmetrisation, [&](auto sym) {
        using Y = typename decltype(sym)::type;
        k.symmetrisation = Y::name;
        return choose<NoRotation, FreeRotation, SpringRotation>(rotation_index(o), [&](auto rot) {
          using R = typename decltype(rot)::type;
          return choose<NoDashpot, BondDashpot>(dashpot, [&](auto damp) {
            using D = typename decltype(damp)::type;
            return SpherePass(&sphere_pass<Y, R, D>);
          });
        });
      });
  return k;
}

}  // namespace demfem::dem
