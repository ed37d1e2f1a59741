// BSD 3-Clause License.
#include "crocoddyl_cqdc/block-arrow-llt.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace cqdc {

namespace {

int findRoot(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

// A = L L' in place (lower triangle); false if A is not positive definite.
bool choleskyInPlace(MatrixXd& A) {
  const Eigen::Index n = A.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    double d = A(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= A(j, k) * A(j, k);
    if (!(d > 0.)) return false;
    A(j, j) = std::sqrt(d);
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double a = A(i, j);
      for (Eigen::Index k = 0; k < j; ++k) a -= A(i, k) * A(j, k);
      A(i, j) = a / A(j, j);
    }
  }
  return true;
}

// X <- (L L')^-1 X, column by column.
template <typename Derived>
void choleskySolveInPlace(const MatrixXd& L, Eigen::MatrixBase<Derived>& X) {
  const Eigen::Index n = L.rows();
  for (Eigen::Index c = 0; c < X.cols(); ++c) {
    for (Eigen::Index i = 0; i < n; ++i) {
      double s = X(i, c);
      for (Eigen::Index k = 0; k < i; ++k) s -= L(i, k) * X(k, c);
      X(i, c) = s / L(i, i);
    }
    for (Eigen::Index i = n - 1; i >= 0; --i) {
      double s = X(i, c);
      for (Eigen::Index k = i + 1; k < n; ++k) s -= L(k, i) * X(k, c);
      X(i, c) = s / L(i, i);
    }
  }
}

}  // namespace

void BlockArrowLLT::analyze(const Eigen::Index n, const std::vector<int>& hub,
                            const std::vector<std::vector<int>>& couplings) {
  n_ = n;
  hub_ = hub;
  std::sort(hub_.begin(), hub_.end());
  std::vector<bool> in_hub(static_cast<std::size_t>(n), false);
  for (const int i : hub_) {
    if (i < 0 || i >= n)
      CQDC_THROW("Invalid argument: hub index " << i << " outside [0, " << n
                                                << ")");
    in_hub[i] = true;
  }
  // Union-find over the non-hub indices that a coupling list joins.
  std::vector<int> parent(static_cast<std::size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<bool> coupled(static_cast<std::size_t>(n), false);
  for (const std::vector<int>& list : couplings) {
    int first = -1;
    for (const int i : list) {
      if (i < 0 || i >= n)
        CQDC_THROW("Invalid argument: coupled index " << i << " outside [0, "
                                                      << n << ")");
      if (in_hub[i]) continue;
      coupled[i] = true;
      if (first < 0) {
        first = i;
      } else {
        parent[findRoot(parent, i)] = findRoot(parent, first);
      }
    }
  }
  groups_.clear();
  singletons_.clear();
  std::vector<int> group_of(static_cast<std::size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    if (in_hub[i]) continue;
    if (!coupled[i]) {
      singletons_.push_back(i);
      continue;
    }
    const int root = findRoot(parent, i);
    if (group_of[root] < 0) {
      group_of[root] = static_cast<int>(groups_.size());
      groups_.emplace_back();
    }
    groups_[group_of[root]].push_back(i);
  }
  const Eigen::Index nh = static_cast<Eigen::Index>(hub_.size());
  group_factor_.clear();
  coupling_.clear();
  reduced_.clear();
  rhs_.clear();
  for (const std::vector<int>& g : groups_) {
    const Eigen::Index ng = static_cast<Eigen::Index>(g.size());
    group_factor_.emplace_back(MatrixXd::Zero(ng, ng));
    coupling_.emplace_back(MatrixXd::Zero(ng, nh));
    reduced_.emplace_back(MatrixXd::Zero(ng, nh));
    rhs_.emplace_back();
  }
  diagonal_ = VectorXd::Zero(static_cast<Eigen::Index>(singletons_.size()));
  schur_ = MatrixXd::Zero(nh, nh);
  capacity_ = 0;
  reserve(n);
  success_ = false;
}

void BlockArrowLLT::reserve(const Eigen::Index columns) {
  if (columns <= capacity_) return;
  capacity_ = columns;
  for (std::size_t k = 0; k < groups_.size(); ++k)
    rhs_[k].resize(static_cast<Eigen::Index>(groups_[k].size()), columns);
  hub_rhs_.resize(static_cast<Eigen::Index>(hub_.size()), columns);
}

bool BlockArrowLLT::compute(const MatrixXd& H) {
  success_ = false;
  if (H.rows() != n_ || H.cols() != n_)
    CQDC_THROW("Invalid argument: H is " << H.rows() << " x " << H.cols()
                                         << ", the pattern is for " << n_);
  const Eigen::Index nh = static_cast<Eigen::Index>(hub_.size());
  for (Eigen::Index a = 0; a < nh; ++a)
    for (Eigen::Index b = 0; b < nh; ++b) schur_(a, b) = H(hub_[a], hub_[b]);
  for (std::size_t k = 0; k < singletons_.size(); ++k) {
    const double d = H(singletons_[k], singletons_[k]);
    if (!(d > 0.)) return false;
    diagonal_(static_cast<Eigen::Index>(k)) = d;
  }
  for (std::size_t k = 0; k < groups_.size(); ++k) {
    const std::vector<int>& g = groups_[k];
    const Eigen::Index ng = static_cast<Eigen::Index>(g.size());
    MatrixXd& L = group_factor_[k];
    for (Eigen::Index a = 0; a < ng; ++a) {
      for (Eigen::Index b = 0; b <= a; ++b) L(a, b) = H(g[a], g[b]);
      for (Eigen::Index b = 0; b < nh; ++b) coupling_[k](a, b) = H(g[a], hub_[b]);
    }
    if (!choleskyInPlace(L)) return false;
    reduced_[k] = coupling_[k];
    choleskySolveInPlace(L, reduced_[k]);
    schur_.noalias() -= coupling_[k].transpose().lazyProduct(reduced_[k]);
  }
  if (!choleskyInPlace(schur_)) return false;
  success_ = true;
  return true;
}

void BlockArrowLLT::solveInPlace(Eigen::Ref<MatrixXd> X) {
  if (X.rows() != n_)
    CQDC_THROW("Invalid argument: the right-hand side has " << X.rows()
                                                            << " rows, expected " << n_);
  const Eigen::Index m = X.cols();
  const Eigen::Index nh = static_cast<Eigen::Index>(hub_.size());
  reserve(m);
  for (std::size_t k = 0; k < singletons_.size(); ++k)
    X.row(singletons_[k]) /= diagonal_(static_cast<Eigen::Index>(k));
  auto hub_rhs = hub_rhs_.leftCols(m);
  for (Eigen::Index a = 0; a < nh; ++a) hub_rhs.row(a) = X.row(hub_[a]);
  for (std::size_t k = 0; k < groups_.size(); ++k) {
    const std::vector<int>& g = groups_[k];
    auto z = rhs_[k].leftCols(m);
    for (Eigen::Index a = 0; a < static_cast<Eigen::Index>(g.size()); ++a)
      z.row(a) = X.row(g[a]);
    choleskySolveInPlace(group_factor_[k], z);  // z = H_gg^-1 x_g
    hub_rhs.noalias() -= coupling_[k].transpose().lazyProduct(z);
  }
  choleskySolveInPlace(schur_, hub_rhs);
  for (Eigen::Index a = 0; a < nh; ++a) X.row(hub_[a]) = hub_rhs.row(a);
  for (std::size_t k = 0; k < groups_.size(); ++k) {
    const std::vector<int>& g = groups_[k];
    auto z = rhs_[k].leftCols(m);
    z.noalias() -= reduced_[k].lazyProduct(hub_rhs);
    for (Eigen::Index a = 0; a < static_cast<Eigen::Index>(g.size()); ++a)
      X.row(g[a]) = z.row(a);
  }
}

void BlockArrowLLT::solveInPlace(VectorXd& x) {
  Eigen::Map<MatrixXd> X(x.data(), x.size(), 1);
  solveInPlace(Eigen::Ref<MatrixXd>(X));
}

}  // namespace cqdc
