#include "dem/bond_kernel.h"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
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

// Bonds are taken in blocks of this many, one SIMD lane each (BlockLanes).
constexpr long bond_block = 16;
// Spheres are finished in chunks of this many, each right after the bonds it owns.
constexpr long sphere_chunk = 1024;

// The bond's current unit normal n = d / |d|, d = X_j − X_i, from i to j, and its length |d|.
struct BondAxis {
  Vec3 n;
  double length;
};

inline BondAxis bond_axis(Vec3 d) {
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

// ---- A block of bonds, lane by lane ------------------------------------------------------------

// A block's values as structure of arrays, one lane per bond, so that the law's arithmetic runs
// across the lanes in SIMD registers (IEEE +, −, ×, ÷ and √ give the same bits in a lane as in
// a scalar register; the file is built with -ffp-contract=off, so nothing becomes an FMA).
struct LaneVec3 {
  alignas(64) double x[bond_block], y[bond_block], z[bond_block];
};
struct LaneSymTensor {
  alignas(64) double xx[bond_block], yy[bond_block], zz[bond_block];
  alignas(64) double yz[bond_block], xz[bond_block], xy[bond_block];
};

inline Vec3 lane(const LaneVec3& a, long k) {
  return {a.x[k], a.y[k], a.z[k]};
}
inline void set_lane(LaneVec3& a, long k, Vec3 v) {
  a.x[k] = v.x;
  a.y[k] = v.y;
  a.z[k] = v.z;
}
inline SymTensor lane(const LaneSymTensor& a, long k) {
  return {a.xx[k], a.yy[k], a.zz[k], a.yz[k], a.xz[k], a.xy[k]};
}
inline void set_lane(LaneSymTensor& a, long k, const SymTensor& t) {
  a.xx[k] = t.xx;
  a.yy[k] = t.yy;
  a.zz[k] = t.zz;
  a.yz[k] = t.yz;
  a.xz[k] = t.xz;
  a.xy[k] = t.xy;
}
// a where `mask` has all its bits set, b where it has none: a select in the values' bits, which
// stays in the lanes (a ?: of computed doubles would be a branch, since under the default
// -ftrapping-math the compiler may not compute the side not taken).
inline double select(std::uint64_t mask, double a, double b) {
  std::uint64_t bits_a, bits_b;
  std::memcpy(&bits_a, &a, sizeof a);
  std::memcpy(&bits_b, &b, sizeof b);
  const std::uint64_t bits = (bits_a & mask) | (bits_b & ~mask);
  double picked;
  std::memcpy(&picked, &bits, sizeof picked);
  return picked;
}
inline Vec3 select(std::uint64_t mask, Vec3 a, Vec3 b) {
  return {select(mask, a.x, b.x), select(mask, a.y, b.y), select(mask, a.z, b.z)};
}

// The loops over a block's lanes vectorise only with the bodies inlined into them, which the
// many instances of bond_range would otherwise make GCC's inliner give up on: the lanes'
// functions are always inlined.

// Whether the law has a term beyond the springs (then it reads the lagged stress, or the
// gradients, and whether the bond gets it).
template <class Normal, class Tangential>
constexpr bool has_extra_terms =
    !(std::is_same_v<Normal, SpringNormal> && std::is_same_v<Tangential, SpringTangential>);

// Whether each bond needs its own mask of where the extra terms apply (not if they apply to all).
template <class Extra>
constexpr bool extra_terms_by_bond = !std::is_same_v<Extra, ExtraTermsEverywhere>;

// What a block's bonds read from their two spheres (the only values not in bond order), lane by
// lane; the rest they read from their records in place.
struct BlockLanes {
  LaneVec3 d;            // X_j − X_i
  LaneVec3 dv;           // v_j − v_i; with rotations, of the contact point (set by lane_force)
  LaneSymTensor stress;  // the bond's lagged stress: the mean of its two spheres' tensors
  LaneVec3 omega_i, omega_j;
  alignas(64) double branch_i[bond_block], branch_j[bond_block];
  alignas(64) std::uint64_t extra[bond_block];  // all bits set: the law's extra terms apply
  const std::array<double, 9>* gradient_i[bond_block];
  const std::array<double, 9>* gradient_j[bond_block];
  // The bonds' current normals and lengths (lane_axes), and the forces lane_force leaves for
  // the bond's stored forces.
  LaneVec3 n;
  alignas(64) double length[bond_block];
  LaneVec3 tangential_force;
  alignas(64) double normal_force[bond_block];
};

// Lane k takes bond b: its two spheres' state. An idle lane (none past a short block's end)
// reads nothing: it gets a unit bond between spheres at rest, without stress, whose results are
// not used.
template <class Normal, class Tangential, class Extra, class Rotation>
[[gnu::always_inline]] inline void gather_lane(const UcsModel& model, const DemState& state,
                                               BlockLanes& lanes, long k, long b, bool active) {
  static const std::array<double, 9> no_gradient{};
  if (!active) {
    set_lane(lanes.d, k, {1.0, 0.0, 0.0});
    set_lane(lanes.dv, k, {});
    set_lane(lanes.stress, k, {});
    lanes.extra[k] = 0;
    lanes.gradient_i[k] = lanes.gradient_j[k] = &no_gradient;
    if constexpr (Rotation::on) {
      set_lane(lanes.omega_i, k, {});
      set_lane(lanes.omega_j, k, {});
      lanes.branch_i[k] = lanes.branch_j[k] = 0.0;
    }
    return;
  }
  const BondRecord& r = model.bond_records[std::size_t(b)];
  const std::size_t i = std::size_t(r.i), j = std::size_t(r.j);
  set_lane(lanes.d, k, r.offset0 + state.u[j] - state.u[i]);
  set_lane(lanes.dv, k, state.v[j] - state.v[i]);
  if constexpr (has_extra_terms<Normal, Tangential>) {
    set_lane(lanes.stress, k, 0.5 * (state.stress[i] + state.stress[j]));
    if constexpr (extra_terms_by_bond<Extra>)
      lanes.extra[k] = Extra::applies(model.skin[i], model.skin[j]) ? ~std::uint64_t(0) : 0;
  }
  if constexpr (Tangential::needs_gradients) {
    lanes.gradient_i[k] = &state.gradient[i];
    lanes.gradient_j[k] = &state.gradient[j];
  }
  if constexpr (Rotation::on) {
    set_lane(lanes.omega_i, k, state.omega[i]);
    set_lane(lanes.omega_j, k, state.omega[j]);
    lanes.branch_i[k] = model.branch_i[std::size_t(b)];
    lanes.branch_j[k] = model.branch_j[std::size_t(b)];
  }
}

// Every lane's normal and length, before any force: the block's square roots and divisions do
// not depend on one another, so they overlap instead of each force waiting on its own.
[[gnu::always_inline]] inline void lane_axes(BlockLanes& lanes) {
  for (long k = 0; k < bond_block; ++k) {
    const BondAxis axis = bond_axis(lane(lanes.d, k));
    set_lane(lanes.n, k, axis.n);
    lanes.length[k] = axis.length;
  }
}

// Lane k's bond (record r): its δ_t (read and written in place), its force on i and its
// normal (`result`), with no branch: both laws are evaluated and the lane's own is selected, so
// that a loop over the lanes runs across them.
template <class Normal, class Tangential, class Extra, class Rotation>
[[gnu::always_inline]] inline void lane_force(BlockLanes& lanes, long k, const BondRecord& r,
                                              Vec3& shear_displacement,
                                              DemState::BondResult& result, double nu, double G,
                                              double dt) {
  BondState s;
  s.n = lane(lanes.n, k);
  s.indentation = r.initial_length - lanes.length[k];
  s.area = r.area;
  s.kn = r.kn;
  s.kt = r.kt;
  s.nu = nu;
  s.G = G;
  constexpr bool extra_terms = has_extra_terms<Normal, Tangential>;
  if constexpr (extra_terms) s.stress = lane(lanes.stress, k);
  const std::uint64_t extra = !extra_terms                  ? 0
                              : !extra_terms_by_bond<Extra> ? ~std::uint64_t(0)
                                                            : lanes.extra[k];
  const double fn = select(extra, Normal::force(s), SpringNormal::force(s));

  // Relative velocity of the contact point (j relative to i).
  Vec3 dv = lane(lanes.dv, k);
  if constexpr (Rotation::on) {
    const double li = lanes.branch_i[k], lj = lanes.branch_j[k];
    dv += cross(lane(lanes.omega_j, k), -lj * s.n) - cross(lane(lanes.omega_i, k), li * s.n);
    set_lane(lanes.dv, k, dv);
  }
  s.previous_shear = shear_displacement;
  Vec3 shear = s.previous_shear;
  shear -= dot(shear, s.n) * s.n;  // keep δ_t in the rotating tangent plane
  shear += dt * (dv - dot(dv, s.n) * s.n);
  s.shear = shear;
  if constexpr (Tangential::needs_gradients) {
    s.gradient_i = lanes.gradient_i[k];
    s.gradient_j = lanes.gradient_j[k];
  }
  const Vec3 ft = select(extra, Tangential::force(s), SpringTangential::force(s));

  shear_displacement = shear;
  result = {ft - fn * s.n, s.n};  // force on i (−this on j), current normal
  set_lane(lanes.tangential_force, k, ft);
  lanes.normal_force[k] = fn;
}

// What bond b (lane k) stores besides its force: the forces themselves, the dashpot's force and
// the rotational springs' moment.
template <class Rotation, class Dashpot>
void finish_bond(const UcsModel& model, DemState& state, const BlockLanes& lanes, long k, long b,
                 double dt, bool store) {
  const std::size_t bond = std::size_t(b);
  const Vec3 n = state.bond_result[bond].normal;
  if (store) {
    state.normal_force[bond] = lanes.normal_force[k];
    state.tangential_force[bond] = lane(lanes.tangential_force, k);
  }
  if constexpr (Dashpot::on) {
    // On i, against the relative velocity of i with respect to j.
    const Vec3 dv = lane(lanes.dv, k);
    const double dvn = dot(dv, n);
    state.damping_force[bond] =
        model.dashpot_normal[bond] * dvn * n + model.dashpot_tangential[bond] * (dv - dvn * n);
  }
  if constexpr (Rotation::springs) {
    // Relative rotation of j with respect to i, accumulated; split into torsion (along n) and
    // bending (across n), each resisted by its spring. The moment on i (−this on j).
    const Vec3 spin = lane(lanes.omega_j, k) - lane(lanes.omega_i, k);
    Vec3& theta = state.bond_rotation[bond];
    theta += dt * spin;
    const Vec3 torsion = dot(theta, n) * n;
    Vec3& moment = state.bond_moment[bond];
    moment =
        model.bending_stiffness[bond] * (theta - torsion) + model.torsion_stiffness[bond] * torsion;
    if constexpr (Dashpot::on) {
      const Vec3 twist = dot(spin, n) * n;
      moment += model.dashpot_bending[bond] * (spin - twist) + model.dashpot_torsion[bond] * twist;
    }
  }
}

// The bonds b in [first, last): each bond's force from its two spheres' state; every write is
// the bond's own. Block by block: gather what the block's bonds read from their spheres, then
// compute all sixteen lanes in one loop (a short block, bond by bond).
template <class Normal, class Tangential, class Extra, class Rotation, class Dashpot>
[[gnu::always_inline]] inline void bond_range_in_lanes(const UcsModel& model, DemState& state,
                                                       double dt, bool store_bond_forces,
                                                       long first_bond, long last_bond) {
  const double nu = model.material.nu;
  const double G = shear_modulus(model.material.E, nu);
  const bool store = store_bond_forces || Rotation::on;  // the moments need the tangential forces
  const bool finish = store || Dashpot::on || Rotation::springs;
  BlockLanes lanes;
  for (long first = first_bond; first < last_bond; first += bond_block) {
    const long count = std::min(bond_block, last_bond - first);
    const BondRecord* __restrict records = model.bond_records.data() + first;
    Vec3* __restrict shear = state.shear_displacement.data() + first;
    DemState::BondResult* __restrict results = state.bond_result.data() + first;
    for (long k = 0; k < bond_block; ++k)  // a short block's last lanes are idle
      gather_lane<Normal, Tangential, Extra, Rotation>(model, state, lanes, k, first + k,
                                                       k < count);
    lane_axes(lanes);
    if (count == bond_block) {
      for (long k = 0; k < bond_block; ++k)
        lane_force<Normal, Tangential, Extra, Rotation>(lanes, k, records[k], shear[k], results[k],
                                                        nu, G, dt);
    } else {
      for (long k = 0; k < count; ++k)
        lane_force<Normal, Tangential, Extra, Rotation>(lanes, k, records[k], shear[k], results[k],
                                                        nu, G, dt);
    }
    if (finish)
      for (long k = 0; k < count; ++k)
        finish_bond<Rotation, Dashpot>(model, state, lanes, k, first + k, dt, store);
  }
}

// bond_range_in_lanes for any x86-64 (SSE2: two lanes a register) and, on a processor that has
// them, with AVX2's four. Both give the same bits: AVX2 brings no FMA (and the file is built
// with -ffp-contract=off), and the lanes' operations are IEEE's in either.
template <class Normal, class Tangential, class Extra, class Rotation, class Dashpot>
void bond_range(const UcsModel& model, DemState& state, double dt, bool store_bond_forces,
                long first_bond, long last_bond) {
  bond_range_in_lanes<Normal, Tangential, Extra, Rotation, Dashpot>(
      model, state, dt, store_bond_forces, first_bond, last_bond);
}

// An AVX2 instance only where the compiler can target it (x86); elsewhere the portable lanes.
#if defined(__x86_64__) || defined(__i386__)
#define DEMFEM_KERNEL_AVX2 1
#else
#define DEMFEM_KERNEL_AVX2 0
#endif

#if DEMFEM_KERNEL_AVX2
template <class Normal, class Tangential, class Extra, class Rotation, class Dashpot>
[[gnu::target("avx2")]] void bond_range_avx2(const UcsModel& model, DemState& state, double dt,
                                             bool store_bond_forces, long first_bond,
                                             long last_bond) {
  bond_range_in_lanes<Normal, Tangential, Extra, Rotation, Dashpot>(
      model, state, dt, store_bond_forces, first_bond, last_bond);
}
#endif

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
using BondRange = void (*)(const UcsModel&, DemState&, double, bool, long, long);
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

bool processor_has_avx2() {
#if DEMFEM_KERNEL_AVX2
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

// The tangential components whose lanes vectorise (the others branch per bond or call out):
// only they get an AVX2 instance.
template <class Tangential>
constexpr bool vectorises_in_lanes =
    std::is_same_v<Tangential, SpringTangential> || std::is_same_v<Tangential, StressShear>;

}  // namespace

BondKernel resolve_bond_kernel(const ModelOptions& o, bool allow_avx2) {
  if (o.shear_source == ModelOptions::ShearSource::strain && o.shear_clip != ShearClip::none)
    throw std::invalid_argument("a shear clip bounds the stress source's correction only");
  if (o.rotational_spring_factor > 0 && !o.law.rotations)
    throw std::invalid_argument("rotational springs need rotational degrees of freedom");
  BondKernel k;
  [[maybe_unused]] const bool avx2 = allow_avx2 && processor_has_avx2();
  k.lanes = DEMFEM_KERNEL_AVX2 ? "sse2" : "portable";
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
#if DEMFEM_KERNEL_AVX2
                    if constexpr (vectorises_in_lanes<T>) {
                      if (avx2) {
                        k.lanes = "avx2";
                        return BondRange(&bond_range_avx2<N, T, S, R, D>);
                      }
                    }
#endif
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

namespace {

// How the spheres are split among the threads of one evaluation, in contiguous parts.
class ThreadParts {
 public:
  ThreadParts(const UcsModel& model, int threads)
      : own_(model.schedule.own_bond_offset.data()),
        lowest_reaching_(model.schedule.lowest_reaching.data()),
        spheres_(long(model.spheres())),
        threads_(threads) {}

  // The first sphere of part t: equal counts of spheres. (Weighing a bond's force against its
  // ends' sums to balance the bottom face's owned bonds measured the same, within the noise.)
  long begin(int t) const { return spheres_ * t / threads_; }
  long end(int t) const { return begin(t + 1); }

  // The first sphere of part t whose bonds may reach a later part.
  long reaching_begin(int t) const { return std::max<long>(begin(t), lowest_reaching_[end(t)]); }

  // The sphere where part t's inner bonds (both ends in the part) computed before the barrier
  // end: as many bonds as the most any part owns on its reaching spheres, less its own.
  long early_inner_end(int t) const {
    long most = 0;
    for (int u = 0; u < threads_; ++u) most = std::max(most, reaching_bonds(u));
    const long budget = most - reaching_bonds(t);
    return long(
        std::lower_bound(own_ + begin(t), own_ + reaching_begin(t), own_[begin(t)] + budget) -
        own_);
  }

 private:
  long reaching_bonds(int t) const { return long(own_[end(t)] - own_[reaching_begin(t)]); }

  const int* own_;
  const int* lowest_reaching_;
  long spheres_;
  int threads_;
};

}  // namespace

void run_bond_kernel(const UcsModel& model, DemState& state, double dt, bool store_bond_forces) {
  const BondKernel& kernel = model.kernel;
  const KernelSchedule& schedule = model.schedule;
  const long ns = long(model.spheres()), nb = long(model.bonds.size());
  if (model.bond_records.size() != std::size_t(nb) ||
      model.sphere_bond_ends.size() != 2 * std::size_t(nb))
    throw std::logic_error(
        "the bond kernel needs the model's kernel data (ModelOptions::kernel_data)");
  kernel.prepare(model, state);
  if (schedule.own_bond_offset.empty()) {
    // Bonds in no particular order: all the bonds, then all the spheres.
#pragma omp parallel
    {
#pragma omp for schedule(static)
      for (long first = 0; first < nb; first += sphere_chunk * 8)
        kernel.bond_range(model, state, dt, store_bond_forces, first,
                          std::min(nb, first + sphere_chunk * 8));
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
    const ThreadParts parts(model, threads);
    const long begin = parts.begin(thread), end = parts.end(thread);
    // First the bonds of the spheres whose bonds may reach past `end`, while every stress is
    // still the lagged one: a reaching bond's end j belongs to a later thread, which reads it,
    // and whose stresses it reads. All their bonds, in one pass of full lanes: taking the
    // reaching ones alone left this pass and the chunk's later one with part-filled blocks.
    const long reaching = parts.reaching_begin(thread);
    kernel.bond_range(model, state, dt, store_bond_forces, own[reaching], own[end]);
    // Until every thread has done that, the others compute the bonds of their first spheres, as
    // many as the thread with the most reaching bonds has more than this one: the last thread
    // has none, and would otherwise wait a plane of bonds at the barrier. They read only this
    // thread's spheres, which nobody updates before the barrier, so the bits are the same.
    const long early = parts.early_inner_end(thread);
    kernel.bond_range(model, state, dt, store_bond_forces, own[begin], own[early]);
#pragma omp barrier
    // Then chunk by chunk, each chunk's own bonds not yet done and then its spheres: a sphere's
    // bonds with a lower end i were computed with an earlier chunk (or above), those with i =
    // the sphere with this one, and the bonds still to come read only stresses of later spheres.
    for (long first = begin; first < end; first += sphere_chunk) {
      const long last = std::min(end, first + sphere_chunk);
      if (const long from = std::max(first, early), to = std::min(last, reaching); from < to)
        kernel.bond_range(model, state, dt, store_bond_forces, own[from], own[to]);
      kernel.sphere_range(model, state, first, last);
    }
  }
}

}  // namespace demfem::dem
