// crocoddyl-cqdc: contact-implicit MPC for in-hand manipulation on Crocoddyl.
// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_FWD_HPP_
#define CROCODDYL_CQDC_FWD_HPP_

#include <Eigen/Core>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

namespace cqdc {

typedef Eigen::VectorXd VectorXd;
typedef Eigen::MatrixXd MatrixXd;
typedef Eigen::Vector3d Vector3d;
typedef Eigen::Matrix3d Matrix3d;
typedef Eigen::Matrix<double, 6, 1> Vector6d;
typedef Eigen::Matrix<double, 3, Eigen::Dynamic> Matrix3Xd;
typedef Eigen::Matrix<double, 6, Eigen::Dynamic> Matrix6Xd;

class StateConfiguration;
class QuasiDynamicSystem;
struct ContactPair;
struct ContactData;
class BarrierSolver;
struct BarrierSolverData;
class ActionModelCQDC;
struct ActionDataCQDC;

/// Whether every entry is finite: x * 0 is 0 for finite x and NaN for inf or
/// NaN, and Eigen's vectorized sum carries a NaN through (Eigen's own
/// allFinite reduces with a branch per entry, 2% of a node's calcDiff).
template <typename Derived>
inline bool isFinite(const Eigen::DenseBase<Derived>& m) {
  return (m.derived().array() * 0.).sum() == 0.;
}

// Builds an std::invalid_argument (ValueError in Python) from streamed parts.
#define CQDC_THROW(msg)                          \
  {                                              \
    std::ostringstream cqdc_ss_;                 \
    cqdc_ss_ << msg;                             \
    throw std::invalid_argument(cqdc_ss_.str()); \
  }

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_FWD_HPP_
