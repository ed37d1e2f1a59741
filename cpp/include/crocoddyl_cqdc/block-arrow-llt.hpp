// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_BLOCK_ARROW_LLT_HPP_
#define CROCODDYL_CQDC_BLOCK_ARROW_LLT_HPP_

#include <vector>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * @brief Cholesky solve of a symmetric positive definite matrix with a
 * block-arrow pattern.
 *
 * The indices split into a hub (the object's dofs), groups (the hand dofs
 * that contact pairs couple: one finger each) and singletons (dofs in no
 * pair). Entries are nonzero only within a group, within the hub, and
 * between a group and the hub; a singleton has its diagonal entry only.
 * This is the pattern of the barrier Hessian Q + sum W_i' D_i W_i, since
 * Q is diagonal on the hand and each pair moves one finger and the object.
 * Elimination of the groups leaves the hub's Schur complement
 *
 *   S = H_hh - sum_g H_hg H_gg^-1 H_gh,
 *
 * so the cost is that of the small blocks, not of a dense factorization.
 * Entries of H outside the pattern are not read.
 */
class BlockArrowLLT {
 public:
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  BlockArrowLLT() : n_(0), capacity_(0), success_(false) {}

  /// Fixes the pattern: hub indices, and index lists that entries of H may
  /// couple (merged into disjoint groups; indices of the hub are dropped).
  void analyze(Eigen::Index n, const std::vector<int>& hub,
               const std::vector<std::vector<int>>& couplings);

  /// Factorizes H; returns false if a block is not positive definite.
  bool compute(const MatrixXd& H);
  bool success() const { return success_; }

  /// X <- H^-1 X, for X with n rows (a vector or a matrix).
  void solveInPlace(Eigen::Ref<MatrixXd> X);
  void solveInPlace(VectorXd& x);

  const std::vector<int>& get_hub() const { return hub_; }
  const std::vector<std::vector<int>>& get_groups() const { return groups_; }

 private:
  Eigen::Index n_;
  std::vector<int> hub_;
  std::vector<std::vector<int>> groups_;
  std::vector<int> singletons_;
  // The blocks are a few rows each: plain loops beat Eigen's blocked
  // triangular kernels there, so the factors are kept as lower triangles.
  std::vector<MatrixXd> group_factor_;  //!< L_g, H_gg = L_g L_g'
  std::vector<MatrixXd> coupling_;   //!< H_gh
  std::vector<MatrixXd> reduced_;    //!< H_gg^-1 H_gh
  std::vector<MatrixXd> rhs_;        //!< scratch: the groups' rows of X
  VectorXd diagonal_;                //!< of the singletons
  MatrixXd schur_;                   //!< S, then its factor L_s
  MatrixXd hub_rhs_;                 //!< scratch: the hub's rows of X
  // Columns of X the scratch holds (grown once, so that solves do not
  // allocate): n, the widest right-hand side the action model solves.
  Eigen::Index capacity_;
  bool success_;
  void reserve(Eigen::Index columns);
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_BLOCK_ARROW_LLT_HPP_
