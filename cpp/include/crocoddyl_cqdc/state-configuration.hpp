// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_STATE_CONFIGURATION_HPP_
#define CROCODDYL_CQDC_STATE_CONFIGURATION_HPP_

#include <crocoddyl/core/state-base.hpp>
#include <pinocchio/multibody.hpp>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * @brief State over the configuration space of a Pinocchio model only.
 *
 * Quasi-dynamic systems carry no velocity: x = q (nx = nq) and the tangent
 * space is that of the configuration manifold (ndx = nv). Every operation is
 * Pinocchio's Lie-group one, so a free body's quaternion stays on SO(3).
 */
class StateConfiguration : public crocoddyl::StateAbstract {
 public:
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  typedef crocoddyl::StateAbstract Base;

  explicit StateConfiguration(std::shared_ptr<pinocchio::Model> model);
  virtual ~StateConfiguration() = default;

  VectorXd zero() const override;
  VectorXd rand() const override;
  void diff(const Eigen::Ref<const VectorXd>& x0,
            const Eigen::Ref<const VectorXd>& x1,
            Eigen::Ref<VectorXd> dxout) const override;
  void integrate(const Eigen::Ref<const VectorXd>& x,
                 const Eigen::Ref<const VectorXd>& dx,
                 Eigen::Ref<VectorXd> xout) const override;
  void Jdiff(const Eigen::Ref<const VectorXd>& x0,
             const Eigen::Ref<const VectorXd>& x1, Eigen::Ref<MatrixXd> Jfirst,
             Eigen::Ref<MatrixXd> Jsecond,
             const crocoddyl::Jcomponent firstsecond =
                 crocoddyl::both) const override;
  void Jintegrate(const Eigen::Ref<const VectorXd>& x,
                  const Eigen::Ref<const VectorXd>& dx,
                  Eigen::Ref<MatrixXd> Jfirst, Eigen::Ref<MatrixXd> Jsecond,
                  const crocoddyl::Jcomponent firstsecond = crocoddyl::both,
                  const crocoddyl::AssignmentOp op =
                      crocoddyl::setto) const override;
  void JintegrateTransport(
      const Eigen::Ref<const VectorXd>& x, const Eigen::Ref<const VectorXd>& dx,
      Eigen::Ref<MatrixXd> Jin,
      const crocoddyl::Jcomponent firstsecond) const override;

  std::shared_ptr<crocoddyl::StateBase> cloneAsDouble() const override;
  // Throws: the contact model relies on coal, which is double precision only.
  std::shared_ptr<crocoddyl::StateBase> cloneAsFloat() const override;

  const std::shared_ptr<pinocchio::Model>& get_pinocchio() const;
  void print(std::ostream& os) const override;

 private:
  void checkConfiguration(const Eigen::Ref<const VectorXd>& x,
                          const char* name) const;
  void checkTangent(const Eigen::Ref<const VectorXd>& dx,
                    const char* name) const;
  std::shared_ptr<pinocchio::Model> pinocchio_;
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_STATE_CONFIGURATION_HPP_
