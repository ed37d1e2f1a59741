// BSD 3-Clause License.
#include "crocoddyl_cqdc/residual-configuration.hpp"

namespace cqdc {

ResidualModelConfiguration::ResidualModelConfiguration(
    std::shared_ptr<crocoddyl::StateAbstract> state, const VectorXd& qref,
    const std::size_t nu)
    : Base(state, state->get_ndx(), nu, true, false, false) {
  set_reference(qref);
}

void ResidualModelConfiguration::calc(
    const std::shared_ptr<ResidualDataAbstract>& data,
    const Eigen::Ref<const VectorXd>& x, const Eigen::Ref<const VectorXd>&) {
  calc(data, x);
}

void ResidualModelConfiguration::calc(
    const std::shared_ptr<ResidualDataAbstract>& data,
    const Eigen::Ref<const VectorXd>& x) {
  state_->diff(qref_, x, data->r);
}

void ResidualModelConfiguration::calcDiff(
    const std::shared_ptr<ResidualDataAbstract>& data,
    const Eigen::Ref<const VectorXd>& x, const Eigen::Ref<const VectorXd>&) {
  calcDiff(data, x);
}

void ResidualModelConfiguration::calcDiff(
    const std::shared_ptr<ResidualDataAbstract>& data,
    const Eigen::Ref<const VectorXd>& x) {
  state_->Jdiff(qref_, x, data->Rx, data->Rx, crocoddyl::second);
}

std::shared_ptr<crocoddyl::ResidualModelBase>
ResidualModelConfiguration::cloneAsDouble() const {
  return std::make_shared<ResidualModelConfiguration>(*this);
}

std::shared_ptr<crocoddyl::ResidualModelBase>
ResidualModelConfiguration::cloneAsFloat() const {
  throw std::runtime_error(
      "ResidualModelConfiguration supports double precision only");
}

const VectorXd& ResidualModelConfiguration::get_reference() const {
  return qref_;
}

void ResidualModelConfiguration::set_reference(const VectorXd& qref) {
  if (static_cast<std::size_t>(qref.size()) != state_->get_nx()) {
    CQDC_THROW("Invalid argument: reference has wrong dimension (it is "
               << qref.size() << ", it should be " << state_->get_nx() << ")");
  }
  if (!qref.allFinite()) {
    CQDC_THROW("Invalid argument: reference contains NaN or infinite values");
  }
  qref_ = qref;
}

void ResidualModelConfiguration::print(std::ostream& os) const {
  os << "ResidualModelConfiguration {nr=" << nr_ << "}";
}

}  // namespace cqdc
