// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_ARROWHEAD_LLT_HPP_
#define CROCODDYL_CQDC_ARROWHEAD_LLT_HPP_

#include <vector>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * @brief Cholesky factorization of a symmetric positive-definite matrix
 * with block-arrowhead sparsity.
 *
 * The indices split into disjoint blocks and a separator: entries between
 * two different blocks are zero, the separator couples with everything.
 * The barrier Hessian of a hand holding an object has this form: the
 * object's coordinates are the separator, and the joints of different
 * fingers meet only through the object (Q is block diagonal and every
 * contact involves the object and at most one finger). With blocks B_g,
 * couplings C_g (block rows, separator columns) and separator block S,
 *
 *   L_g L_g' = B_g,   E_g = L_g^-1 C_g,   L_s L_s' = S - sum_g E_g' E_g,
 *
 * about sum_g (n_g^3 / 3 + n_g^2 n_s + n_g n_s^2 / 2) + n_s^3 / 3 flops,
 * against (sum_g n_g + n_s)^3 / 3 for the dense factorization: a third for
 * four 4-joint fingers and a 6-dof object, with no work on the zeros.
 * Entries of the matrix outside the pattern are not read (they must be
 * zero). The scratch is sized at setPattern: compute and solves with up
 * to n right-hand sides do not allocate.
 */
class ArrowheadLLT {
 public:
  ArrowheadLLT() : n_(0), uniform_block_(0) {}

  /// The pattern: the blocks' indices (disjoint) and the separator's; all
  /// together a permutation of 0 .. n-1.
  void setPattern(Eigen::Index n, const std::vector<std::vector<int>>& blocks,
                  const std::vector<int>& separator);

  /// Factorizes H on the pattern; false when a pivot is not positive (or
  /// H is not n x n).
  bool compute(const MatrixXd& H);

  /// Overwrites X (n rows, one or more columns) with H^-1 X; more than n
  /// columns resize the scratch.
  void solveInPlace(Eigen::Ref<MatrixXd> X);

  const std::vector<int>& get_separator() const { return separator_; }
  /// Whether compute reads H(row, col): one entry of each symmetric pair on
  /// the pattern, the other is not read.
  bool reads(const Eigen::Index row, const Eigen::Index col) const {
    return read_[static_cast<std::size_t>(col * n_ + row)] != 0;
  }

 private:
  void solveColumn(double* x);
  /// solveColumn with blocks of K and a separator of NS at compile time
  /// (0: at run time); the same arithmetic in the same order.
  template <int K, int NS>
  void solveColumn(double* x);

  Eigen::Index n_;
  int uniform_block_;  //!< the blocks' common size (0: they differ)
  std::vector<std::vector<int>> blocks_;
  std::vector<int> separator_;
  std::vector<char> read_;  //!< n x n, column-major: the entries compute reads
  // Factors in the lower triangle, their diagonals inverted.
  std::vector<MatrixXd> block_factor_;  //!< L_g
  std::vector<MatrixXd> coupling_;      //!< E_g = L_g^-1 C_g
  MatrixXd separator_factor_;           //!< L_s
  VectorXd y_;  //!< scratch: one block's rows of a right-hand side
  VectorXd z_;  //!< scratch: the separator's rows
  MatrixXd Y_;  //!< scratch: one block's rows of up to n right-hand sides
  MatrixXd Z_;  //!< scratch: the separator's rows of them
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_ARROWHEAD_LLT_HPP_
