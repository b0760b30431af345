// The leading eigenvalues of a real linear operator, as complex numbers, by the Arnoldi process
// with explicit restarts: the feedback spectrum of the lagged law (docs/dem.md, "Stability").
// A power iteration gives only the dominant modulus; Arnoldi gives the eigenvalues themselves,
// so that a report can say whether 1 is one of them (no fixed point), whether the dominant one
// is a real mode or a complex pair (an oscillation), and at what rate it grows.
#pragma once

#include <Eigen/Dense>

#include <complex>
#include <functional>
#include <vector>

namespace demfem::dem {

struct ArnoldiOptions {
  int wanted = 6;           // eigenvalues of largest modulus to converge
  int krylov = 40;          // Krylov vectors per cycle (> wanted)
  int max_restarts = 8;     // cycles after the first
  double tolerance = 1e-6;  // residual |A x − λ x| / |λ| of each wanted Ritz pair
};

struct Eigenpair {
  std::complex<double> value;
  double residual = 0;      // |A x − λ x| / max(|λ|, tiny), x the unit Ritz vector
  Eigen::VectorXcd vector;  // the Ritz vector (unit length)
};

struct ArnoldiResult {
  std::vector<Eigenpair> pairs;  // by decreasing modulus; complex pairs both listed
  int applications = 0;          // operator applications
  int cycles = 0;
  bool converged = false;  // every wanted pair below the tolerance
  bool invariant = false;  // the Krylov space closed (an exact invariant subspace)
};

using LinearOperator = std::function<Eigen::VectorXd(const Eigen::VectorXd&)>;

// `start` (any nonzero vector of the operator's size) seeds the Krylov space.
ArnoldiResult leading_eigenpairs(const LinearOperator& apply, const Eigen::VectorXd& start,
                                 const ArnoldiOptions& options);

}  // namespace demfem::dem
