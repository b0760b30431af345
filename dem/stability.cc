#include "dem/stability.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dem/arnoldi.h"

namespace demfem::dem {

double StepSpectrum::growth_per_step() const {
  return multipliers.empty() ? 0.0 : std::log(std::abs(multipliers.front()));
}

namespace {

// The explicit state as one vector in units of the imposed strain: u and δ_t in ε L, v in ε L ω₀,
// σ in E ε, ω in ε ω₀, the accumulated rotation θ in ε.
class StateVector {
 public:
  StateVector(const UcsModel& model, const ExplicitOptions& options, double omega0)
      : model_(model) {
    const Vec3 L = model.packing.box.size;
    const double strain = std::max(options.strain, 1e-12);
    u_ = strain * std::max({L.x, L.y, L.z});
    v_ = u_ * omega0;
    s_ = strain * model.material.E;
    w_ = strain * omega0;
    ns_ = long(model.spheres());
    nb_ = long(model.bonds.size());
    rotations_ = model.options.law.rotations;
    springs_ = model.options.rotational_spring_factor > 0;
  }

  long size() const {
    return 12 * ns_ + 3 * nb_ + (rotations_ ? 3 * ns_ : 0) + (springs_ ? 3 * nb_ : 0);
  }

  Eigen::VectorXd pack(const DemState& s) const {
    Eigen::VectorXd x(size());
    long k = 0;
    auto put = [&](const Vec3& a, double scale) {
      for (int c = 0; c < 3; ++c) x(k++) = a[c] / scale;
    };
    for (long i = 0; i < ns_; ++i) {
      put(s.u[std::size_t(i)], u_);
      put(s.v[std::size_t(i)], v_);
      const SymTensor& t = s.stress[std::size_t(i)];
      for (double c : {t.xx, t.yy, t.zz, t.yz, t.xz, t.xy}) x(k++) = c / s_;
    }
    for (long b = 0; b < nb_; ++b) put(s.shear_displacement[std::size_t(b)], u_);
    if (rotations_)
      for (long i = 0; i < ns_; ++i) put(s.omega[std::size_t(i)], w_);
    if (springs_)
      for (long b = 0; b < nb_; ++b) put(s.bond_rotation[std::size_t(b)], w_ / v_ * u_);
    return x;
  }

  // reference + scale · x into `s` (which holds a copy of the reference's layout).
  void unpack_add(const Eigen::VectorXd& x, double scale, const DemState& reference,
                  DemState& s) const {
    long k = 0;
    auto get = [&](const Vec3& base, double unit) {
      Vec3 a = base;
      for (int c = 0; c < 3; ++c) a[c] += scale * unit * x(k++);
      return a;
    };
    for (long i = 0; i < ns_; ++i) {
      const std::size_t si = std::size_t(i);
      s.u[si] = get(reference.u[si], u_);
      s.v[si] = get(reference.v[si], v_);
      const SymTensor& t = reference.stress[si];
      double c[6] = {t.xx, t.yy, t.zz, t.yz, t.xz, t.xy};
      for (double& e : c) e += scale * s_ * x(k++);
      s.stress[si] = {c[0], c[1], c[2], c[3], c[4], c[5]};
    }
    for (long b = 0; b < nb_; ++b)
      s.shear_displacement[std::size_t(b)] = get(reference.shear_displacement[std::size_t(b)], u_);
    if (rotations_)
      for (long i = 0; i < ns_; ++i)
        s.omega[std::size_t(i)] = get(reference.omega[std::size_t(i)], w_);
    if (springs_)
      for (long b = 0; b < nb_; ++b)
        s.bond_rotation[std::size_t(b)] =
            get(reference.bond_rotation[std::size_t(b)], w_ / v_ * u_);
  }

  // Removes what the step does not evolve: the platens' prescribed components and, with
  // frictionless platens, the rigid x, y translation and rotation about z of u and of v.
  void project(Eigen::VectorXd& x) const {
    const bool bonded = model_.options.platens == Platens::bonded;
    for (long i = 0; i < ns_; ++i) {
      if (model_.platen[std::size_t(i)] == 0) continue;
      for (long off : {0L, 3L}) {  // u and v
        x(12 * i + off + 2) = 0;
        if (bonded) x(12 * i + off) = x(12 * i + off + 1) = 0;
      }
    }
    if (bonded) return;
    const Vec3 centre = 0.5 * model_.packing.box.size;
    for (long off : {0L, 3L}) {
      double mx = 0, my = 0;
      for (long i = 0; i < ns_; ++i) {
        mx += x(12 * i + off);
        my += x(12 * i + off + 1);
      }
      mx /= double(ns_);
      my /= double(ns_);
      double moment = 0, inertia = 0;
      for (long i = 0; i < ns_; ++i) {
        const Vec3 p = model_.packing.position[std::size_t(i)] - centre;
        x(12 * i + off) -= mx;
        x(12 * i + off + 1) -= my;
        moment += p.x * x(12 * i + off + 1) - p.y * x(12 * i + off);
        inertia += p.x * p.x + p.y * p.y;
      }
      const double psi = inertia > 0 ? moment / inertia : 0.0;
      for (long i = 0; i < ns_; ++i) {
        const Vec3 p = model_.packing.position[std::size_t(i)] - centre;
        x(12 * i + off) += psi * p.y;
        x(12 * i + off + 1) -= psi * p.x;
      }
    }
  }

 private:
  const UcsModel& model_;
  double u_ = 1, v_ = 1, s_ = 1, w_ = 1;
  long ns_ = 0, nb_ = 0;
  bool rotations_ = false, springs_ = false;
};

}  // namespace

StepSpectrum explicit_step_spectrum(const UcsModel& model, const ExplicitOptions& options,
                                    const DemState& reference, const StepSpectrumOptions& o) {
  const ExplicitStepper stepper(model, options);
  const StateVector layout(model, options, stepper.fundamental_omega());
  // One held step from the reference: the base point of the finite differences.
  DemState base = reference;
  stepper.step(base, 0.0, false);
  const Eigen::VectorXd base_x = layout.pack(base);
  constexpr double epsilon = 1e-4;  // of the imposed strain: small against it, far above ulps
  DemState work = reference;
  auto one_step = [&](Eigen::VectorXd y) {
    layout.project(y);
    layout.unpack_add(y, epsilon, reference, work);
    work.platen_travel = reference.platen_travel;
    stepper.step(work, 0.0, false);
    Eigen::VectorXd out = (layout.pack(work) - base_x) / epsilon;
    layout.project(out);
    return out;
  };
  const int k = std::max(1, o.steps_per_application);
  auto k_steps = [&](const Eigen::VectorXd& y) {
    Eigen::VectorXd x = y;
    for (int step = 0; step < k; ++step) x = one_step(x);
    return x;
  };
  Eigen::VectorXd start(layout.size());
  for (long i = 0; i < start.size(); ++i) start(i) = std::sin(1.0 + 0.618 * double(i));
  layout.project(start);
  ArnoldiOptions ao;
  ao.wanted = o.wanted;
  ao.krylov = o.krylov;
  ao.max_restarts = o.max_restarts;
  ao.tolerance = o.tolerance;
  const ArnoldiResult a = leading_eigenpairs(k_steps, start, ao);
  StepSpectrum r;
  r.converged = a.converged;
  r.steps = a.applications * k;
  r.time_step = stepper.time_step();
  for (const Eigenpair& p : a.pairs) {
    // The one-step multiplier: J's Rayleigh quotient on the Ritz vector of J^k.
    const Eigen::VectorXcd Jx =
        one_step(p.vector.real()).cast<std::complex<double>>() +
        std::complex<double>(0, 1) * one_step(p.vector.imag()).cast<std::complex<double>>();
    r.steps += 2;
    r.multipliers.push_back(p.vector.dot(Jx) / p.vector.squaredNorm());
    r.residuals.push_back(p.residual);
  }
  return r;
}

double measured_growth_per_step(const std::vector<ExplicitResult::Check>& history,
                                double floor_factor) {
  const double unmeasurable = std::numeric_limits<double>::quiet_NaN();
  if (history.size() < 3) return unmeasurable;
  const double final_u = history.back().max_displacement;
  if (!(final_u > 0) || !std::isfinite(final_u)) return unmeasurable;
  std::size_t first = history.size() - 1;
  while (first > 0 && history[first - 1].max_displacement >= floor_factor * final_u &&
         std::isfinite(history[first - 1].max_displacement))
    --first;
  const std::size_t n = history.size() - first;
  if (n < 3) return unmeasurable;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = first; i < history.size(); ++i) {
    const double x = double(history[i].step), y = std::log(history[i].max_displacement);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double dn = double(n);
  return (dn * sxy - sx * sy) / (dn * sxx - sx * sx);
}

}  // namespace demfem::dem
