// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_PARAMETERS_HPP_
#define CROCODDYL_CQDC_PARAMETERS_HPP_

#include <cmath>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/// Checks of the contact parameters, shared by systems and action models.
inline void checkStiffness(const VectorXd& stiffness, const std::size_t nu) {
  if (static_cast<std::size_t>(stiffness.size()) != nu)
    CQDC_THROW("Invalid argument: stiffness has wrong dimension (it is "
               << stiffness.size() << ", it should be " << nu << ")");
  if (!stiffness.allFinite() || stiffness.minCoeff() <= 0.)
    CQDC_THROW("Invalid argument: stiffness must be positive and finite");
}

inline void checkFriction(const double mu) {
  if (!(mu >= 0.) || !std::isfinite(mu))
    CQDC_THROW("Invalid argument: friction must be non-negative, got " << mu);
}

inline void checkDetectionDistance(const double distance) {
  if (!(distance > 0.) || !std::isfinite(distance))
    CQDC_THROW("Invalid argument: detection distance must be positive, got "
               << distance);
}

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_PARAMETERS_HPP_
