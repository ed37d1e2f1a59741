// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_RESIDUAL_CONFIGURATION_HPP_
#define CROCODDYL_CQDC_RESIDUAL_CONFIGURATION_HPP_

#include <crocoddyl/core/residual-base.hpp>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * @brief Configuration error r = q (-) q_ref on any state manifold.
 *
 * crocoddyl::ResidualModelState shortcuts its Gauss-Newton terms for a
 * StateMultibody and otherwise takes Rx as the identity, which is exact for
 * hinge systems but not for the SE(3) block of a free object. This residual
 * keeps the general terms Lx = Rx' Ar, Lxx = Rx' Arr Rx.
 */
class ResidualModelConfiguration : public crocoddyl::ResidualModelAbstract {
 public:
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  typedef crocoddyl::ResidualModelAbstract Base;
  typedef crocoddyl::ResidualDataAbstract ResidualDataAbstract;

  ResidualModelConfiguration(std::shared_ptr<crocoddyl::StateAbstract> state,
                             const VectorXd& qref, std::size_t nu);
  virtual ~ResidualModelConfiguration() = default;

  void calc(const std::shared_ptr<ResidualDataAbstract>& data,
            const Eigen::Ref<const VectorXd>& x,
            const Eigen::Ref<const VectorXd>& u) override;
  void calc(const std::shared_ptr<ResidualDataAbstract>& data,
            const Eigen::Ref<const VectorXd>& x) override;
  void calcDiff(const std::shared_ptr<ResidualDataAbstract>& data,
                const Eigen::Ref<const VectorXd>& x,
                const Eigen::Ref<const VectorXd>& u) override;
  void calcDiff(const std::shared_ptr<ResidualDataAbstract>& data,
                const Eigen::Ref<const VectorXd>& x) override;

  std::shared_ptr<crocoddyl::ResidualModelBase> cloneAsDouble() const override;
  std::shared_ptr<crocoddyl::ResidualModelBase> cloneAsFloat() const override;

  const VectorXd& get_reference() const;
  void set_reference(const VectorXd& qref);
  void print(std::ostream& os) const override;

 private:
  VectorXd qref_;
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_RESIDUAL_CONFIGURATION_HPP_
