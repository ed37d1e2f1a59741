// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_ACTION_LQ_HPP_
#define CROCODDYL_CQDC_ACTION_LQ_HPP_

#include <crocoddyl/core/action-base.hpp>
#include <cstdint>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

struct ActionDataLQ;

/**
 * @brief A linear-quadratic node whose matrices are rewritten in place.
 *
 *   x+ = A x + B u + f,   l = 1/2 x'Qx + 1/2 u'Ru + x'Nu + q'x + r'u
 *
 * calc and calcDiff are crocoddyl::ActionModelLQR's (without constraints),
 * the same expressions in the same order, so a solver sees the same numbers.
 * set() checks sizes and finiteness only. ActionModelLQR::set_LQR also
 * checks that [Q N; N' R] is positive semi-definite, by an
 * eigendecomposition: about 40 us at nx + nu = 60, six times per tick of the
 * contact controller, which rewrites its horizon every 10 ms. The caller
 * keeps the cost convex (the controller's weights are diagonal and >= 0).
 */
class ActionModelLQ : public crocoddyl::ActionModelAbstract {
 public:
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  typedef crocoddyl::ActionModelAbstract Base;
  typedef crocoddyl::ActionDataAbstract ActionDataAbstract;
  typedef ActionDataLQ Data;

  /// A node of state size nx and input size nu, all matrices and vectors 0.
  ActionModelLQ(std::size_t nx, std::size_t nu);
  virtual ~ActionModelLQ() = default;

  void calc(const std::shared_ptr<ActionDataAbstract>& data,
            const Eigen::Ref<const VectorXd>& x,
            const Eigen::Ref<const VectorXd>& u) override;
  void calc(const std::shared_ptr<ActionDataAbstract>& data,
            const Eigen::Ref<const VectorXd>& x) override;
  void calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                const Eigen::Ref<const VectorXd>& x,
                const Eigen::Ref<const VectorXd>& u) override;
  void calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                const Eigen::Ref<const VectorXd>& x) override;
  std::shared_ptr<ActionDataAbstract> createData() override;
  bool checkData(const std::shared_ptr<ActionDataAbstract>& data) override;

  std::shared_ptr<crocoddyl::ActionModelBase> cloneAsDouble() const override;
  // Throws: the node is double precision only.
  std::shared_ptr<crocoddyl::ActionModelBase> cloneAsFloat() const override;

  /// Writes every matrix and vector (sizes checked, values finite).
  void set(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
           const MatrixXd& R, const MatrixXd& N,
           const Eigen::Ref<const VectorXd>& f,
           const Eigen::Ref<const VectorXd>& q,
           const Eigen::Ref<const VectorXd>& r);

  const MatrixXd& get_A() const { return A_; }
  const MatrixXd& get_B() const { return B_; }
  const MatrixXd& get_Q() const { return Q_; }
  const MatrixXd& get_R() const { return R_; }
  const MatrixXd& get_N() const { return N_; }
  const VectorXd& get_f() const { return f_; }
  const VectorXd& get_q() const { return q_; }
  const VectorXd& get_r() const { return r_; }

  void print(std::ostream& os) const override;

 private:
  void checkSizes(const Eigen::Ref<const VectorXd>& x,
                  const Eigen::Ref<const VectorXd>* u) const;

  MatrixXd A_;
  MatrixXd B_;
  MatrixXd Q_;
  MatrixXd R_;
  MatrixXd N_;
  VectorXd f_;
  VectorXd q_;
  VectorXd r_;
  std::uint64_t version_;  //!< unique per set() over all nodes
};

struct ActionDataLQ : public crocoddyl::ActionDataAbstract {
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  typedef crocoddyl::ActionDataAbstract Base;

  explicit ActionDataLQ(ActionModelLQ* const model);
  virtual ~ActionDataLQ() = default;

  VectorXd Q_x_tmp;  //!< Q x (then N u), as ActionDataLQR
  VectorXd R_u_tmp;  //!< R u
  // The model's version whose constant derivatives this data holds (Fx, Fu,
  // Lxx, Luu, Lxu; Lxx for terminal calls): copied once per set(), not per
  // calcDiff.
  std::uint64_t version;
  std::uint64_t terminal_version;
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_ACTION_LQ_HPP_
