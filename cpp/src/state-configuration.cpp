// BSD 3-Clause License.
#include "crocoddyl_cqdc/state-configuration.hpp"

#include <pinocchio/algorithm/joint-configuration.hpp>

namespace cqdc {

StateConfiguration::StateConfiguration(std::shared_ptr<pinocchio::Model> model)
    : Base(static_cast<std::size_t>(model->nq),
           static_cast<std::size_t>(model->nv)),
      pinocchio_(model) {
  // The base guesses nq = nx - ndx/2, nv = ndx/2 (a [q; v] state); here the
  // whole state is a configuration.
  nq_ = nx_;
  nv_ = ndx_;
  // Bounds of the configuration manifold; unbounded coordinates (free-flyer
  // translation) stay infinite.
  lb_ = model->lowerPositionLimit;
  ub_ = model->upperPositionLimit;
  update_has_limits();
}

VectorXd StateConfiguration::zero() const {
  return pinocchio::neutral(*pinocchio_);
}

VectorXd StateConfiguration::rand() const {
  // Pinocchio needs finite bounds: clip unbounded coordinates to +-1.
  const VectorXd lb = lb_.cwiseMax(-1.).cwiseMin(1e3);
  const VectorXd ub = ub_.cwiseMin(1.).cwiseMax(-1e3);
  return pinocchio::randomConfiguration(*pinocchio_, lb, ub);
}

void StateConfiguration::checkConfiguration(const Eigen::Ref<const VectorXd>& x,
                                            const char* name) const {
  if (static_cast<std::size_t>(x.size()) != nx_) {
    CQDC_THROW("Invalid argument: " << name << " has wrong dimension (it is "
                                    << x.size() << ", it should be " << nx_
                                    << ")");
  }
}

void StateConfiguration::checkTangent(const Eigen::Ref<const VectorXd>& dx,
                                      const char* name) const {
  if (static_cast<std::size_t>(dx.size()) != ndx_) {
    CQDC_THROW("Invalid argument: " << name << " has wrong dimension (it is "
                                    << dx.size() << ", it should be " << ndx_
                                    << ")");
  }
}

void StateConfiguration::diff(const Eigen::Ref<const VectorXd>& x0,
                              const Eigen::Ref<const VectorXd>& x1,
                              Eigen::Ref<VectorXd> dxout) const {
  checkConfiguration(x0, "x0");
  checkConfiguration(x1, "x1");
  checkTangent(dxout, "dxout");
  pinocchio::difference(*pinocchio_, x0, x1, dxout);
}

void StateConfiguration::integrate(const Eigen::Ref<const VectorXd>& x,
                                   const Eigen::Ref<const VectorXd>& dx,
                                   Eigen::Ref<VectorXd> xout) const {
  checkConfiguration(x, "x");
  checkTangent(dx, "dx");
  checkConfiguration(xout, "xout");
  pinocchio::integrate(*pinocchio_, x, dx, xout);
}

void StateConfiguration::Jdiff(const Eigen::Ref<const VectorXd>& x0,
                               const Eigen::Ref<const VectorXd>& x1,
                               Eigen::Ref<MatrixXd> Jfirst,
                               Eigen::Ref<MatrixXd> Jsecond,
                               const crocoddyl::Jcomponent firstsecond) const {
  checkConfiguration(x0, "x0");
  checkConfiguration(x1, "x1");
  if (firstsecond == crocoddyl::first || firstsecond == crocoddyl::both) {
    if (static_cast<std::size_t>(Jfirst.rows()) != ndx_ ||
        static_cast<std::size_t>(Jfirst.cols()) != ndx_) {
      CQDC_THROW("Invalid argument: Jfirst has wrong dimension (it should be "
                 << ndx_ << "x" << ndx_ << ")");
    }
    pinocchio::dDifference(*pinocchio_, x0, x1, Jfirst, pinocchio::ARG0);
  }
  if (firstsecond == crocoddyl::second || firstsecond == crocoddyl::both) {
    if (static_cast<std::size_t>(Jsecond.rows()) != ndx_ ||
        static_cast<std::size_t>(Jsecond.cols()) != ndx_) {
      CQDC_THROW("Invalid argument: Jsecond has wrong dimension (it should be "
                 << ndx_ << "x" << ndx_ << ")");
    }
    pinocchio::dDifference(*pinocchio_, x0, x1, Jsecond, pinocchio::ARG1);
  }
}

namespace {
pinocchio::AssignmentOperatorType toPinocchio(const crocoddyl::AssignmentOp op) {
  switch (op) {
    case crocoddyl::setto:
      return pinocchio::SETTO;
    case crocoddyl::addto:
      return pinocchio::ADDTO;
    case crocoddyl::rmfrom:
      return pinocchio::RMTO;
  }
  throw std::invalid_argument(
      "Invalid argument: allowed operators: setto, addto, rmfrom");
}
}  // namespace

void StateConfiguration::Jintegrate(const Eigen::Ref<const VectorXd>& x,
                                    const Eigen::Ref<const VectorXd>& dx,
                                    Eigen::Ref<MatrixXd> Jfirst,
                                    Eigen::Ref<MatrixXd> Jsecond,
                                    const crocoddyl::Jcomponent firstsecond,
                                    const crocoddyl::AssignmentOp op) const {
  checkConfiguration(x, "x");
  checkTangent(dx, "dx");
  const pinocchio::AssignmentOperatorType pop = toPinocchio(op);
  if (firstsecond == crocoddyl::first || firstsecond == crocoddyl::both) {
    if (static_cast<std::size_t>(Jfirst.rows()) != ndx_ ||
        static_cast<std::size_t>(Jfirst.cols()) != ndx_) {
      CQDC_THROW("Invalid argument: Jfirst has wrong dimension (it should be "
                 << ndx_ << "x" << ndx_ << ")");
    }
    pinocchio::dIntegrate(*pinocchio_, x, dx, Jfirst, pinocchio::ARG0, pop);
  }
  if (firstsecond == crocoddyl::second || firstsecond == crocoddyl::both) {
    if (static_cast<std::size_t>(Jsecond.rows()) != ndx_ ||
        static_cast<std::size_t>(Jsecond.cols()) != ndx_) {
      CQDC_THROW("Invalid argument: Jsecond has wrong dimension (it should be "
                 << ndx_ << "x" << ndx_ << ")");
    }
    pinocchio::dIntegrate(*pinocchio_, x, dx, Jsecond, pinocchio::ARG1, pop);
  }
}

void StateConfiguration::JintegrateTransport(
    const Eigen::Ref<const VectorXd>& x, const Eigen::Ref<const VectorXd>& dx,
    Eigen::Ref<MatrixXd> Jin, const crocoddyl::Jcomponent firstsecond) const {
  checkConfiguration(x, "x");
  checkTangent(dx, "dx");
  if (firstsecond == crocoddyl::first) {
    pinocchio::dIntegrateTransport(*pinocchio_, x, dx, Jin, pinocchio::ARG0);
  } else if (firstsecond == crocoddyl::second) {
    pinocchio::dIntegrateTransport(*pinocchio_, x, dx, Jin, pinocchio::ARG1);
  } else {
    CQDC_THROW("Invalid argument: firstsecond must be first or second");
  }
}

std::shared_ptr<crocoddyl::StateBase> StateConfiguration::cloneAsDouble()
    const {
  return std::make_shared<StateConfiguration>(*this);
}

std::shared_ptr<crocoddyl::StateBase> StateConfiguration::cloneAsFloat() const {
  throw std::runtime_error(
      "StateConfiguration supports double precision only (the CQDC contact "
      "model queries coal, which is double precision)");
}

const std::shared_ptr<pinocchio::Model>& StateConfiguration::get_pinocchio()
    const {
  return pinocchio_;
}

void StateConfiguration::print(std::ostream& os) const {
  os << "StateConfiguration {nx=" << nx_ << ", ndx=" << ndx_ << "}";
}

}  // namespace cqdc
