#include "dem/multigrid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace demfem::dem {

namespace {

using Vector = Eigen::VectorXd;
using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;

// Scalar row access for the setup, on compressed rows or on the first level's blocks.
template <class Visit>
void for_each_entry(const RowMatrix& A, Eigen::Index i, Visit&& visit) {
  for (RowMatrix::InnerIterator it(A, i); it; ++it) visit(it.col(), it.value());
}
template <class Visit>
void for_each_entry(const SymmetricBlockMatrix& A, Eigen::Index i, Visit&& visit) {
  A.for_each_in_row(long(i),
                    [&visit](long column, double value) { visit(Eigen::Index(column), value); });
}
double diagonal_entry(const RowMatrix& A, Eigen::Index i) {
  return A.coeff(i, i);
}
double diagonal_entry(const SymmetricBlockMatrix& A, Eigen::Index i) {
  return A.diagonal(long(i));
}
Eigen::Index row_count(const RowMatrix& A) {
  return A.rows();
}
Eigen::Index row_count(const SymmetricBlockMatrix& A) {
  return Eigen::Index(A.rows());
}

struct Aggregation {
  std::vector<int> of;  // aggregate of each unknown
  int count = 0;
};

// Vaněk's three passes over the strong-connection graph, which is the off-diagonal pattern of
// the filtered operator A_F: (1) an unknown whose strong neighbours are all free seeds an
// aggregate with them; (2) what is left joins the aggregate it is most strongly connected to;
// (3) the remainder forms aggregates with its remaining neighbours.
Aggregation aggregate(const RowMatrix& filtered) {
  const Eigen::Index n = filtered.rows();
  Aggregation g;
  g.of.assign(std::size_t(n), -1);
  auto neighbours = [&filtered](Eigen::Index i, auto&& visit) {
    for (RowMatrix::InnerIterator it(filtered, i); it; ++it)
      if (it.col() != i) visit(int(it.col()), std::abs(it.value()));
  };
  for (Eigen::Index i = 0; i < n; ++i) {
    if (g.of[i] >= 0) continue;
    bool any = false, free = true;
    neighbours(i, [&](int j, double) {
      any = true;
      free = free && g.of[j] < 0;
    });
    if (!any || !free) continue;
    g.of[i] = g.count;
    neighbours(i, [&](int j, double) { g.of[j] = g.count; });
    ++g.count;
  }
  std::vector<int> joined(g.of);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (g.of[i] >= 0) continue;
    double best = 0;
    neighbours(i, [&](int j, double a) {
      if (g.of[j] >= 0 && a > best) {
        best = a;
        joined[i] = g.of[j];
      }
    });
  }
  g.of = std::move(joined);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (g.of[i] >= 0) continue;
    g.of[i] = g.count;
    neighbours(i, [&](int j, double) {
      if (g.of[j] < 0) g.of[j] = g.count;
    });
    ++g.count;
  }
  return g;
}

// Gustavson's scatter of one sparse row: each entry sums its terms in the order they come, the
// first one assigned, so a product built from it keeps every structural entry and sums as a
// plain row-by-row product does (increasing k along the left factor's row).
class RowAccumulator {
 public:
  explicit RowAccumulator(Eigen::Index columns)
      : mark_(std::size_t(columns), -1), sum_(std::size_t(columns)) {}
  void clear() {
    ++row_;
    columns_.clear();
  }
  void add(Eigen::Index j, double term) {
    const std::size_t k = std::size_t(j);
    if (mark_[k] != row_) {
      mark_[k] = row_;
      sum_[k] = term;
      columns_.push_back(int(j));
    } else {
      sum_[k] += term;
    }
  }
  std::size_t size() const { return columns_.size(); }
  const std::vector<int>& sorted_columns() {
    std::sort(columns_.begin(), columns_.end());
    return columns_;
  }
  double operator[](int j) const { return sum_[std::size_t(j)]; }

 private:
  std::vector<long> mark_;
  std::vector<double> sum_;
  std::vector<int> columns_;
  long row_ = -1;
};

// Row r of C = row rows[r] of A B, into storage of the exact size (a first pass counts): Eigen's
// product of row-major matrices holds three copies of its result (unsorted, its transpose, the
// result).
template <class Rows>
void rows_product(const Rows& A, const std::vector<int>& rows, const RowMatrix& B,
                  RowAccumulator& row, RowMatrix& C) {
  auto scatter = [&](int i) {
    row.clear();
    for_each_entry(A, i, [&](Eigen::Index k, double a) {
      for (RowMatrix::InnerIterator b(B, k); b; ++b) row.add(b.col(), b.value() * a);
    });
  };
  Eigen::Index entries = 0;
  for (int i : rows) {
    scatter(i);
    entries += Eigen::Index(row.size());
  }
  C.resize(Eigen::Index(rows.size()), B.cols());
  C.reserve(entries);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    scatter(rows[r]);
    C.startVec(Eigen::Index(r));
    for (int j : row.sorted_columns()) C.insertBack(Eigen::Index(r), j) = row[j];
  }
  C.finalize();
}

// Rows of a sparse matrix gathered block by block, then copied into one compressed matrix.
struct RowBlock {
  std::vector<int> length;
  std::vector<int> column;
  std::vector<double> value;
};

void concatenate(std::vector<RowBlock>& blocks, Eigen::Index cols, RowMatrix& G) {
  Eigen::Index rows = 0, entries = 0;
  for (const RowBlock& b : blocks) {
    rows += Eigen::Index(b.length.size());
    entries += Eigen::Index(b.column.size());
  }
  G.resize(rows, cols);
  G.resizeNonZeros(entries);
  int* outer = G.outerIndexPtr();
  Eigen::Index row = 0, at = 0;
  for (RowBlock& b : blocks) {
    for (int length : b.length) {
      outer[row + 1] = outer[row] + length;
      ++row;
    }
    std::copy(b.column.begin(), b.column.end(), G.innerIndexPtr() + at);
    std::copy(b.value.begin(), b.value.end(), G.valuePtr() + at);
    at += Eigen::Index(b.column.size());
    b = RowBlock();  // freed as soon as copied
  }
}

// G = P^T (A P), a block of coarse rows at a time, each from the rows of A P it reads, computed
// for the block and freed after it: A P whole is as large as A (1 GB at 10^6 spheres), an eighth
// of it is not. The rows of A P and the sums of G are those of the two products one after the
// other (each G_IJ sums over the fine rows in increasing order), so G is the same to the bit; a
// fine row read by two blocks is computed twice.
template <class Rows>
void galerkin_product(const Rows& A, const RowMatrix& P, long block_rows_at_least, RowMatrix& G) {
  const RowMatrix R = P.transpose();
  const Eigen::Index n = row_count(A), coarse = P.cols();
  const std::size_t block_rows = std::size_t(std::max(long(n) / 8 + 1, block_rows_at_least));
  RowAccumulator fine_row(coarse), coarse_row(coarse);
  std::vector<Eigen::Index> seen(std::size_t(n), -1);   // the block that last read fine row i
  std::vector<int> local(static_cast<std::size_t>(n));  // fine row i's row in the block's A P
  std::vector<int> rows;
  std::vector<RowBlock> blocks;
  RowMatrix AP;
  for (Eigen::Index first = 0, last = 0; first < coarse; first = last) {
    rows.clear();
    for (; last < coarse && (last == first || rows.size() < block_rows); ++last)
      for (RowMatrix::InnerIterator r(R, last); r; ++r)
        if (seen[std::size_t(r.col())] != first) {
          seen[std::size_t(r.col())] = first;
          rows.push_back(int(r.col()));
        }
    std::sort(rows.begin(), rows.end());  // A read in order
    for (std::size_t k = 0; k < rows.size(); ++k) local[std::size_t(rows[k])] = int(k);
    rows_product(A, rows, P, fine_row, AP);
    RowBlock& b = blocks.emplace_back();
    for (Eigen::Index I = first; I < last; ++I) {
      coarse_row.clear();
      for (RowMatrix::InnerIterator r(R, I); r; ++r)
        for (RowMatrix::InnerIterator ap(AP, local[std::size_t(r.col())]); ap; ++ap)
          coarse_row.add(ap.col(), ap.value() * r.value());
      b.length.push_back(int(coarse_row.size()));
      for (int j : coarse_row.sorted_columns()) {
        b.column.push_back(j);
        b.value.push_back(coarse_row[j]);
      }
    }
    b.column.shrink_to_fit();
    b.value.shrink_to_fit();
  }
  RowMatrix().swap(AP);  // assigning an empty matrix would keep the storage
  concatenate(blocks, coarse, G);
}

// G = (G + G^T) / 2 with the zeros dropped: the Galerkin product is symmetric to round-off only,
// and the coarsest factor reads one triangle, the smoother both. In place when the pattern is
// symmetric (it is, for P^T A P of a symmetric A): no transposed copy and no sum beside G.
void symmetrise(RowMatrix& G) {
  G.makeCompressed();
  const Eigen::Index n = G.rows();
  const int* outer = G.outerIndexPtr();
  const int* inner = G.innerIndexPtr();
  double* value = G.valuePtr();
  // (j, i) for each stored (i, j), j > i; −1 where G lacks it.
  auto mirror = [&](Eigen::Index i, int j) {
    const int* at = std::lower_bound(inner + outer[j], inner + outer[j + 1], int(i));
    return at != inner + outer[j + 1] && *at == i ? long(at - inner) : -1L;
  };
  bool symmetric_pattern = G.rows() == G.cols();
  for (Eigen::Index i = 0; i < n && symmetric_pattern; ++i)
    for (int k = outer[i]; k < outer[i + 1] && symmetric_pattern; ++k)
      symmetric_pattern = inner[k] <= i || mirror(i, inner[k]) >= 0;
  if (symmetric_pattern) {
    for (Eigen::Index i = 0; i < n; ++i)
      for (int k = outer[i]; k < outer[i + 1]; ++k)
        if (inner[k] > i) {
          const long t = mirror(i, inner[k]);
          value[k] = value[t] = 0.5 * (value[k] + value[t]);
        }
  } else {
    G = 0.5 * (G + RowMatrix(G.transpose()));  // not reached for a Galerkin product
  }
  G.prune(0.0);
  G.data().squeeze();
}

// Either triangle or both: square, one node numbering an unknown, increasing and non-negative.
template <class Matrix>
void check_numbering(const Matrix& A, const std::vector<long>& node_dof) {
  const Eigen::Index n = A.rows();
  if (A.cols() != n || Eigen::Index(node_dof.size()) != n)
    throw std::invalid_argument("block matrix: matrix and numbering disagree in size");
  for (std::size_t d = 1; d < node_dof.size(); ++d)
    if (!(node_dof[d] > node_dof[d - 1]))
      throw std::invalid_argument("block matrix: the node numbering is not increasing");
  if (n > 0 && node_dof.front() < 0)
    throw std::invalid_argument("block matrix: a negative node numbering");
}

}  // namespace

SymmetricBlockMatrix::SymmetricBlockMatrix(const RowMatrix& A, const std::vector<long>& node_dof)
    : node_dof_(node_dof) {
  const Eigen::Index n = A.rows();
  check_numbering(A, node_dof);
  const long nodes = n > 0 ? node_dof.back() / 3 + 1 : 0;
  row_start_.assign(std::size_t(nodes) + 1, 0);
  // The free unknowns of a node are consecutive (increasing numbering): [first[i], first[i+1]).
  std::vector<long> first(std::size_t(nodes) + 1, n);
  for (Eigen::Index d = n - 1; d >= 0; --d) first[std::size_t(node_dof[d] / 3)] = d;
  for (long i = nodes - 1; i >= 0; --i) first[i] = std::min(first[i], first[i + 1]);
  // Pass 1: each node's neighbour nodes (sorted, unique); pass 2: the values.
  std::vector<int> neighbours;
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      column_.resize(std::size_t(row_start_.back()));
      value_.assign(std::size_t(row_start_.back()), {0, 0, 0, 0, 0, 0});
    }
    for (long i = 0; i < nodes; ++i) {
      neighbours.clear();
      for (long d = first[i]; d < first[i + 1]; ++d)
        for (RowMatrix::InnerIterator it(A, d); it; ++it)
          neighbours.push_back(int(node_dof[std::size_t(it.col())] / 3));
      std::sort(neighbours.begin(), neighbours.end());
      neighbours.erase(std::unique(neighbours.begin(), neighbours.end()), neighbours.end());
      if (pass == 0) {
        row_start_[i + 1] = row_start_[i] + long(neighbours.size());
        continue;
      }
      std::copy(neighbours.begin(), neighbours.end(), column_.begin() + row_start_[i]);
      std::vector<std::array<char, 9>> seen(neighbours.size(), std::array<char, 9>{});
      std::vector<std::array<double, 9>> full(neighbours.size(), std::array<double, 9>{});
      for (long d = first[i]; d < first[i + 1]; ++d) {
        const int a = int(node_dof[std::size_t(d)] % 3);
        for (RowMatrix::InnerIterator it(A, d); it; ++it) {
          const long c = node_dof[std::size_t(it.col())];
          const std::size_t k =
              std::size_t(std::lower_bound(neighbours.begin(), neighbours.end(), int(c / 3)) -
                          neighbours.begin());
          full[k][3 * a + c % 3] = it.value();
          seen[k][3 * a + c % 3] = 1;
        }
      }
      static constexpr int row_of[6] = {0, 1, 2, 1, 0, 0}, col_of[6] = {0, 1, 2, 2, 2, 1};
      // A spring block is symmetric to round-off: its (a, b) and (b, a) entries multiply the
      // same three factors in another order; their mean is kept. An entry that a supported
      // component leaves out on one side is taken from the other: where it would be read, it
      // meets a zero of x or lands in a row that is not returned.
      for (std::size_t k = 0; k < neighbours.size(); ++k) {
        double largest = 0;
        for (double v : full[k]) largest = std::max(largest, std::abs(v));
        double* block = value_[std::size_t(row_start_[i]) + k].data();
        for (int e = 0; e < 6; ++e) {
          const int ab = 3 * row_of[e] + col_of[e], ba = 3 * col_of[e] + row_of[e];
          if (seen[k][ab] && seen[k][ba]) {
            if (std::abs(full[k][ab] - full[k][ba]) > 1e-12 * largest)
              throw std::invalid_argument("block matrix: a 3x3 block is not symmetric (node " +
                                          std::to_string(i) + ", neighbour " +
                                          std::to_string(neighbours[k]) + ")");
            block[e] = 0.5 * (full[k][ab] + full[k][ba]);
          } else {
            block[e] = seen[k][ab] ? full[k][ab] : full[k][ba];
          }
        }
      }
    }
  }
  index_dofs();
}

void SymmetricBlockMatrix::index_dofs() {
  const long nodes = long(row_start_.size()) - 1;
  dof_of_.assign(std::size_t(3 * std::max(nodes, 0L)), -1);
  for (std::size_t d = 0; d < node_dof_.size(); ++d) dof_of_[std::size_t(node_dof_[d])] = long(d);
  x3_ = Eigen::VectorXd::Zero(3 * nodes);
  y3_ = Eigen::VectorXd::Zero(3 * nodes);
}

SymmetricBlockMatrix SymmetricBlockMatrix::from_lower(const Eigen::SparseMatrix<double>& lower,
                                                      const std::vector<long>& node_dof) {
  using ColMatrix = Eigen::SparseMatrix<double>;
  const Eigen::Index n = lower.rows();
  check_numbering(lower, node_dof);
  SymmetricBlockMatrix m;
  m.node_dof_ = node_dof;
  const long nodes = n > 0 ? node_dof.back() / 3 + 1 : 0;
  std::vector<long> first(std::size_t(nodes) + 1, n);
  for (Eigen::Index d = n - 1; d >= 0; --d) first[std::size_t(node_dof[d] / 3)] = d;
  for (long i = nodes - 1; i >= 0; --i) first[i] = std::min(first[i], first[i + 1]);
  // The lower triangle's block pattern at node c: the nodes r >= c its columns reach.
  std::vector<int> reach;
  auto lower_neighbours = [&](long c) {
    reach.clear();
    for (long d = first[c]; d < first[c + 1]; ++d)
      for (ColMatrix::InnerIterator it(lower, d); it; ++it)
        if (it.row() >= d) reach.push_back(int(node_dof[std::size_t(it.row())] / 3));
    std::sort(reach.begin(), reach.end());
    reach.erase(std::unique(reach.begin(), reach.end()), reach.end());
  };
  // Node i's blocks: the nodes j < i whose lower pattern reaches i, then its own lower pattern
  // (ascending either way, as the scalar rows give them).
  std::vector<long> count(std::size_t(nodes), 0);
  for (long c = 0; c < nodes; ++c) {
    lower_neighbours(c);
    count[std::size_t(c)] += long(reach.size());
    for (int r : reach)
      if (r != c) ++count[std::size_t(r)];
  }
  m.row_start_.assign(std::size_t(nodes) + 1, 0);
  for (long i = 0; i < nodes; ++i) m.row_start_[i + 1] = m.row_start_[i] + count[std::size_t(i)];
  m.column_.resize(std::size_t(m.row_start_.back()));
  m.value_.assign(std::size_t(m.row_start_.back()), {0, 0, 0, 0, 0, 0});
  std::vector<long> cursor(m.row_start_.begin(), m.row_start_.end() - 1);
  std::vector<std::array<double, 9>> full;  // A(r a, c b) at [3a + b], for each r reached
  std::vector<std::array<char, 9>> seen;
  static constexpr int row_of[6] = {0, 1, 2, 1, 0, 0}, col_of[6] = {0, 1, 2, 2, 2, 1};
  for (long c = 0; c < nodes; ++c) {
    lower_neighbours(c);
    full.assign(reach.size(), std::array<double, 9>{});
    seen.assign(reach.size(), std::array<char, 9>{});
    for (long d = first[c]; d < first[c + 1]; ++d) {
      const int b = int(node_dof[std::size_t(d)] % 3);
      for (ColMatrix::InnerIterator it(lower, d); it; ++it) {
        if (it.row() < d) continue;
        const long rd = node_dof[std::size_t(it.row())];
        const std::size_t k =
            std::size_t(std::lower_bound(reach.begin(), reach.end(), int(rd / 3)) - reach.begin());
        full[k][std::size_t(3 * (rd % 3) + b)] = it.value();
        seen[k][std::size_t(3 * (rd % 3) + b)] = 1;
      }
    }
    for (std::size_t k = 0; k < reach.size(); ++k) {
      const long r = reach[k];
      double largest = 0;
      for (double v : full[k]) largest = std::max(largest, std::abs(v));
      // Slot (p, q) of block (r, c) seen from row r: A(r p, c q) and its mirror A(r q, c p);
      // on the diagonal block only the lower one is stored (p >= q), and it is its own mirror.
      std::array<double, 6> block{};
      for (int e = 0; e < 6; ++e) {
        const int p = row_of[e], q = col_of[e];
        int ab = 3 * p + q, ba = 3 * q + p;
        if (r == c) ab = ba = 3 * std::max(p, q) + std::min(p, q);
        if (seen[k][ab] && seen[k][ba]) {
          if (std::abs(full[k][ab] - full[k][ba]) > 1e-12 * largest)
            throw std::invalid_argument("block matrix: a 3x3 block is not symmetric (node " +
                                        std::to_string(r) + ", neighbour " + std::to_string(c) +
                                        ")");
          block[std::size_t(e)] = 0.5 * (full[k][ab] + full[k][ba]);
        } else {
          block[std::size_t(e)] = seen[k][ab] ? full[k][ab] : full[k][ba];
        }
      }
      const long at_c = cursor[std::size_t(c)]++;
      m.column_[std::size_t(at_c)] = int(r);
      m.value_[std::size_t(at_c)] = block;
      if (r != c) {
        const long at_r = cursor[std::size_t(r)]++;
        m.column_[std::size_t(at_r)] = int(c);
        m.value_[std::size_t(at_r)] = block;
      }
    }
  }
  m.index_dofs();
  return m;
}

double SymmetricBlockMatrix::bytes() const {
  return double(column_.size()) * (sizeof(int) + sizeof(std::array<double, 6>)) +
         double(row_start_.size() + node_dof_.size() + dof_of_.size()) * sizeof(long) +
         double(x3_.size() + y3_.size()) * sizeof(double);
}

void SymmetricBlockMatrix::multiply(const Eigen::VectorXd& x, Eigen::VectorXd& y) const {
  const long n = rows(), nodes = long(row_start_.size()) - 1;
  double* x3 = x3_.data();
  double* y3 = y3_.data();
  for (long d = 0; d < n; ++d) x3[node_dof_[std::size_t(d)]] = x(d);
#pragma omp parallel for schedule(static) if (nodes > 4096)
  for (long i = 0; i < nodes; ++i) {
    double sx = 0, sy = 0, sz = 0;
    for (long k = row_start_[i]; k < row_start_[i + 1]; ++k) {
      const std::array<double, 6>& v = value_[std::size_t(k)];
      const double* u = x3 + 3 * long(column_[std::size_t(k)]);
      sx += v[0] * u[0] + v[5] * u[1] + v[4] * u[2];
      sy += v[5] * u[0] + v[1] * u[1] + v[3] * u[2];
      sz += v[4] * u[0] + v[3] * u[1] + v[2] * u[2];
    }
    y3[3 * i] = sx;
    y3[3 * i + 1] = sy;
    y3[3 * i + 2] = sz;
  }
  y.resize(n);
  for (long d = 0; d < n; ++d) y(d) = y3[node_dof_[std::size_t(d)]];
}

void MultigridSolver::check_options(const MultigridOptions& options) const {
  if (options.smoothing_degree < 1 || !(options.smoothing_range > 1) ||
      options.coarsest_unknowns < 1 || options.max_levels < 1 || !(options.strength >= 0) ||
      options.galerkin_block_rows < 1)
    throw std::invalid_argument(
        "multigrid: options out of range (smoothing_degree >= 1, smoothing_range > 1, "
        "coarsest_unknowns >= 1, max_levels >= 1, strength >= 0, galerkin_block_rows >= 1)");
}

// The last level is solved directly.
void MultigridSolver::make_coarsest(const RowMatrix& A) {
  coarsest_.compute(Eigen::SparseMatrix<double>(A));
  if (coarsest_.info() != Eigen::Success)
    throw std::invalid_argument("multigrid: the coarsest operator is not positive definite");
}

MultigridSolver::MultigridSolver(Eigen::SparseMatrix<double>&& lower,
                                 const std::vector<int>& component,
                                 const std::vector<long>& node_dof, const MultigridOptions& options)
    : options_(options) {
  if (lower.rows() != lower.cols() || Eigen::Index(component.size()) != lower.rows())
    throw std::invalid_argument("multigrid: matrix and component labels disagree in size");
  check_options(options);
  const Eigen::Index n = lower.rows();
  // One level (its factor, no products with A) or scalar rows asked for: the scalar setup.
  if (!options.block_first_level || n <= options.coarsest_unknowns || options.max_levels < 2) {
    RowMatrix A = lower.selfadjointView<Eigen::Lower>();
    Eigen::SparseMatrix<double>().swap(lower);
    build_levels(A, component);
    return;
  }
  // The blocks straight from the lower triangle, and the first level's setup on them: the
  // scalar first level (both triangles, 1.1 GB at 10^6 spheres) is never formed.
  blocks_ = SymmetricBlockMatrix::from_lower(lower, node_dof);
  Eigen::SparseMatrix<double>().swap(lower);  // assigning an empty matrix would keep the storage
  std::vector<int> comp = component;
  Level& first = levels_.emplace_back();
  RowMatrix next;
  if (!coarsen(blocks_, first, comp, next)) {
    // The aggregation does not coarsen: one level, factored from scalar rows after all.
    RowMatrix A(n, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      A.startVec(i);
      for_each_entry(blocks_, i, [&](Eigen::Index j, double a) { A.insertBack(i, j) = a; });
    }
    A.finalize();
    blocks_ = SymmetricBlockMatrix();
    first.A.swap(A);
    make_coarsest(first.A);
    return;
  }
  build_levels(next, std::move(comp));
}

MultigridSolver::MultigridSolver(const Eigen::SparseMatrix<double>& lower,
                                 const std::vector<int>& component, const MultigridOptions& options)
    : MultigridSolver(Eigen::SparseMatrix<double>(lower), component, options) {}

// Every matrix changes hands by swap(): Eigen 3.4's std::move of a sparse matrix is a deep copy,
// which at 10^6 spheres held the first level twice through its setup.
MultigridSolver::MultigridSolver(Eigen::SparseMatrix<double>&& lower,
                                 const std::vector<int>& component, const MultigridOptions& options)
    : options_(options) {
  if (lower.rows() != lower.cols() || Eigen::Index(component.size()) != lower.rows())
    throw std::invalid_argument("multigrid: matrix and component labels disagree in size");
  check_options(options);
  RowMatrix A = lower.selfadjointView<Eigen::Lower>();
  Eigen::SparseMatrix<double>().swap(lower);  // the full first level replaces it
  build_levels(A, component);
}

void MultigridSolver::build_levels(RowMatrix& A, std::vector<int> comp) {
  for (;;) {
    Level& l = levels_.emplace_back();
    l.A.swap(A);
    l.A.makeCompressed();
    const bool last =
        l.A.rows() <= options_.coarsest_unknowns || int(levels_.size()) >= options_.max_levels;
    if (last) {
      l.rows = long(l.A.rows());
      l.nonzeros = long(l.A.nonZeros());
      l.inverse_diagonal.resize(l.A.rows());
      for (Eigen::Index i = 0; i < l.A.rows(); ++i) {
        const double d = l.A.coeff(i, i);
        if (!(d > 0)) throw std::invalid_argument("multigrid: the matrix is not positive definite");
        l.inverse_diagonal(i) = 1.0 / d;
      }
      make_coarsest(l.A);
      return;
    }
    if (!coarsen(l.A, l, comp, A)) {
      make_coarsest(l.A);
      return;
    }
  }
}

template <class Rows>
bool MultigridSolver::coarsen(const Rows& A, Level& l, std::vector<int>& comp, RowMatrix& next) {
  const Eigen::Index n = row_count(A);
  l.rows = long(n);
  l.inverse_diagonal.resize(n);
  Vector diagonal(n);
  long nonzeros = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double d = diagonal_entry(A, i);
    if (!(d > 0)) throw std::invalid_argument("multigrid: the matrix is not positive definite");
    diagonal(i) = d;
    l.inverse_diagonal(i) = 1.0 / d;
  }
  // The smoother's interval must cover the whole spectrum of D^-1 A (Chebyshev diverges
  // above it): the Gershgorin bound, exact enough on diagonally dominant spring networks.
  for (Eigen::Index i = 0; i < n; ++i) {
    double row = 0;
    for_each_entry(A, i, [&](Eigen::Index, double a) {
      row += std::abs(a);
      ++nonzeros;
    });
    l.lambda_max = std::max(l.lambda_max, row * l.inverse_diagonal(i));
  }
  l.nonzeros = nonzeros;

  // Strong connections within one component, and the filtered operator A_F: weak and
  // cross-component entries lumped into the diagonal, so that A_F keeps each component's
  // constant in its kernel. Built row by row in place (the rows come in order). A stored zero
  // (the Galerkin product leaves some) is no connection.
  auto strong_entry = [&](Eigen::Index i, Eigen::Index j, double a) {
    return a != 0 && comp[j] == comp[i] &&
           std::abs(a) >= options_.strength * std::sqrt(diagonal(i) * diagonal(j));
  };
  // The filtered operator lives only until P is built (at 10^6 spheres it is as large as
  // the first level): a scope of its own, left early when the aggregation no longer coarsens.
  Aggregation g;
  {
    RowMatrix AF(n, n);
    {
      Eigen::Index entries = 0;  // reserve exactly: A_F is a third of A on diagonal bonds
      for (Eigen::Index i = 0; i < n; ++i)
        for_each_entry(
            A, i, [&](Eigen::Index j, double a) { entries += j == i || strong_entry(i, j, a); });
      AF.reserve(entries);
    }
    for (Eigen::Index i = 0; i < n; ++i) {
      double lumped = 0;
      for_each_entry(A, i, [&](Eigen::Index j, double a) {
        if (j != i && !strong_entry(i, j, a)) lumped += a;
      });
      AF.startVec(i);
      for_each_entry(A, i, [&](Eigen::Index j, double a) {
        if (j == i) {
          AF.insertBack(i, j) = a + lumped;
        } else if (strong_entry(i, j, a)) {
          AF.insertBack(i, j) = a;
        }
      });
    }
    AF.finalize();
    g = aggregate(AF);
    if (g.count >= n || double(g.count) > 0.8 * double(n)) return false;  // no longer coarsening
    // ω = 4 / (3 λmax(D_F^-1 A_F)), λmax bounded by Gershgorin like the smoother's: an
    // underestimate would over-smooth the prolongator.
    Vector inverse_filtered(n);
    double filtered_lambda = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d = AF.coeff(i, i);
      if (!(d > 0))
        throw std::invalid_argument("multigrid: a filtered diagonal entry is not positive");
      inverse_filtered(i) = 1.0 / d;
      double row = 0;
      for (RowMatrix::InnerIterator it(AF, i); it; ++it) row += std::abs(it.value());
      filtered_lambda = std::max(filtered_lambda, row / d);
    }
    const double omega = 4.0 / (3.0 * filtered_lambda);

    // P = (I − ω D_F^-1 A_F) P_tent, P_tent(i, agg(i)) = 1: unnormalised, so that each
    // component's constant is the near-kernel on every level (the coarse constant interpolates
    // to the fine one) and the lumping above stays exact there; each row's entries merged by
    // aggregate.
    l.P.resize(n, g.count);
    l.P.reserve(AF.nonZeros());
    std::vector<std::pair<int, double>> row;
    for (Eigen::Index i = 0; i < n; ++i) {
      row.clear();
      row.emplace_back(g.of[i], 1.0);
      for (RowMatrix::InnerIterator it(AF, i); it; ++it) {
        const int a = g.of[it.col()];
        row.emplace_back(a, -omega * inverse_filtered(i) * it.value());
      }
      std::sort(row.begin(), row.end(),
                [](const auto& x, const auto& y) { return x.first < y.first; });
      l.P.startVec(i);
      for (std::size_t k = 0; k < row.size();) {
        double v = 0;
        const int a = row[k].first;
        for (; k < row.size() && row[k].first == a; ++k) v += row[k].second;
        if (v != 0) l.P.insertBack(i, a) = v;
      }
    }
    l.P.finalize();
    l.P.data().squeeze();  // reserved for A_F's entries: give back what P did not use
  }
  {
    // P^T A P, with no R kept (the V-cycle restricts by P^T directly: the same sums in the
    // same order).
    RowMatrix galerkin;
    galerkin_product(A, l.P, options_.galerkin_block_rows, galerkin);
    symmetrise(galerkin);
    next.swap(galerkin);
  }
  std::vector<int> coarse_comp(g.count);
  for (Eigen::Index i = 0; i < n; ++i) coarse_comp[g.of[i]] = comp[i];
  comp = std::move(coarse_comp);
  return true;
}

double MultigridSolver::operator_complexity() const {
  double sum = 0;
  for (const Level& l : levels_) sum += double(l.nonzeros);
  return sum / double(levels_.front().nonzeros);
}

// Chebyshev iteration on D^-1 A over [λmax / range, λmax] (Saad, Iterative Methods, Alg. 12.1):
// damps the upper part of the spectrum, which the coarse levels cannot represent.
void MultigridSolver::smooth(std::size_t level, const Vector& b, Vector& x, bool from_zero) const {
  const Level& l = levels_[level];
  const double hi = l.lambda_max, lo = hi / options_.smoothing_range;
  const double theta = 0.5 * (hi + lo), delta = 0.5 * (hi - lo), sigma = theta / delta;
  Vector r = b, Ad;
  if (!from_zero) {
    multiply(level, x, Ad);
    r -= Ad;
  }
  Vector d = l.inverse_diagonal.cwiseProduct(r) / theta;
  double rho_old = 1.0 / sigma;
  for (int k = 1;; ++k) {
    x += d;
    if (k >= options_.smoothing_degree) break;
    multiply(level, d, Ad);
    r -= Ad;
    const double rho = 1.0 / (2.0 * sigma - rho_old);
    d = (rho * rho_old) * d + (2.0 * rho / delta) * l.inverse_diagonal.cwiseProduct(r);
    rho_old = rho;
  }
}

void MultigridSolver::vcycle(std::size_t level, const Vector& b, Vector& x) const {
  const Level& l = levels_[level];
  if (level + 1 == levels_.size()) {
    x = coarsest_.solve(b);
    return;
  }
  x.setZero(b.size());
  smooth(level, b, x, true);
  Vector Ax;
  multiply(level, x, Ax);
  const Vector coarse_b = l.P.transpose() * (b - Ax);
  Vector coarse_x;
  vcycle(level + 1, coarse_b, coarse_x);
  x.noalias() += l.P * coarse_x;
  smooth(level, b, x, false);
}

void MultigridSolver::multiply(std::size_t level, const Vector& x, Vector& y) const {
  if (level == 0 && blocked_first_level())
    blocks_.multiply(x, y);
  else
    y.noalias() = levels_[level].A * x;
}

void MultigridSolver::precondition(const Vector& r, Vector& z) const {
  vcycle(0, r, z);
}

CgOutcome MultigridSolver::solve(const Vector& b, Vector& x, double tolerance,
                                 int max_iterations) const {
  return preconditioned_cg([this](const Vector& p, Vector& q) { multiply(0, p, q); },
                           [this](const Vector& r, Vector& z) { vcycle(0, r, z); }, b, x, tolerance,
                           max_iterations);
}

}  // namespace demfem::dem
