// The bond kernel of main at the start of issue 19's item 3 (commit be3c061, dem/bond_kernel.cc):
// packed records, per-sphere bond ends, blocks of 16 bonds with their normals first, the chunked
// schedule; scalar arithmetic. Frozen, for the two laws kernel_ab times, only so that kernel_ab
// can time the tool's kernel against it in alternating rounds. Not used by the tool.
#include "bench/dem/chunked_kernel.h"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>

#include "dem/law_components.h"

namespace demfem::dem {

namespace frozen_chunked {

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

// The kernel's entry points as they were frozen (dem/bond_kernel.h's BondKernel has since lost
// the bond pass's range of ends j).
struct ChunkedKernel {
  void (*prepare)(const UcsModel&, DemState&) = nullptr;
  void (*bond_range)(const UcsModel&, DemState&, double dt, bool store_bond_forces, long first,
                     long last, int j_begin, int j_end) = nullptr;
  void (*sphere_range)(const UcsModel&, DemState&, long first, long last) = nullptr;
};

}  // namespace

void run(const UcsModel& model, DemState& state, double dt, bool store_bond_forces) {
  ChunkedKernel kernel;
  const bool improved = model.options.law.poisson_term;
  kernel.prepare = &prepare<StressShear, NoRotation, NoDashpot>;
  kernel.bond_range =
      improved
          ? &bond_range<PoissonNormal, StressShear, ExtraTermsEverywhere, NoRotation, NoDashpot>
          : &bond_range<SpringNormal, SpringTangential, ExtraTermsEverywhere, NoRotation,
                        NoDashpot>;
  kernel.sphere_range = &sphere_range<MeanSymmetrisation, NoRotation, NoDashpot>;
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

}  // namespace frozen_chunked

void chunked_evaluate_bond_forces(const UcsModel& model, DemState& state, double dt,
                                  bool store_bond_forces) {
  frozen_chunked::run(model, state, dt, store_bond_forces);
  take_donor_stresses(model, state.stress);
}

}  // namespace demfem::dem
