#include "dem/bond_kernel.h"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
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

// Bonds are taken in blocks of this many: first the block's normals, then its forces.
constexpr long bond_block = 16;
// Spheres are finished in chunks of this many, each right after the bonds it owns.
constexpr long sphere_chunk = 1024;

// The bond's current unit normal n = d / |d|, d = X_j − X_i, from i to j, and its length |d|.
struct BondAxis {
  Vec3 n;
  double length;
};

inline BondAxis bond_axis(const BondRecord& r, const std::vector<Vec3>& u) {
  const Vec3 d = r.offset0 + u[std::size_t(r.j)] - u[std::size_t(r.i)];
  const double length = norm(d);
  return {(1.0 / length) * d, length};
}

// Scratch sized for the evaluation (it keeps its storage: no allocation per step) and, for the
// strain source, the displacement gradients.
template <class Tangential, class Rotation, class Dashpot>
void prepare(const UcsModel& model, DemState& state) {
  const std::size_t nb = model.bonds.size();
  if constexpr (Tangential::needs_gradients) displacement_gradients(model, state.u, state.gradient);
  state.bond_result.resize(nb);
  if constexpr (Dashpot::on) state.damping_force.resize(nb);
  if constexpr (Rotation::springs) state.bond_moment.resize(nb);
}

// The bonds b in [first, last) whose end j lies in [j_begin, j_end): each bond's force from its
// two spheres' state; every write is the bond's own. A block's square roots and divisions (its
// normals) come first: they do not depend on one another, so they overlap instead of each
// bond's force waiting on its own.
template <class Normal, class Tangential, class Extra, class Rotation, class Dashpot>
void bond_range(const UcsModel& model, DemState& state, double dt, bool store_bond_forces,
                long first_bond, long last_bond, int j_begin, int j_end) {
  const double nu = model.material.nu;
  const double G = shear_modulus(model.material.E, nu);
  const BondRecord* records = model.bond_records.data();
  const bool store = store_bond_forces || Rotation::on;  // the moments need the tangential forces
  for (long first = first_bond; first < last_bond; first += bond_block) {
    const long last = std::min(last_bond, first + bond_block);
    BondAxis axis[bond_block];
    for (long b = first; b < last; ++b) axis[b - first] = bond_axis(records[b], state.u);
    for (long b = first; b < last; ++b) {
      const BondRecord& r = records[b];
      const int i = r.i, j = r.j;
      if (j < j_begin || j >= j_end) continue;
      BondState s;
      s.n = axis[b - first].n;
      s.indentation = r.initial_length - axis[b - first].length;
      s.area = r.area;
      s.kn = r.kn;
      s.kt = r.kt;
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
}

// Spheres [first, last): each gathers its bonds in the fixed order of its bond list. Nothing is
// scattered, so the sums are the same, bit for bit, for any number of threads. l_i = li n,
// l_j = −lj n and F_j = −F_i: both ends add n ⊗ F_i scaled (Eq. 10), and both ends get the
// moment l n × F_t with their own l.
template <class Symmetrisation, class Rotation, class Dashpot>
void sphere_range(const UcsModel& model, DemState& state, long first, long last) {
  const double beta = model.options.stress_relaxation;
  for (long s = first; s < last; ++s) {
    Vec3 force{}, moment{};
    typename Symmetrisation::Sum sum{};
    for (int k = model.sphere_bond_offset[s]; k < model.sphere_bond_offset[s + 1]; ++k) {
      const SphereBondEnd& end = model.sphere_bond_ends[std::size_t(k)];
      const int b = end.bond;
      const double l = end.branch;           // |l| of this end
      const double sign = double(end.sign);  // the force on j is −F_i
      const DemState::BondResult& r = state.bond_result[std::size_t(b)];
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

using Prepare = void (*)(const UcsModel&, DemState&);
using BondRange = void (*)(const UcsModel&, DemState&, double, bool, long, long, int, int);
using SphereRange = void (*)(const UcsModel&, DemState&, long, long);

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
  k.bond_range = choose<SpringNormal, PoissonNormal>(normal_index(o), [&](auto normal) {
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
                    return BondRange(&bond_range<N, T, S, R, D>);
                  });
                });
          });
        });
  });
  k.sphere_range =
      choose<MeanSymmetrisation, MaxMagnitudeSymmetrisation>(symmetrisation, [&](auto sym) {
        using Y = typename decltype(sym)::type;
        k.symmetrisation = Y::name;
        return choose<NoRotation, FreeRotation, SpringRotation>(rotation_index(o), [&](auto rot) {
          using R = typename decltype(rot)::type;
          return choose<NoDashpot, BondDashpot>(dashpot, [&](auto damp) {
            using D = typename decltype(damp)::type;
            return SphereRange(&sphere_range<Y, R, D>);
          });
        });
      });
  k.prepare =
      choose<SpringTangential, StressShear, NormBoundedStressShear, ComponentClippedStressShear,
             StrainShear>(tangential_index(o), [&](auto tangential) {
        using T = typename decltype(tangential)::type;
        return choose<NoRotation, FreeRotation, SpringRotation>(rotation_index(o), [&](auto rot) {
          using R = typename decltype(rot)::type;
          return choose<NoDashpot, BondDashpot>(dashpot, [&](auto damp) {
            using D = typename decltype(damp)::type;
            return Prepare(&prepare<T, R, D>);
          });
        });
      });
  return k;
}

KernelSchedule kernel_schedule(const BondList& bonds, std::size_t spheres) {
  KernelSchedule k;
  const std::size_t nb = bonds.size();
  bool canonical = true;
  for (std::size_t b = 0; b < nb && canonical; ++b)
    canonical = bonds.i[b] < bonds.j[b] && (b == 0 || bonds.i[b - 1] <= bonds.i[b]);
  if (!canonical) return k;
  k.own_bond_offset.assign(spheres + 1, 0);
  for (std::size_t b = 0; b < nb; ++b) ++k.own_bond_offset[std::size_t(bonds.i[b]) + 1];
  for (std::size_t s = 0; s < spheres; ++s) k.own_bond_offset[s + 1] += k.own_bond_offset[s];
  // lowest_reaching[s] = min i over the bonds (i, j) with j >= s, as a suffix minimum.
  k.lowest_reaching.assign(spheres + 1, int(spheres));
  for (std::size_t b = 0; b < nb; ++b) {
    int& low = k.lowest_reaching[std::size_t(bonds.j[b])];
    low = std::min(low, int(bonds.i[b]));
  }
  for (std::size_t s = spheres; s-- > 0;)
    k.lowest_reaching[s] = std::min(k.lowest_reaching[s], k.lowest_reaching[s + 1]);
  return k;
}

void run_bond_kernel(const UcsModel& model, DemState& state, double dt, bool store_bond_forces) {
  const BondKernel& kernel = model.kernel;
  const KernelSchedule& schedule = model.schedule;
  const long ns = long(model.spheres()), nb = long(model.bonds.size());
  kernel.prepare(model, state);
  if (schedule.own_bond_offset.empty()) {
    // Bonds in no particular order: all the bonds, then all the spheres.
#pragma omp parallel
    {
#pragma omp for schedule(static)
      for (long first = 0; first < nb; first += sphere_chunk * 8)
        kernel.bond_range(model, state, dt, store_bond_forces, first,
                          std::min(nb, first + sphere_chunk * 8), 0, int(ns));
#pragma omp for schedule(static)
      for (long first = 0; first < ns; first += sphere_chunk)
        kernel.sphere_range(model, state, first, std::min(ns, first + sphere_chunk));
    }
    return;
  }
  const int* own = schedule.own_bond_offset.data();
#pragma omp parallel
  {
    int thread = 0, threads = 1;
#ifdef _OPENMP
    thread = omp_get_thread_num();
    threads = omp_get_num_threads();
#endif
    // This thread's spheres [begin, end), and the bonds they own (their end i is in it).
    const long begin = ns * thread / threads, end = ns * (thread + 1) / threads;
    // The bonds that reach past `end` first, while every stress is still the lagged one: their
    // end j belongs to a later thread, which reads them, and whose stresses they read.
    for (long s = std::max<long>(begin, schedule.lowest_reaching[std::size_t(end)]); s < end; ++s)
      kernel.bond_range(model, state, dt, store_bond_forces, own[s], own[s + 1], int(end), int(ns));
#pragma omp barrier
    // Then chunk by chunk, each chunk's own bonds and then its spheres: a sphere's bonds with a
    // lower end i were computed with an earlier chunk (or above), those with i = the sphere with
    // this one, and the bonds still to come read only stresses of later spheres.
    for (long first = begin; first < end; first += sphere_chunk) {
      const long last = std::min(end, first + sphere_chunk);
      kernel.bond_range(model, state, dt, store_bond_forces, own[first], own[last], 0, int(end));
      kernel.sphere_range(model, state, first, last);
    }
  }
}

}  // namespace demfem::dem
