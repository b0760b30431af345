#include "dem/arnoldi.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace demfem::dem {

namespace {

struct Cycle {
  Eigen::MatrixXd V;  // n × (m + 1) orthonormal Krylov basis
  Eigen::MatrixXd H;  // (m + 1) × m upper Hessenberg
  int size = 0;       // m reached (smaller when the space closed)
};

// m steps of Arnoldi with modified Gram-Schmidt and one reorthogonalisation (the basis must stay
// orthogonal to a few ulps for the Ritz residuals to mean anything).
Cycle arnoldi_cycle(const LinearOperator& apply, const Eigen::VectorXd& start, int m,
                    int& applications) {
  const long n = start.size();
  Cycle c;
  c.V = Eigen::MatrixXd::Zero(n, m + 1);
  c.H = Eigen::MatrixXd::Zero(m + 1, m);
  c.V.col(0) = start / start.norm();
  for (int k = 0; k < m; ++k) {
    Eigen::VectorXd w = apply(c.V.col(k));
    ++applications;
    if (w.size() != n) throw std::invalid_argument("Arnoldi: the operator changed the size");
    const double w_norm = w.norm();
    for (int pass = 0; pass < 2; ++pass)
      for (int i = 0; i <= k; ++i) {
        const double h = c.V.col(i).dot(w);
        c.H(i, k) += h;
        w -= h * c.V.col(i);
      }
    c.H(k + 1, k) = w.norm();
    c.size = k + 1;
    // The space closed: A maps it into itself, its Ritz values are exact eigenvalues.
    if (!(c.H(k + 1, k) > 1e-14 * std::max(w_norm, 1e-300))) break;
    c.V.col(k + 1) = w / c.H(k + 1, k);
  }
  return c;
}

}  // namespace

ArnoldiResult leading_eigenpairs(const LinearOperator& apply, const Eigen::VectorXd& start,
                                 const ArnoldiOptions& options) {
  if (!(start.norm() > 0)) throw std::invalid_argument("Arnoldi: the start vector is zero");
  const long n = start.size();
  const int m = int(std::min<long>(options.krylov, n));
  const int wanted = std::min(options.wanted, m);
  ArnoldiResult r;
  Eigen::VectorXd v0 = start;
  for (int cycle = 0; cycle <= options.max_restarts; ++cycle) {
    const Cycle c = arnoldi_cycle(apply, v0, m, r.applications);
    r.cycles = cycle + 1;
    const int k = c.size;
    const Eigen::MatrixXd Hk = c.H.topLeftCorner(k, k);
    const Eigen::EigenSolver<Eigen::MatrixXd> eig(Hk);
    if (eig.info() != Eigen::Success) throw std::runtime_error("Arnoldi: eigensolver failed");
    const Eigen::VectorXcd values = eig.eigenvalues();
    const Eigen::MatrixXcd vectors = eig.eigenvectors();
    std::vector<int> order(static_cast<std::size_t>(k));
    for (int i = 0; i < k; ++i) order[std::size_t(i)] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return std::abs(values(a)) > std::abs(values(b)); });
    r.invariant = k < m;
    const double beta = c.H(k, k - 1);
    r.pairs.clear();
    bool all = true;
    for (int q = 0; q < std::min(wanted, k); ++q) {
      const int i = order[std::size_t(q)];
      Eigen::VectorXcd y = vectors.col(i);
      y /= y.norm();
      Eigenpair p;
      p.value = values(i);
      // |A V y − λ V y| = β |e_kᵀ y| for the unit Ritz vector V y (V orthonormal).
      p.residual =
          r.invariant ? 0.0 : beta * std::abs(y(k - 1)) / std::max(std::abs(p.value), 1e-300);
      p.vector = c.V.leftCols(k).cast<std::complex<double>>() * y;
      all = all && p.residual <= options.tolerance;
      r.pairs.push_back(std::move(p));
    }
    r.converged = all;
    if (all || r.invariant) break;
    // Explicit restart from the sum of the wanted Ritz vectors' real parts (Saad, Numerical
    // Methods for Large Eigenvalue Problems, §6.2): the next cycle starts inside their span.
    v0 = Eigen::VectorXd::Zero(n);
    for (const Eigenpair& p : r.pairs) v0 += p.vector.real();
    if (!(v0.norm() > 0)) v0 = r.pairs.front().vector.imag();
  }
  return r;
}

}  // namespace demfem::dem
