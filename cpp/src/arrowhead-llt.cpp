// BSD 3-Clause License.
#include "crocoddyl_cqdc/arrowhead-llt.hpp"

#include <algorithm>
#include <cmath>

namespace cqdc {

namespace {

// Unrolls the loop that follows completely when its trip count is known at
// compile time (-O2 does not by itself): a reordering of nothing, the
// arithmetic stays as written.
#define CQDC_UNROLL _Pragma("GCC unroll 8")

// In-place lower Cholesky factor of the leading k x k block of A (the upper
// triangle is not read), its diagonal inverted; false when a pivot is not
// positive. The blocks are 1 to 6 wide: plain loops on raw columns beat
// Eigen's dynamic-size kernels there (measured: 3 times). K > 0 fixes k at
// compile time (the loops unroll, CQDC_UNROLL; the arithmetic and its
// order are those of K = 0, so the results are bit for bit the same).
template <int K>
bool choleskyInPlace(double* A, const Eigen::Index lda, const Eigen::Index size) {
  const Eigen::Index k = K > 0 ? K : size;
  CQDC_UNROLL
  for (Eigen::Index j = 0; j < k; ++j) {
    double* col_j = A + j * lda;
    double d = col_j[j];
    CQDC_UNROLL
    for (Eigen::Index c = 0; c < j; ++c) d -= A[c * lda + j] * A[c * lda + j];
    if (!(d > 0.)) return false;
    const double inv = 1. / std::sqrt(d);
    col_j[j] = inv;
    CQDC_UNROLL
    for (Eigen::Index i = j + 1; i < k; ++i) {
      double value = col_j[i];
      CQDC_UNROLL
      for (Eigen::Index c = 0; c < j; ++c) value -= A[c * lda + i] * A[c * lda + j];
      col_j[i] = value * inv;
    }
  }
  return true;
}

// y <- L^-1 y and y <- L^-T y for a factor of choleskyInPlace.
template <int K>
EIGEN_ALWAYS_INLINE void forward(const double* L, const Eigen::Index lda, const Eigen::Index size,
             double* y) {
  const Eigen::Index k = K > 0 ? K : size;
  CQDC_UNROLL
  for (Eigen::Index i = 0; i < k; ++i) {
    double value = y[i];
    CQDC_UNROLL
    for (Eigen::Index c = 0; c < i; ++c) value -= L[c * lda + i] * y[c];
    y[i] = value * L[i * lda + i];
  }
}

template <int K>
EIGEN_ALWAYS_INLINE void backward(const double* L, const Eigen::Index lda, const Eigen::Index size,
              double* y) {
  const Eigen::Index k = K > 0 ? K : size;
  CQDC_UNROLL
  for (Eigen::Index i = k - 1; i >= 0; --i) {
    const double* col_i = L + i * lda;
    double value = y[i];
    CQDC_UNROLL
    for (Eigen::Index c = i + 1; c < k; ++c) value -= col_i[c] * y[c];
    y[i] = value * col_i[i];
  }
}

// One block's part of compute: its factor L = chol(H_gg), its coupling
// E = L^-1 H_gs and the update S -= E'E of the separator's lower triangle.
// NS > 0 fixes the separator's size as K does the block's.
template <int K, int NS>
bool factorBlock(const MatrixXd& H, const std::vector<int>& block,
                 const std::vector<int>& separator, double* L, double* E,
                 double* S) {
  const Eigen::Index k = K > 0 ? K : static_cast<Eigen::Index>(block.size());
  const Eigen::Index ns =
      NS > 0 ? NS : static_cast<Eigen::Index>(separator.size());
  for (Eigen::Index b = 0; b < k; ++b)
    for (Eigen::Index a = b; a < k; ++a) L[b * k + a] = H(block[a], block[b]);
  if (!choleskyInPlace<K>(L, k, k)) return false;
  for (Eigen::Index s = 0; s < ns; ++s) {
    double* column = E + s * k;
    CQDC_UNROLL
    for (Eigen::Index a = 0; a < k; ++a) column[a] = H(block[a], separator[s]);
    forward<K>(L, k, k, column);
  }
  for (Eigen::Index t = 0; t < ns; ++t) {
    const double* et = E + t * k;
    for (Eigen::Index s = t; s < ns; ++s) {
      const double* es = E + s * k;
      double value = 0.;
      CQDC_UNROLL
      for (Eigen::Index a = 0; a < k; ++a) value += es[a] * et[a];
      S[t * ns + s] -= value;
    }
  }
  return true;
}

// The four-joint fingers' blocks and the free object's (6) or a hinge's (1)
// separator at compile-time sizes, others at run time.
bool factorBlockAnySize(const MatrixXd& H, const std::vector<int>& block,
                        const std::vector<int>& separator, double* L, double* E,
                        double* S) {
  if (block.size() == 4 && separator.size() == 6)
    return factorBlock<4, 6>(H, block, separator, L, E, S);
  if (block.size() == 4 && separator.size() == 1)
    return factorBlock<4, 1>(H, block, separator, L, E, S);
  return factorBlock<0, 0>(H, block, separator, L, E, S);
}

void forwardAnySize(const double* L, const Eigen::Index k, double* y) {
  if (k == 4) return forward<4>(L, 4, 4, y);
  if (k == 6) return forward<6>(L, 6, 6, y);
  forward<0>(L, k, k, y);
}

void backwardAnySize(const double* L, const Eigen::Index k, double* y) {
  if (k == 4) return backward<4>(L, 4, 4, y);
  if (k == 6) return backward<6>(L, 6, 6, y);
  backward<0>(L, k, k, y);
}

// forward<K> at a compile-time size, or at run time (K = 0) as AnySize.
template <int K>
EIGEN_ALWAYS_INLINE void forwardFixed(const double* L, const Eigen::Index k,
                                      double* y) {
  if (K > 0) return forward<K>(L, K, K, y);
  forwardAnySize(L, k, y);
}

template <int K>
EIGEN_ALWAYS_INLINE void backwardFixed(const double* L, const Eigen::Index k,
                                       double* y) {
  if (K > 0) return backward<K>(L, K, K, y);
  backwardAnySize(L, k, y);
}

}  // namespace

void ArrowheadLLT::setPattern(const Eigen::Index n,
                              const std::vector<std::vector<int>>& blocks,
                              const std::vector<int>& separator) {
  std::vector<int> seen(static_cast<std::size_t>(n), 0);
  std::size_t count = 0;
  const auto mark = [&](const std::vector<int>& indices) {
    for (const int i : indices) {
      if (i < 0 || i >= n || seen[static_cast<std::size_t>(i)]++)
        CQDC_THROW("Invalid argument: the arrowhead pattern's index "
                   << i << " is out of range or repeated (n = " << n << ")");
      ++count;
    }
  };
  for (const std::vector<int>& block : blocks) {
    if (block.empty()) CQDC_THROW("Invalid argument: an arrowhead block is empty");
    mark(block);
  }
  mark(separator);
  if (count != static_cast<std::size_t>(n))
    CQDC_THROW("Invalid argument: the arrowhead pattern covers " << count
               << " of " << n << " indices");
  n_ = n;
  blocks_ = blocks;
  uniform_block_ = blocks.empty() ? 0 : static_cast<int>(blocks.front().size());
  for (const std::vector<int>& block : blocks)
    if (static_cast<int>(block.size()) != uniform_block_) uniform_block_ = 0;
  separator_ = separator;
  const Eigen::Index ns = static_cast<Eigen::Index>(separator.size());
  Eigen::Index largest = 0;
  block_factor_.clear();
  coupling_.clear();
  for (const std::vector<int>& block : blocks) {
    const Eigen::Index k = static_cast<Eigen::Index>(block.size());
    largest = std::max(largest, k);
    block_factor_.emplace_back(MatrixXd::Zero(k, k));
    coupling_.emplace_back(MatrixXd::Zero(k, ns));
  }
  // What compute reads: the lower triangles of the blocks and the separator
  // (in pattern order) and the couplings' block rows.
  read_.assign(static_cast<std::size_t>(n * n), 0);
  const auto mark_read = [&](const int row, const int col) {
    read_[static_cast<std::size_t>(col * n + row)] = 1;
  };
  for (const std::vector<int>& block : blocks) {
    for (std::size_t b = 0; b < block.size(); ++b) {
      for (std::size_t a = b; a < block.size(); ++a) mark_read(block[a], block[b]);
      for (const int s : separator) mark_read(block[b], s);
    }
  }
  for (std::size_t b = 0; b < separator.size(); ++b)
    for (std::size_t a = b; a < separator.size(); ++a)
      mark_read(separator[a], separator[b]);
  separator_factor_ = MatrixXd::Zero(ns, ns);
  y_ = VectorXd::Zero(largest);
  z_ = VectorXd::Zero(ns);
  Y_ = MatrixXd::Zero(largest, n);
  Z_ = MatrixXd::Zero(ns, n);
}

bool ArrowheadLLT::compute(const MatrixXd& H) {
  if (H.rows() != n_ || H.cols() != n_) return false;
  const Eigen::Index ns = static_cast<Eigen::Index>(separator_.size());
  double* S = separator_factor_.data();
  for (Eigen::Index b = 0; b < ns; ++b)
    for (Eigen::Index a = b; a < ns; ++a)
      S[b * ns + a] = H(separator_[a], separator_[b]);
  for (std::size_t g = 0; g < blocks_.size(); ++g) {
    if (!factorBlockAnySize(H, blocks_[g], separator_, block_factor_[g].data(),
                            coupling_[g].data(), S))
      return false;
  }
  if (ns == 6) return choleskyInPlace<6>(S, ns, ns);
  return choleskyInPlace<0>(S, ns, ns);
}

void ArrowheadLLT::solveInPlace(Eigen::Ref<MatrixXd> X) {
  if (X.cols() == 1) {
    solveColumn(X.data());
    return;
  }
  // Many right-hand sides (the implicit-function derivatives): one pass per
  // block over all columns, the couplings applied as matrix products.
  const Eigen::Index m = X.cols();
  const Eigen::Index ns = static_cast<Eigen::Index>(separator_.size());
  if (Z_.cols() < m) {
    Y_.resize(Y_.rows(), m);
    Z_.resize(ns, m);
  }
  auto Z = Z_.leftCols(m);
  for (Eigen::Index a = 0; a < ns; ++a) Z.row(a) = X.row(separator_[a]);
  for (std::size_t g = 0; g < blocks_.size(); ++g) {
    const std::vector<int>& block = blocks_[g];
    const Eigen::Index k = static_cast<Eigen::Index>(block.size());
    const double* L = block_factor_[g].data();
    const double* E = coupling_[g].data();
    double* y = y_.data();
    // A column that is zero on the block stays zero through its forward
    // substitution and adds nothing to Z: skipped. The derivatives' right-
    // hand sides are mostly such columns (a finger's joints reach only its
    // own block and the object's rows).
    for (Eigen::Index j = 0; j < m; ++j) {
      bool zero = true;
      for (Eigen::Index a = 0; a < k; ++a) {
        y[a] = X(block[a], j);
        zero = zero && y[a] == 0.;
      }
      if (zero) continue;
      forwardAnySize(L, k, y);
      for (Eigen::Index a = 0; a < k; ++a) X(block[a], j) = y[a];
      if (ns == 1) continue;  // below, with the product Eigen uses there
      // Summed in the order of Eigen's matrix product (bit for bit).
      double* z = Z.col(j).data();
      for (Eigen::Index s = 0; s < ns; ++s) {
        double value = 0.;
        for (Eigen::Index a = 0; a < k; ++a) value += E[s * k + a] * y[a];
        z[s] -= value;
      }
    }
    // One separator row (a hinged object): Eigen's row product sums in
    // another order, and it is cheap on all columns.
    if (ns == 1) {
      auto Y = Y_.topLeftCorner(k, m);
      for (Eigen::Index a = 0; a < k; ++a) Y.row(a) = X.row(block[a]);
      Z.noalias() -= coupling_[g].transpose() * Y;
    }
  }
  const double* S = separator_factor_.data();
  for (Eigen::Index j = 0; j < m; ++j) {
    forwardAnySize(S, ns, Z.col(j).data());
    backwardAnySize(S, ns, Z.col(j).data());
  }
  for (Eigen::Index a = 0; a < ns; ++a) X.row(separator_[a]) = Z.row(a);
  for (std::size_t g = 0; g < blocks_.size(); ++g) {
    const std::vector<int>& block = blocks_[g];
    const Eigen::Index k = static_cast<Eigen::Index>(block.size());
    auto Y = Y_.topLeftCorner(k, m);
    for (Eigen::Index a = 0; a < k; ++a) Y.row(a) = X.row(block[a]);
    Y.noalias() -= coupling_[g] * Z;
    for (Eigen::Index j = 0; j < m; ++j)
      backwardAnySize(block_factor_[g].data(), k, Y.col(j).data());
    for (Eigen::Index a = 0; a < k; ++a) X.row(block[a]) = Y.row(a);
  }
}

void ArrowheadLLT::solveColumn(double* x) {
  if (uniform_block_ == 4 && separator_.size() == 6) return solveColumn<4, 6>(x);
  if (uniform_block_ == 4 && separator_.size() == 1) return solveColumn<4, 1>(x);
  solveColumn<0, 0>(x);
}

template <int K, int NS>
void ArrowheadLLT::solveColumn(double* x) {
  const Eigen::Index ns =
      NS > 0 ? NS : static_cast<Eigen::Index>(separator_.size());
  const double* S = separator_factor_.data();
  double* y = y_.data();
  double* z = z_.data();
  // Forward: y_g = L_g^-1 x_g, z = L_s^-1 (x_s - sum E_g' y_g).
  for (Eigen::Index s = 0; s < ns; ++s) z[s] = x[separator_[s]];
  for (std::size_t g = 0; g < blocks_.size(); ++g) {
    const std::vector<int>& block = blocks_[g];
    const Eigen::Index k = K > 0 ? K : static_cast<Eigen::Index>(block.size());
    const double* E = coupling_[g].data();
    for (Eigen::Index a = 0; a < k; ++a) y[a] = x[block[a]];
    forwardFixed<K>(block_factor_[g].data(), k, y);
    for (Eigen::Index a = 0; a < k; ++a) x[block[a]] = y[a];
    for (Eigen::Index s = 0; s < ns; ++s) {
      double value = 0.;
      CQDC_UNROLL
      for (Eigen::Index a = 0; a < k; ++a) value += E[s * k + a] * y[a];
      z[s] -= value;
    }
  }
  forwardFixed<NS>(S, ns, z);
  // Backward: x_s = L_s^-T z, x_g = L_g^-T (y_g - E_g x_s).
  backwardFixed<NS>(S, ns, z);
  for (Eigen::Index s = 0; s < ns; ++s) x[separator_[s]] = z[s];
  for (std::size_t g = 0; g < blocks_.size(); ++g) {
    const std::vector<int>& block = blocks_[g];
    const Eigen::Index k = K > 0 ? K : static_cast<Eigen::Index>(block.size());
    const double* E = coupling_[g].data();
    for (Eigen::Index a = 0; a < k; ++a) y[a] = x[block[a]];
    for (Eigen::Index s = 0; s < ns; ++s)
      CQDC_UNROLL
      for (Eigen::Index a = 0; a < k; ++a) y[a] -= E[s * k + a] * z[s];
    backwardFixed<K>(block_factor_[g].data(), k, y);
    for (Eigen::Index a = 0; a < k; ++a) x[block[a]] = y[a];
  }
}

}  // namespace cqdc
