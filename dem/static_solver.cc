#include "dem/static_solver.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#ifdef DEMFEM_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>

#include "dem/arnoldi.h"
#include "dem/contact_law.h"
#include "dem/law_components.h"
#include "dem/ml_solver.h"
#include "dem/multigrid.h"

namespace demfem::dem {

namespace {

using Clock = std::chrono::steady_clock;
using Vector = Eigen::VectorXd;
#ifdef DEMFEM_HAVE_CHOLMOD
using SpringFactor = Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower>;
#else
using SpringFactor = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>;
#endif

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The bond network linearised about the reference configuration (small strain): fixed normals,
// forces linear in the displacements and in the lagged stress.
class LinearNetwork {
 public:
  LinearNetwork(const UcsModel& model, double strain) : model_(model) {
    const std::size_t ns = model.spheres(), nb = model.bonds.size();
    if (model.sphere_bond_offset.size() != ns + 1 || model.sphere_bonds.size() != 2 * nb)
      throw std::invalid_argument(
          "the static solver needs the model's sphere bond lists (index_sphere_bonds)");
    const bool bonded = model.options.platens == Platens::bonded;
    const double travel = 0.5 * strain * model.platen_gap;
    dof_.assign(3 * ns, -1);
    std::vector<char> fixed(3 * ns, 0);
    for (std::size_t i = 0; i < ns; ++i) {
      if (model.platen[i] == 0) continue;
      fixed[3 * i + 2] = 1;
      if (bonded) fixed[3 * i] = fixed[3 * i + 1] = 1;
    }
    travel_ = travel;
    if (!bonded) pin_rigid_modes(fixed);
    long n = 0;
    for (std::size_t d = 0; d < 3 * ns; ++d)
      if (!fixed[d]) dof_[d] = n++;
    free_count_ = n;
  }

  long free_count() const { return free_count_; }
  // The bond's fixed normal, computed where it is read: stored, it would take 24 bytes a bond
  // (166 MB at 10^6 spheres) for one multiplication saved.
  Vec3 normal(std::size_t bond) const {
    return (1.0 / model_.bonds.initial_length[bond]) * model_.offset0(bond);
  }
  long dof(std::size_t sphere, int component) const { return dof_[3 * sphere + component]; }
  // A supported component's prescribed displacement: the platens' z, the top (+1) moving down
  // and the bottom up; zero elsewhere (the pins, bonded platens' x and y).
  double prescribed(std::size_t sphere, int component) const {
    const int side = model_.platen[sphere];
    return component == 2 && side != 0 ? -side * travel_ : 0.0;
  }

  // Full displacement field: the free values (in metres) plus the prescribed platen motion, or
  // zero on the supports (`with_supports` false: the linear part of the map).
  std::vector<Vec3> displacements(const Vector& free, bool with_supports = true) const {
    std::vector<Vec3> u(model_.spheres());
    for (std::size_t i = 0; i < u.size(); ++i)
      for (int c = 0; c < 3; ++c) {
        const long d = dof_[3 * i + c];
        u[i][c] = d >= 0 ? free(d) : with_supports ? prescribed(i, c) : 0.0;
      }
    return u;
  }

  // The displacement component (0, 1, 2) of each free DOF, for the multigrid's aggregation.
  std::vector<int> components() const {
    std::vector<int> c(static_cast<std::size_t>(free_count_));
    for (std::size_t d = 0; d < dof_.size(); ++d)
      if (dof_[d] >= 0) c[std::size_t(dof_[d])] = int(d % 3);
    return c;
  }

  // 3 × sphere + component of each free DOF (the ML solver's numbering).
  std::vector<long> node_dofs() const {
    std::vector<long> nd(static_cast<std::size_t>(free_count_));
    for (std::size_t d = 0; d < dof_.size(); ++d)
      if (dof_[d] >= 0) nd[std::size_t(dof_[d])] = long(d);
    return nd;
  }

  // The spring stiffness (normal and tangential springs) on the free DOFs, lower triangle,
  // written column by column in place: a triplet list would hold 24 entries a bond (2.7 GB at
  // 10^6 spheres) and a second copy while it is summed. Each entry sums its bonds in bond order,
  // then its wall bonds, as the triplet assembly did, so that K is the same to the bit.
  Eigen::SparseMatrix<double> stiffness() const {
    const std::size_t ns = model_.spheres(), nb = model_.bonds.size();
    // The bonds and the wall bonds at each sphere, in order.
    std::vector<std::size_t> bond_start(ns + 1, 0), wall_start(ns + 1, 0);
    for (std::size_t b = 0; b < nb; ++b) {
      ++bond_start[std::size_t(model_.bonds.i[b]) + 1];
      ++bond_start[std::size_t(model_.bonds.j[b]) + 1];
    }
    for (const WallBond& w : model_.wall_bonds) ++wall_start[std::size_t(w.sphere) + 1];
    for (std::size_t i = 0; i < ns; ++i) {
      bond_start[i + 1] += bond_start[i];
      wall_start[i + 1] += wall_start[i];
    }
    std::vector<std::size_t> bonds_at(bond_start.back()), walls_at(wall_start.back());
    {
      std::vector<std::size_t> next(bond_start.begin(), bond_start.end() - 1);
      for (std::size_t b = 0; b < nb; ++b) {
        bonds_at[next[std::size_t(model_.bonds.i[b])]++] = b;
        bonds_at[next[std::size_t(model_.bonds.j[b])]++] = b;
      }
      next.assign(wall_start.begin(), wall_start.end() - 1);
      for (std::size_t k = 0; k < model_.wall_bonds.size(); ++k)
        walls_at[next[std::size_t(model_.wall_bonds[k].sphere)]++] = k;
    }
    const double wall_kt_factor = model_.options.platens == Platens::bonded ? 1.0 : 0.0;
    auto bond_entry = [this](std::size_t b, int r, int c) {
      const Vec3 n = normal(b);
      const double kn = model_.kn[b], kt = model_.kt[b];
      return (kn - kt) * n[r] * n[c] + (r == c ? kt : 0.0);
    };
    // A wall bond ties one sphere to a platen: a diagonal block only.
    auto wall_entry = [&](std::size_t k, int r, int c) {
      const WallBond& w = model_.wall_bonds[k];
      const Vec3 n = wall_normal(w.side);
      const double kt = wall_kt_factor * w.kt;
      return (w.kn - kt) * n[r] * n[c] + (r == c ? kt : 0.0);
    };
    // Column (s, c): its rows in increasing order, `emit(row, value)`. No structural zeros: on
    // axis-aligned bonds (the whole cartesian lattice) the three displacement components
    // decouple, and the factorisation then sees three independent systems instead of one three
    // times larger.
    std::vector<std::pair<std::size_t, std::size_t>> later;  // (neighbour j > s, bond)
    auto column = [&](std::size_t s, int c, auto&& emit) {
      for (int r = c; r < 3; ++r) {
        const long dr = dof_[3 * s + r];
        if (dr < 0) continue;
        double v = 0;
        bool any = false;
        for (std::size_t k = bond_start[s]; k < bond_start[s + 1]; ++k)
          if (const double e = bond_entry(bonds_at[k], r, c); e != 0.0) v += e, any = true;
        for (std::size_t k = wall_start[s]; k < wall_start[s + 1]; ++k)
          if (const double e = wall_entry(walls_at[k], r, c); e != 0.0) v += e, any = true;
        if (any) emit(dr, v);
      }
      for (std::size_t k = 0; k < later.size();) {
        const std::size_t j = later[k].first;
        std::size_t end = k;
        while (end < later.size() && later[end].first == j) ++end;
        for (int r = 0; r < 3; ++r) {
          const long dr = dof_[3 * j + r];
          if (dr < 0) continue;
          double v = 0;
          bool any = false;
          for (std::size_t q = k; q < end; ++q)
            if (const double e = bond_entry(later[q].second, r, c); e != 0.0) v += -e, any = true;
          if (any) emit(dr, v);
        }
        k = end;
      }
    };
    auto neighbours_after = [&](std::size_t s) {
      later.clear();
      for (std::size_t k = bond_start[s]; k < bond_start[s + 1]; ++k) {
        const std::size_t b = bonds_at[k];
        const std::size_t j = std::size_t(model_.bonds.i[b]) == s ? std::size_t(model_.bonds.j[b])
                                                                  : std::size_t(model_.bonds.i[b]);
        if (j > s) later.emplace_back(j, b);
      }
      std::stable_sort(later.begin(), later.end(),
                       [](const auto& x, const auto& y) { return x.first < y.first; });
    };
    long entries = 0;
    for (std::size_t s = 0; s < ns; ++s) {
      neighbours_after(s);
      for (int c = 0; c < 3; ++c)
        if (dof_[3 * s + c] >= 0) column(s, c, [&entries](long, double) { ++entries; });
    }
    Eigen::SparseMatrix<double> K(free_count_, free_count_);
    K.reserve(entries);
    for (std::size_t s = 0; s < ns; ++s) {
      neighbours_after(s);
      for (int c = 0; c < 3; ++c) {
        const long dc = dof_[3 * s + c];
        if (dc < 0) continue;
        K.startVec(dc);
        column(s, c, [&K, dc](long dr, double v) { K.insertBack(dr, dc) = v; });
      }
    }
    K.finalize();
    return K;
  }

  // The platens' inward travel: the full one, or none (the linear part of the map).
  double platen_travel(bool with_supports) const { return with_supports ? travel_ : 0.0; }

  // Bond forces at the displacements `u`, with the Poisson and shear terms evaluated from the
  // lagged stress `lag_stress` and the lagged displacements `lag_u` (Eqs. 6, 18); fills the
  // per-sphere net force and the Σ l ⊗ F sums.
  // `travel`: how far the platens have moved inwards, for the wall bonds. An empty `u`,
  // `lag_stress` or `lag_u` stands for every sphere at rest or unstressed: the same bits as a
  // vector of zeros, without holding one (72 MB at 10^6 spheres).
  void forces(const std::vector<Vec3>& u, double travel, const std::vector<SymTensor>& lag_stress,
              const std::vector<Vec3>& lag_u, std::vector<Vec3>& force,
              std::vector<SymTensor>& stress_sum, std::vector<double>* normal_forces = nullptr,
              std::vector<Vec3>* tangential_forces = nullptr,
              std::vector<double>* wall_normal_forces = nullptr) const {
    const bool poisson = model_.options.law.poisson_term;
    const bool shear = model_.options.law.shear_term;
    const double nu = model_.material.nu;
    const bool strain_source =
        shear && model_.options.shear_source == ModelOptions::ShearSource::strain;
    if (strain_source && lag_u.empty())  // zeros only here: a conditional would copy lag_u
      displacement_gradients(model_, std::vector<Vec3>(model_.spheres()), gradient_);
    else if (strain_source)
      displacement_gradients(model_, lag_u, gradient_);
    const double G = shear_modulus(model_.material.E, nu);
    const long nb = long(model_.bonds.size()), ns = long(model_.spheres());
    bond_force_.resize(std::size_t(nb));
    // The bonds in parallel, each writing its own entries; then each sphere gathers its bonds
    // in bond order (UcsModel::sphere_bonds), the serial loop's sums to the bit whatever the
    // thread count.
#pragma omp parallel for schedule(static) if (nb > 20000)
    for (long bl = 0; bl < nb; ++bl) {
      const std::size_t b = std::size_t(bl);
      const int i = model_.bonds.i[b], j = model_.bonds.j[b];
      // The explicit kernel's components on the linearised bond: fixed normal, δ_n = −n·Δu,
      // δ_t the tangential part of Δu, and the lagged δ_t from the lagged displacements.
      BondState st;
      st.n = normal(b);
      const Vec3 du = u.empty() ? Vec3{} : u[j] - u[i];
      const double stretch = dot(st.n, du);
      st.indentation = -stretch;
      st.area = model_.area[b];
      st.kn = model_.kn[b];
      st.kt = model_.kt[b];
      st.nu = nu;
      st.G = G;
      st.stress = lag_stress.empty() ? SymTensor{} : 0.5 * (lag_stress[i] + lag_stress[j]);
      st.shear = du - stretch * st.n;
      const Vec3 lag_du = lag_u.empty() ? Vec3{} : lag_u[j] - lag_u[i];
      st.previous_shear = lag_du - dot(st.n, lag_du) * st.n;
      st.gradient_i = strain_source ? &gradient_[std::size_t(i)] : nullptr;
      st.gradient_j = strain_source ? &gradient_[std::size_t(j)] : nullptr;
      const bool extra = model_.options.skin_extra_terms || !(model_.skin[i] || model_.skin[j]);
      const double fn = poisson && extra ? PoissonNormal::force(st) : SpringNormal::force(st);
      const Vec3 ft = !(shear && extra) ? SpringTangential::force(st)
                      : strain_source   ? StrainShear::force(st)
                                        : StressShear::force(st);
      bond_force_[b] = ft - fn * st.n;  // on end i
      if (normal_forces) (*normal_forces)[b] = fn;
      if (tangential_forces) (*tangential_forces)[b] = ft;
    }
    force.resize(std::size_t(ns));
    stress_sum.resize(std::size_t(ns));
#pragma omp parallel for schedule(static) if (nb > 20000)
    for (long i = 0; i < ns; ++i) {
      Vec3 f{};
      SymTensor sum{};
      for (int k = model_.sphere_bond_offset[std::size_t(i)];
           k < model_.sphere_bond_offset[std::size_t(i) + 1]; ++k) {
        const int entry = model_.sphere_bonds[std::size_t(k)];
        const std::size_t b = std::size_t(entry >= 0 ? entry : ~entry);
        const Vec3 f_on_i = bond_force_[b];
        const SymTensor nf = stress_contribution(normal(b), f_on_i);
        if (entry >= 0) {
          f += f_on_i;
          sum += model_.branch_i[b] * nf;
        } else {
          f -= f_on_i;
          sum += model_.branch_j[b] * nf;
        }
      }
      force[std::size_t(i)] = f;
      stress_sum[std::size_t(i)] = sum;
    }
    for (std::size_t k = 0; k < model_.wall_bonds.size(); ++k) {
      const WallBond& w = model_.wall_bonds[k];
      const std::size_t i = std::size_t(w.sphere);
      double fn = 0;
      const Vec3 f = wall_bond_force(w, model_, u.empty() ? Vec3{} : u[i], -double(w.side) * travel,
                                     lag_stress.empty() ? SymTensor{} : lag_stress[i], fn);
      force[i] += f;
      stress_sum[i] += w.gap * stress_contribution(wall_normal(w.side), f);
      if (wall_normal_forces) (*wall_normal_forces)[k] = fn;
    }
  }

 private:
  // Frictionless platens leave the x and y translations free, and the fixed point of the
  // improved law (either shear source) leaves the rotation about z free as well: the correction
  // cancels the springs' resistance to a rigid rotation. Three supports remove them: x and y of
  // the sphere nearest the centre, y of one beside it. The load is self-equilibrated, so the
  // first two carry no reaction; the third carries the net couple of the tangential bond forces
  // (pairs of opposite forces a bond length apart, with no rotational DOFs to balance them),
  // which a free specimen would turn under. It is small and shows in the unbalanced ratio.
  void pin_rigid_modes(std::vector<char>& fixed) const {
    const Vec3 centre = 0.5 * model_.packing.box.size;
    const Vec3 aside = centre + Vec3{0.25 * model_.packing.box.size.x, 0.0, 0.0};
    const std::size_t a = nearest(centre, -1);
    const std::size_t b = nearest(aside, long(a));
    fixed[3 * a] = fixed[3 * a + 1] = 1;
    if (std::abs(model_.packing.position[b].x - model_.packing.position[a].x) > 0)
      fixed[3 * b + 1] = 1;
  }

  std::size_t nearest(Vec3 point, long exclude) const {
    std::size_t best = 0;
    double best_d = INFINITY;
    for (std::size_t i = 0; i < model_.spheres(); ++i) {
      const Vec3 d = model_.packing.position[i] - point;
      if (long(i) == exclude || dot(d, d) >= best_d) continue;
      best_d = dot(d, d);
      best = i;
    }
    return best;
  }

  const UcsModel& model_;
  mutable std::vector<std::array<double, 9>> gradient_;
  mutable std::vector<Vec3> bond_force_;  // of the last forces() pass, on each bond's end i
  std::vector<long> dof_;
  long free_count_ = 0;
  double travel_ = 0;
};

// With k_n, k_t > 0 on every bond the springs' only zero-energy motions are the translations of
// each connected cluster of spheres, so K is singular exactly when some cluster has no support in
// some component. The factor finds that out itself; multigrid CG would only stall on it.
void check_every_cluster_supported(const UcsModel& model, const LinearNetwork& net) {
  const std::size_t ns = model.spheres();
  std::vector<std::size_t> parent(ns);
  for (std::size_t i = 0; i < ns; ++i) parent[i] = i;
  auto root = [&parent](std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (std::size_t b = 0; b < model.bonds.size(); ++b)
    parent[root(std::size_t(model.bonds.i[b]))] = root(std::size_t(model.bonds.j[b]));
  std::vector<std::array<bool, 3>> held(ns, {false, false, false});
  for (std::size_t i = 0; i < ns; ++i)
    for (int c = 0; c < 3; ++c)
      if (net.dof(i, c) < 0) held[root(i)][c] = true;
  for (const WallBond& w : model.wall_bonds) {  // a platen holds it in z (in x, y if bonded)
    auto& h = held[root(std::size_t(w.sphere))];
    h[2] = true;
    if (model.options.platens == Platens::bonded) h[0] = h[1] = true;
  }
  for (std::size_t i = 0; i < ns; ++i) {
    const auto& h = held[root(i)];
    if (!(h[0] && h[1] && h[2]))
      throw std::invalid_argument(
          "the spring network is singular: some spheres or clusters are held by no bond "
          "(sphere " +
          std::to_string(i) + " belongs to an unsupported cluster)");
  }
}

// A multigrid CG solve of the springs that did not converge (the map cannot be applied).
struct SpringSolveError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// K u = f on the free DOFs, by the factor or by CG preconditioned by either multigrid.
class SpringSolver {
 public:
  // K is handed over: the multigrids free it once their own copy is built.
  SpringSolver(Eigen::SparseMatrix<double>&& K, const LinearNetwork& net, long spheres,
               SpringSolverKind kind, const StaticOptions& options) {
    if (kind == SpringSolverKind::multigrid) {
      multigrid_ = std::make_unique<MultigridSolver>(std::move(K), net.components(),
                                                     net.node_dofs(), options.multigrid);
      return;
    }
    if (kind == SpringSolverKind::ml) {
      ml_ = std::make_unique<MlSpringSolver>(std::move(K), net.node_dofs(), spheres, options.ml);
      return;
    }
    factor_ = std::make_unique<SpringFactor>();
#ifdef DEMFEM_HAVE_CHOLMOD
    factor_->cholmod().print = 0;  // a singular network is reported below, in one line
#endif
    factor_->compute(K);
    if (factor_->info() != Eigen::Success)
      throw std::invalid_argument(
          "the spring network is singular: some spheres or clusters are held by no bond");
  }

  int levels() const {
    return multigrid_ ? multigrid_->levels() : ml_ ? ml_->levels() : 0;
  }
  int ranks() const {
    return ml_ ? ml_->ranks() : 1;
  }
  double operator_complexity() const {
    return multigrid_ ? multigrid_->operator_complexity() : ml_ ? ml_->operator_complexity() : 0;
  }
  SpringFactor& factor() const {
    return *factor_;
  }
  long solves() const {
    return solves_;
  }
  long cg_iterations() const {
    return cg_iterations_;
  }

  // `tolerance`: relative residual of the CG solve (the factor is exact).
  Vector solve(const Vector& rhs, double tolerance) const {
    ++solves_;
    if (factor_) return factor_->solve(rhs);
    Vector u = Vector::Zero(rhs.size());
    const CgOutcome o = multigrid_ ? multigrid_->solve(rhs, u, tolerance, 1000)
                                   : ml_->solve(rhs, u, tolerance, 1000);
    cg_iterations_ += o.iterations;
    if (!o.converged) {
      char text[160];
      std::snprintf(text, sizeof text,
                    "%s CG on the spring network %s %.3g after %d iterations "
                    "(tolerance %.3g)",
                    multigrid_ ? "multigrid" : "ML",
                    o.breakdown ? "broke down (not positive definite) at" : "reached", o.residual,
                    o.iterations, tolerance);
      throw SpringSolveError(text);
    }
    return u;
  }

 private:
  std::unique_ptr<SpringFactor> factor_;
  std::unique_ptr<MultigridSolver> multigrid_;
  std::unique_ptr<MlSpringSolver> ml_;
  mutable long solves_ = 0, cg_iterations_ = 0;
};

// The fixed-point unknowns x = (u_free / u_scale, σ / σ_scale): both of order one, so that the
// Krylov solver weighs displacements and stresses alike.
class FixedPointMap {
 public:
  FixedPointMap(const UcsModel& model, const LinearNetwork& net, const SpringSolver& springs,
                double strain)
      : model_(model), net_(net), springs_(springs) {
    const Vec3 L = model.packing.box.size;
    u_scale_ = std::max(strain, 1e-12) * std::max({L.x, L.y, L.z});
    s_scale_ = std::max(strain, 1e-12) * model.material.E;
  }

  long size() const { return net_.free_count() + 6 * long(model_.spheres()); }

  std::vector<Vec3> displacements(const Vector& x) const {
    return net_.displacements(u_scale_ * x.head(net_.free_count()));
  }
  std::vector<SymTensor> stresses(const Vector& x) const {
    std::vector<SymTensor> s(model_.spheres());
    const long o = net_.free_count();
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double* p = x.data() + o + 6 * i;
      s[i] = {s_scale_ * p[0], s_scale_ * p[1], s_scale_ * p[2],
              s_scale_ * p[3], s_scale_ * p[4], s_scale_ * p[5]};
    }
    return s;
  }

  // The spring solves' relative tolerance (multigrid; the factor is exact).
  void set_solve_tolerance(double tolerance) { solve_tolerance_ = tolerance; }

  // ---- The same fixed point as equilibrium equations (for flexible GMRES) ----
  // R(x) = (D⁻¹ F(x) / u_s, S(x) / σ_s − x_σ): the net force on each free DOF, scaled by K's
  // diagonal D, and the stress equations, with the extra terms from x itself (the lag is the
  // state at the fixed point). R is affine: R(x) = R(0) + R_lin(x). Its Krylov operator is
  // A = −R_lin and its right-hand side b = R(0), so A x = b is R(x) = 0. Applying A costs one
  // force pass and no spring solve.
  // b − A x is R(x) itself: one force pass, and b is never held (72 MB at 10^6 spheres).
  Vector equilibrium_residual(const Vector& x) const { return equilibrium(x, true); }
  Vector equilibrium_operator(const Vector& x) const {
    Vector minus = equilibrium(x, false);
    minus *= -1.0;  // in place: `return -equilibrium(...)` would hold a second vector
    return minus;
  }

  // The preconditioner M ≈ A⁻¹ that drops the extra terms' couplings: z_u = K⁻¹ D v_u, solved
  // to `tolerance`, returned alone (the flexible GMRES keeps only it beside v) ...
  Vector precondition_displacements(const Vector& v, double tolerance) const {
    const long nf = net_.free_count();
    const Vector rhs = diagonal_.cwiseProduct(v.head(nf));
    return springs_.solve(rhs, tolerance);
  }
  // ... and the whole of z = M v: z_σ = v_σ + S₀(z_u), S₀ the stress of the springs alone at
  // z_u (supports at rest, no lag). Linear in (v, z_u) jointly.
  Vector expand(const Vector& v, const Vector& z_u) const {
    Vector z(size());
    z.head(net_.free_count()) = z_u;
    expanded_stresses(v, z_u, [&z](long d, double value) { z(d) = value; });
    return z;
  }
  // ‖expand(v, z_u)‖ without forming it: the checks need only the norm (72 MB less at 10^6
  // spheres while the check's solve runs beside the full Krylov basis).
  double expanded_norm(const Vector& v, const Vector& z_u) const {
    double sum = z_u.squaredNorm();
    expanded_stresses(v, z_u, [&sum](long, double value) { sum += value * value; });
    return std::sqrt(sum);
  }
  // K's diagonal on the free DOFs (the scaling D of the force equations).
  void set_diagonal(Vector diagonal) { diagonal_ = std::move(diagonal); }

  // One implicit update: springs at the new displacements, extra terms from x's state.
  Vector operator()(const Vector& x) const { return update(x, true); }
  // Its linear part, map(y) − map(0), computed as such (supports at rest) so that an inexact
  // solve is accurate relative to this part itself.
  Vector linear(const Vector& y) const { return update(y, false); }

 private:
  Vector update(const Vector& x, bool with_supports) const {
    const std::vector<Vec3> lag_u =
        net_.displacements(u_scale_ * x.head(net_.free_count()), with_supports);
    const std::vector<SymTensor> lag_stress = stresses(x);
    // Forces with the free displacements at zero: the prescribed motion and the extra terms.
    const double travel = net_.platen_travel(with_supports);
    // The platen motion with every free DOF at zero (formed here, not held: update runs once
    // or twice a solve).
    const std::vector<Vec3> start =
        with_supports ? net_.displacements(Vector::Zero(net_.free_count())) : std::vector<Vec3>{};
    net_.forces(start, travel, lag_stress, lag_u, force_, sum_);
    Vector rhs(net_.free_count());
    for (std::size_t i = 0; i < model_.spheres(); ++i)
      for (int c = 0; c < 3; ++c)
        if (const long d = net_.dof(i, c); d >= 0) rhs(d) = force_[i][c];
    const Vector u_free = springs_.solve(rhs, solve_tolerance_);
    Vector out(size());
    out.head(net_.free_count()) = (1.0 / u_scale_) * u_free;
    net_.forces(net_.displacements(u_free, with_supports), travel, lag_stress, lag_u, force_, sum_);
    for_each_stress_unknown([&out](long d, double stress) { out(d) = stress; });
    return out;
  }

  // z_σ = v_σ + S₀(z_u) / σ_s, unknown by unknown: visit(unknown, value).
  template <class Visit>
  void expanded_stresses(const Vector& v, const Vector& z_u, Visit&& visit) const {
    net_.forces(net_.displacements(u_scale_ * z_u, false), 0.0, {}, {}, force_, sum_);
    for_each_stress_unknown([&](long d, double stress) { visit(d, v(d) + stress); });
  }

  // The last force pass's stresses, unknown by unknown: visit(unknown, σ / σ_s). The Σ l ⊗ F
  // sums become the spheres' stresses in place (a second array would cost 48 MB at 10^6
  // spheres).
  template <class Visit>
  void for_each_stress_unknown(Visit&& visit) const {
    for (std::size_t i = 0; i < model_.spheres(); ++i) sum_[i] = sphere_stress(model_, i, sum_[i]);
    take_donor_stresses(model_, sum_);
    const long nf = net_.free_count();
    for (std::size_t i = 0; i < model_.spheres(); ++i) {
      const SymTensor& s = sum_[i];
      const double w[6] = {s.xx, s.yy, s.zz, s.yz, s.xz, s.xy};
      for (int k = 0; k < 6; ++k) visit(nf + 6 * long(i) + k, w[k] / s_scale_);
    }
  }

  Vector equilibrium(const Vector& x, bool with_supports) const {
    const long nf = net_.free_count();
    const std::vector<Vec3> u = net_.displacements(u_scale_ * x.head(nf), with_supports);
    const std::vector<SymTensor> lag_stress = stresses(x);
    net_.forces(u, net_.platen_travel(with_supports), lag_stress, u, force_, sum_);
    Vector out(size());
    for (std::size_t i = 0; i < model_.spheres(); ++i)
      for (int c = 0; c < 3; ++c)
        if (const long d = net_.dof(i, c); d >= 0)
          out(d) = force_[i][c] / (diagonal_(d) * u_scale_);
    for_each_stress_unknown([&](long d, double stress) { out(d) = stress - x(d); });
    return out;
  }

  const UcsModel& model_;
  const LinearNetwork& net_;
  const SpringSolver& springs_;
  Vector diagonal_;
  double u_scale_ = 1, s_scale_ = 1;
  double solve_tolerance_ = 1e-12;
  mutable std::vector<Vec3> force_;
  mutable std::vector<SymTensor> sum_;
};

// Restarted GMRES (modified Gram-Schmidt, Givens rotations) for (I − L) x = b, where L is the
// linear part of the map: L y = map(y) − map(0).
struct GmresOutcome {
  int iterations = 0;
  double residual = 0;
  bool converged = false;
  bool stagnated = false;  // three restart cycles in a row gained less than 10 % each
};

// One Arnoldi step of GMRES: w = A v_k orthogonalised against V (modified Gram-Schmidt) into
// v_{k+1} and column k of H, which the previous Givens rotations and a new one (cs, sn) make
// upper triangular; g, the rotated right-hand side, then holds the residual estimate in k + 1.
// V's vectors in double or single precision (`Basis`), the sums in double either way.
template <class Basis>
void arnoldi_step(Vector& w, int k, std::vector<Basis>& V, Eigen::MatrixXd& H, Vector& cs,
                  Vector& sn, Vector& g) {
  for (int i = 0; i <= k; ++i) {
    H(i, k) = w.dot(V[i].template cast<double>());
    w -= H(i, k) * V[i].template cast<double>();
  }
  H(k + 1, k) = w.norm();
  if (H(k + 1, k) > 0) w /= H(k + 1, k);
  V[k + 1] = w.template cast<typename Basis::Scalar>();
  for (int i = 0; i < k; ++i) {
    const double t = cs(i) * H(i, k) + sn(i) * H(i + 1, k);
    H(i + 1, k) = -sn(i) * H(i, k) + cs(i) * H(i + 1, k);
    H(i, k) = t;
  }
  const double rho = std::hypot(H(k, k), H(k + 1, k));
  cs(k) = rho > 0 ? H(k, k) / rho : 1.0;
  sn(k) = rho > 0 ? H(k + 1, k) / rho : 0.0;
  H(k, k) = rho;
  H(k + 1, k) = 0;
  g(k + 1) = -sn(k) * g(k);
  g(k) = cs(k) * g(k);
}

template <class Apply>
GmresOutcome gmres(const Apply& apply, const Vector& b, Vector& x, double tolerance,
                   int max_iterations, int restart) {
  GmresOutcome out;
  const double bnorm = b.norm();
  if (bnorm == 0) {
    x.setZero();
    out.converged = true;
    return out;
  }
  const int m = std::max(1, restart);
  std::vector<Vector> V(m + 1);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m + 1, m);
  Vector cs(m), sn(m), g(m + 1);
  double previous_cycle = INFINITY;
  int flat_cycles = 0;
  while (out.iterations < max_iterations) {
    Vector r = b - apply(x);
    double beta = r.norm();
    out.residual = beta / bnorm;
    if (out.residual <= tolerance) {
      out.converged = true;
      return out;
    }
    // A map with no fixed point (gain above 1) leaves GMRES stuck at a finite residual: stop
    // instead of spending the whole iteration budget on it.
    flat_cycles = out.residual > 0.9 * previous_cycle ? flat_cycles + 1 : 0;
    previous_cycle = out.residual;
    if (flat_cycles >= 3) {
      out.stagnated = true;
      return out;
    }
    V[0] = r / beta;
    g.setZero();
    g(0) = beta;
    int k = 0;
    for (; k < m && out.iterations < max_iterations; ++k) {
      ++out.iterations;
      Vector w = apply(V[k]);
      arnoldi_step(w, k, V, H, cs, sn, g);
      out.residual = std::abs(g(k + 1)) / bnorm;
      if (out.residual <= tolerance || H(k, k) == 0) {
        ++k;
        break;
      }
    }
    // x += V y with H y = g (upper triangular, k columns)
    Vector y = H.topLeftCorner(k, k).triangularView<Eigen::Upper>().solve(g.head(k));
    for (int i = 0; i < k; ++i) x += y(i) * V[i];
  }
  const Vector r = b - apply(x);
  out.residual = r.norm() / bnorm;
  out.converged = out.residual <= tolerance;
  return out;
}

// Flexible GMRES (Saad 1993) on the equilibrium equations A x = b, right-preconditioned by an
// M that may change from one iteration to the next: the spring solve inside it stops at a loose
// tolerance (`loose`, CG to 1e-2 instead of the fixed-point scheme's 1e-12, which was most of
// that scheme's cost). Each iteration keeps v_k and the displacements of z_k = M_k v_k
// (`expand` rebuilds the rest), and x = x0 + Σ y_k z_k.
//
// The answer is judged as the fixed-point GMRES judged it: the fixed-point residual of x is
// exactly M r with an exact spring solve, r = b − A x (FixedPointMap), so a check costs one
// tight solve (`tight`). The iteration's own estimate of ‖r‖ says when to check: below the
// fixed-point tolerance translated by the ratio ‖M r‖ / ‖r‖, which the checks measure (it
// grows as r loses its rough part); a check that fails leaves the Krylov basis as it was.
// `reference`: the norm the fixed-point residual is relative to (the map's affine part);
// `residual(x)`: b − A x, computed without b.
template <class Basis, class Apply, class Residual, class Precondition, class Expand,
          class ExpandedNorm>
GmresOutcome flexible_gmres(const Apply& apply, const Residual& residual,
                            const Precondition& precondition, const Expand& expand,
                            const ExpandedNorm& expanded_norm, double reference, Vector& x,
                            double tolerance, double loose, double tight, int max_iterations,
                            int restart) {
  using Scalar = typename Basis::Scalar;
  GmresOutcome out;
  if (reference == 0) {
    x.setZero();
    out.converged = true;
    return out;
  }
  const int m = std::max(1, restart);
  std::vector<Basis> V(m + 1), Z(m);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m + 1, m);
  Vector cs(m), sn(m), g(m + 1);
  double ratio = 1;  // ‖M r‖ / ‖r‖ at the last check
  // A check measures a norm, which a solve far less tight than the map's gets to 1e-4 even on
  // a spring matrix of condition number 1e4 (the norm's error is at most cond(K) times the
  // solve's relative residual).
  const double check_tolerance = std::clamp(1e2 * tolerance, tight, 1e-6);
  double previous_check = INFINITY;
  int flat_checks = 0;
  // x + Z y for the first k columns, y from H y = g: z is linear in (v, z_u), so one expand of
  // the two sums.
  auto advanced = [&](int k) {
    const Vector y = H.topLeftCorner(k, k).triangularView<Eigen::Upper>().solve(g.head(k));
    Vector vs = Vector::Zero(x.size()), zs = Vector::Zero(Z[0].size());
    for (int i = 0; i < k; ++i) {
      vs += y(i) * V[i].template cast<double>();
      zs += y(i) * Z[i].template cast<double>();
    }
    Vector z = expand(vs, zs);
    Vector().swap(vs);  // the sums go before the sum with x is formed
    z += x;
    return z;
  };
  // The fixed-point residual of `at`, one tight solve; false when a stagnation ends the run.
  // `first`: the starting point's, which is far from the tolerance unless the law has no extra
  // terms (the first update is then exact): a loose solve says which, the tight one follows
  // only when it is near.
  auto check = [&](const Vector& at, bool first = false) {
    const Vector r = residual(at);
    const double beta = r.norm();
    double checked = 0;
    if (beta > 0 && first) {
      checked = expanded_norm(r, precondition(r, loose));
      if (checked > 1e3 * tolerance * reference) {
        out.residual = checked / reference;  // an estimate, to 10 %: not the verdict
        ratio = std::max(ratio, checked / beta);
        return true;
      }
    }
    if (beta > 0) checked = expanded_norm(r, precondition(r, check_tolerance));
    out.residual = checked / reference;
    if (out.residual <= tolerance) {
      out.converged = true;
      return false;
    }
    ratio = std::max(ratio, checked / beta);
    // A map with no fixed point (gain above 1) leaves the residual stuck: stop instead of
    // spending the whole iteration budget on it.
    flat_checks = out.residual > 0.9 * previous_check ? flat_checks + 1 : 0;
    previous_check = out.residual;
    if (flat_checks >= 3) {
      out.stagnated = true;
      return false;
    }
    return true;
  };
  if (!check(x, true)) return out;
  while (out.iterations < max_iterations) {
    // A cycle's vectors are not read by the next one: released, so that a last cycle shorter
    // than the restart holds only its own (96 MB less at 10^6 spheres, in the final check).
    for (Basis& v : V) Basis().swap(v);
    for (Basis& z : Z) Basis().swap(z);
    g.setZero();
    {  // r only while v_0 is formed: held through the cycle it would cost 72 MB at 10^6 spheres
      const Vector r = residual(x);
      g(0) = r.norm();
      V[0] = (r / g(0)).template cast<Scalar>();
    }
    int k = 0;
    bool go_on = true;
    for (; k < m && out.iterations < max_iterations && go_on; ++k) {
      ++out.iterations;
      Vector z;  // the whole of z_k, built in its own scope: v_k in double lives only there
      {
        const Vector v = V[k].template cast<double>();
        Z[k] = precondition(v, loose).template cast<Scalar>();
        z = expand(v, Z[k].template cast<double>());
      }
      Vector w = apply(z);
      Vector().swap(z);
      arnoldi_step(w, k, V, H, cs, sn, g);
      // A tenth of the tolerance: the ratio still grows between checks.
      if (std::abs(g(k + 1)) * ratio <= 0.1 * tolerance * reference || H(k, k) == 0) {
        const Vector trial = advanced(k + 1);
        go_on = check(trial);
        if (!go_on || H(k, k) == 0) {
          x = trial;
          return out;
        }
      }
    }
    x = advanced(k);
  }
  check(x);
  return out;
}

}  // namespace

SpringSystem spring_system(const UcsModel& model, double strain) {
  const LinearNetwork net(model, strain);
  return {net.stiffness(), net.components(), net.node_dofs(), long(model.spheres())};
}

StaticResult run_ucs_static(const UcsModel& model, const StaticOptions& options) {
  const auto start = Clock::now();
  if (model.options.law.rotations)
    throw std::invalid_argument("the static solver has no rotational DOFs (set rotations off)");
  if (model.options.shear_clip != ShearClip::none)
    throw std::invalid_argument("a clipped shear term is not linear: use the explicit solver");
  if (model.options.symmetrisation != Symmetrisation::mean)
    throw std::invalid_argument(
        "the max-magnitude symmetrisation is not linear: use the explicit solver");
  StaticResult r;
  const LinearNetwork net(model, options.strain);
  // A large network takes the multigrid; spread over ranks, ML's (the hand-written one runs on
  // one rank only).
  const SpringSolverKind large = options.ml.across_ranks && MlSpringSolver::available()
                                     ? SpringSolverKind::ml
                                     : SpringSolverKind::multigrid;
  const SpringSolverKind kind =
      options.spring_solver != SpringSolverKind::automatic  ? options.spring_solver
      : net.free_count() > options.multigrid_above_unknowns ? large
                                                            : SpringSolverKind::direct;
  if (kind == SpringSolverKind::ml && !MlSpringSolver::available())
    throw std::invalid_argument(
        "the spring solver \"ml\" needs Trilinos ML, which this build was configured without");
  check_every_cluster_supported(model, net);
  std::unique_ptr<const SpringSolver> built;
  Vector diagonal;  // K's, the scaling of the equilibrium equations
  {
    // K itself is not needed once the solver holds its own copy (the hierarchy's first level,
    // the Epetra matrix, the factor): free it before GMRES allocates its vectors.
    Eigen::SparseMatrix<double> K = net.stiffness();
    r.matrix_nonzeros = K.nonZeros();
    diagonal = K.diagonal();
    for (long d = 0; d < diagonal.size(); ++d)
      if (!(diagonal(d) > 0)) diagonal(d) = 1;  // a singular network: the solver says so
    built = std::make_unique<const SpringSolver>(std::move(K), net, long(model.spheres()), kind,
                                                 options);
  }
  const SpringSolver& springs = *built;
  r.factor_seconds = seconds_since(start);
  r.spring_solver = kind == SpringSolverKind::multigrid ? "multigrid"
                    : kind == SpringSolverKind::ml      ? "ml"
                                                        : "direct";
  const bool multigrid = kind != SpringSolverKind::direct;  // an iterative spring solve
  r.ranks = springs.ranks();
  r.multigrid_levels = springs.levels();
  r.multigrid_complexity = springs.operator_complexity();
#ifdef DEMFEM_HAVE_CHOLMOD
  if (!multigrid) {
    r.factor_nonzeros = springs.factor().cholmod().lnz;
    r.factor_flops = springs.factor().cholmod().fl;
  }
#endif

  FixedPointMap map(model, net, springs, options.strain);
  map.set_diagonal(std::move(diagonal));
  // GMRES needs each solve well below its own tolerance; the gain only to about 1e-3.
  const double tight = std::clamp(1e-2 * options.tolerance, 1e-14, 1e-8);
  map.set_solve_tolerance(tight);
  r.equations = map.size();

  const auto solve_start = Clock::now();
  Vector x = Vector::Zero(map.size());
  GmresOutcome g;
  std::string spring_failure;  // a spring solve that failed: the map could not be applied
  try {
    const bool flexible = options.krylov == StaticKrylov::flexible ||
                          (options.krylov == StaticKrylov::automatic && multigrid);
    // The affine part of the map, and the start: one plain update from rest, exact for the
    // standard law. With extra terms the flexible GMRES corrects it anyway: a solve to 1e-3
    // (its norm, the residual's reference, to about as much).
    const bool extra_terms = model.options.law.poisson_term || model.options.law.shear_term;
    if (flexible && extra_terms) map.set_solve_tolerance(std::max(1e-3, tight));
    x = map(x);
    map.set_solve_tolerance(tight);
    if (!flexible) {
      const Vector b = x;
      auto apply = [&](const Vector& y) -> Vector { return y - map.linear(y); };
      g = gmres(apply, b, x, options.tolerance, options.max_iterations,
                options.restart > 0 ? options.restart : 60);
    } else {
      const double reference = x.norm();  // of the map's affine part
      auto run = [&](auto basis) {
        return flexible_gmres<decltype(basis)>(
            [&](const Vector& y) { return map.equilibrium_operator(y); },
            [&](const Vector& y) { return map.equilibrium_residual(y); },
            [&](const Vector& v, double tolerance) {
              return map.precondition_displacements(v, tolerance);
            },
            [&](const Vector& v, const Vector& z) { return map.expand(v, z); },
            [&](const Vector& v, const Vector& z) { return map.expanded_norm(v, z); }, reference, x,
            options.tolerance, std::max(options.preconditioner_tolerance, tight), tight,
            options.max_iterations, options.restart > 0 ? options.restart : 20);
      };
      g = options.single_precision_basis ? run(Eigen::VectorXf()) : run(Vector());
    }
  } catch (const SpringSolveError& e) {
    spring_failure = e.what();
  }
  r.iterations = g.iterations;
  r.residual = g.residual;
  r.converged = g.converged && spring_failure.empty();
  r.solve_seconds = seconds_since(solve_start);

  // Gain of the lagged update: the growth factor per update of its dominant mode, from the
  // geometric mean of the last ten power iterations (robust to a complex pair).
  const bool estimate_gain =
      spring_failure.empty() &&
      (options.gain == GainEstimate::always ||
       (options.gain == GainEstimate::automatic && (!multigrid || !r.converged)));
  if (options.gain_iterations > 0 && estimate_gain &&
      (model.options.law.poisson_term || model.options.law.shear_term)) {
    const auto gain_start = Clock::now();
    map.set_solve_tolerance(1e-6);
    Vector v(map.size());
    for (long k = 0; k < v.size(); ++k) v(k) = std::sin(1.0 + 0.618 * double(k));  // deterministic
    v.normalize();
    std::vector<double> growth;
    auto log_sum = [&growth](std::size_t begin, std::size_t end) {  // Σ log growth[begin, end)
      double sum = 0;
      for (std::size_t k = begin; k < end; ++k) sum += std::log(std::max(growth[k], 1e-300));
      return sum;
    };
    auto window_log_mean = [&log_sum](std::size_t end) { return log_sum(end - 10, end) / 10; };
    try {
      for (int it = 0; it < options.gain_iterations; ++it) {
        Vector w = map.linear(v);
        const double norm = w.norm();
        growth.push_back(norm);
        if (norm == 0) break;
        v = w / norm;
        // Stop once two consecutive windows of ten agree to 0.1 %: each iteration is a sparse
        // solve, and on the large lattices the estimate would otherwise cost as much as the factor.
        const std::size_t n = growth.size();
        if (n >= 20 && n % 10 == 0 && std::abs(window_log_mean(n) - window_log_mean(n - 10)) < 1e-3)
          break;
      }
    } catch (const SpringSolveError&) {
      growth.clear();  // no estimate: the answer, if GMRES found one, stands
    }
    const std::size_t n = growth.size(), tail = std::min<std::size_t>(10, n);
    if (n > 0) {
      const double last = log_sum(n - tail, n);
      r.feedback_gain = std::exp(last / double(tail));
      if (n >= 2 * tail)
        r.feedback_gain_converged =
            std::abs(last - log_sum(n - 2 * tail, n - tail)) / double(tail) <
            0.01;  // under 1 % drift
    }
    r.gain_seconds = seconds_since(gain_start);
  }
  if (options.spectrum > 0 && spring_failure.empty() &&
      (model.options.law.poisson_term || model.options.law.shear_term)) {
    const auto spectrum_start = Clock::now();
    map.set_solve_tolerance(1e-10);
    Vector start(map.size());
    for (long k = 0; k < start.size(); ++k) start(k) = std::sin(1.0 + 0.618 * double(k));
    ArnoldiOptions ao;
    ao.wanted = options.spectrum;
    ao.krylov = std::max(40, 4 * options.spectrum);
    try {
      const ArnoldiResult a =
          leading_eigenpairs([&](const Vector& y) { return Vector(map.linear(y)); }, start, ao);
      for (const Eigenpair& p : a.pairs) {
        r.spectrum.push_back(p.value);
        r.spectrum_residual.push_back(p.residual);
      }
      r.spectrum_converged = a.converged;
    } catch (const SpringSolveError&) {
      r.spectrum.clear();  // no spectrum: the answer, if GMRES found one, stands
    }
    r.spectrum_seconds = seconds_since(spectrum_start);
  }
  r.spring_solves = springs.solves();
  r.cg_iterations = springs.cg_iterations();
  // Nothing below solves with the springs: the hierarchy (1.1 GB at 10^6 spheres) goes before
  // the explicit solver's state is built, which would otherwise set the run's peak.
  built.reset();
  if (!spring_failure.empty()) {
    r.failure = spring_failure;
  } else if (!r.converged) {
    char text[160];
    std::snprintf(
        text, sizeof text, "GMRES %s relative residual %.3g after %d iterations (tolerance %.3g)",
        g.stagnated ? "stagnated at" : "reached", r.residual, r.iterations, options.tolerance);
    r.failure = text;
  }

  // The fixed point in the explicit solver's fields.
  DemState& s = r.state;
  s = initial_state(model);
  s.u = map.displacements(x);
  s.stress = map.stresses(x);
  // Remove the mean horizontal translation (the explicit run keeps zero momentum).
  if (model.options.platens == Platens::frictionless) {
    double mass = 0;
    Vec3 mean{};
    for (std::size_t i = 0; i < s.u.size(); ++i) {
      mean += model.mass[i] * s.u[i];
      mass += model.mass[i];
    }
    mean = (1.0 / mass) * mean;
    for (Vec3& u : s.u) u -= Vec3{mean.x, mean.y, 0.0};
  }
  std::vector<SymTensor> sum;
  s.platen_travel = net.platen_travel(true);
  net.forces(s.u, s.platen_travel, s.stress, s.u, s.force, sum, &s.normal_force,
             &s.tangential_force, &s.wall_normal_force);
  for (std::size_t b2 = 0; b2 < model.bonds.size(); ++b2) {
    const Vec3 n = net.normal(b2);
    const Vec3 du = s.u[model.bonds.j[b2]] - s.u[model.bonds.i[b2]];
    s.shear_displacement[b2] = du - dot(n, du) * n;
  }
  sync_previous_spring(model, s);
  for (std::size_t i = 0; i < s.stress.size(); ++i) s.stress[i] = sphere_stress(model, i, sum[i]);
  take_donor_stresses(model, s.stress);

  r.unbalanced_ratio = unbalanced_force_ratio(model, s);
  r.wall_seconds = seconds_since(start);
  return r;
}

}  // namespace demfem::dem
