// Preconditioned conjugate gradients, shared by the spring solvers (dem/multigrid.h,
// dem/ml_solver.h) so that they differ in the preconditioner only.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace demfem::dem {

struct CgOutcome {
  int iterations = 0;
  double residual = 0;  // ||b - K x|| / ||b||, the true residual at exit
  bool converged = false;
  bool breakdown = false;  // K or the preconditioner found not positive definite
};

// The inner product of the CG vectors. On one process: Eigen's. A distributed solve holds each
// rank's share of the vectors and passes an inner product summed over the ranks, so that every
// rank takes the same steps.
struct LocalInnerProduct {
  double dot(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const { return a.dot(b); }
  double norm(const Eigen::VectorXd& a) const { return a.norm(); }
};

// From the initial guess in x, to ||b - K x|| <= tolerance ||b||. `multiply(p, q)`: q = K p;
// `precondition(r, z)`: z = M r, M symmetric positive definite.
template <class Multiply, class Precondition, class InnerProduct = LocalInnerProduct>
CgOutcome preconditioned_cg(const Multiply& multiply, const Precondition& precondition,
                            const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                            int max_iterations, const InnerProduct& inner = {}) {
  using Vector = Eigen::VectorXd;
  CgOutcome out;
  const double bnorm = inner.norm(b);
  if (x.size() != b.size()) x.setZero(b.size());
  if (bnorm == 0) {
    x.setZero();
    out.converged = true;
    return out;
  }
  Vector r(b.size()), z(b.size()), p, q(b.size());
  multiply(x, q);
  r = b - q;
  out.residual = inner.norm(r) / bnorm;
  if (out.residual <= tolerance) {
    out.converged = true;
    return out;
  }
  precondition(r, z);
  p = z;
  double rz = inner.dot(r, z);
  // A breakdown (p·Kp or r·z not positive, or not finite) means K or the preconditioner is not
  // positive definite: stop at once rather than iterate on it.
  bool breakdown = !(rz > 0);
  while (!breakdown && out.iterations < max_iterations) {
    ++out.iterations;
    multiply(p, q);
    const double pq = inner.dot(p, q);
    if (!(pq > 0) || !std::isfinite(pq)) {
      breakdown = true;
      break;
    }
    const double alpha = rz / pq;
    x += alpha * p;
    r -= alpha * q;
    out.residual = inner.norm(r) / bnorm;
    if (out.residual <= tolerance) break;
    precondition(r, z);
    const double rz_next = inner.dot(r, z);
    if (!(rz_next > 0) || !std::isfinite(rz_next)) {
      breakdown = true;
      break;
    }
    p = z + (rz_next / rz) * p;
    rz = rz_next;
  }
  // The recursively updated residual drifts from the true one near round-off: judge by b − K x.
  multiply(x, q);
  out.residual = inner.norm(b - q) / bnorm;
  out.breakdown = breakdown;
  out.converged = !breakdown && std::isfinite(out.residual) && out.residual <= tolerance;
  return out;
}

}  // namespace demfem::dem
