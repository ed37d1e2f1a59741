// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_SPRING_SATURATION_HPP_
#define CROCODDYL_CQDC_SPRING_SATURATION_HPP_

#include <cmath>
#include <vector>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * @brief Torque-limited joint springs of the CQDC step.
 *
 * The step's hand joints are springs K r^2 / 2 in the stretch r = u - h v_j
 * (q + u - q+): the quadratic part 1/2 v'Qv + b'v of the barrier objective
 * holds them. An actuator of torque limit tau makes the spring's energy the
 * pseudo-Huber E(r) = (tau^2/K)(sqrt(1 + z^2) - 1), z = K r / tau, whose
 * torque E'(r) = K r / s (s = sqrt(1 + z^2)) stays below tau and whose
 * stiffness E''(r) = K / s^3 stays positive (the step stays strictly
 * convex). The solver keeps Q and adds the difference (E(r) - K r^2/2) / h
 * per limited joint, in forms without cancellation near r = 0. The
 * contact-free minimizer is unchanged (r = 0), and so is every start.
 *
 * Mutable per step (the targets are u): it lives in the solver's data. No
 * joint (the default) leaves the solve exactly the quadratic one.
 */
struct SpringSaturation {
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

  /// Limited joints: index in v and in u, stiffness K, torque limit tau,
  /// target u.
  std::vector<int> dofs, controls;
  std::vector<double> stiffness, limit, target;
  /// Whether addDerivatives gives the secant curvature E'(r)/r = K / s instead
  /// of Newton's E''(r) = K / s^3 (set by the solver's early path stages).
  bool secant = false;

  void reserve(const std::size_t n) {
    dofs.reserve(n);
    controls.reserve(n);
    stiffness.reserve(n);
    limit.reserve(n);
    target.reserve(n);
  }
  void clear() {
    dofs.clear();
    controls.clear();
    stiffness.clear();
    limit.clear();
    target.clear();
  }
  void add(const int dof, const int control, const double K, const double tau,
           const double u) {
    dofs.push_back(dof);
    controls.push_back(control);
    stiffness.push_back(K);
    limit.push_back(tau);
    target.push_back(u);
  }

  /// z = K r / tau of joint j at the velocity vj of its dof.
  double ratio(const std::size_t j, const double vj, const double h) const {
    return stiffness[j] * (target[j] - h * vj) / limit[j];
  }
  /// Sum over the joints of (E(r) - K r^2/2) / h at theta v: -(tau^2/K)
  /// z^4 / (2 (1 + s)^2) / h.
  double value(const VectorXd& v, const double h, const double theta = 1.) const {
    double out = 0.;
    for (std::size_t j = 0; j < dofs.size(); ++j) {
      const double z = ratio(j, theta * v(dofs[j]), h);
      const double z2 = z * z, s = std::sqrt(1. + z2);
      out -= limit[j] * limit[j] / stiffness[j] * z2 * z2 /
             (2. * (1. + s) * (1. + s) * h);
    }
    return out;
  }
  /// Adds the difference's gradient, K r (1 - 1/s) = K r z^2 / (s (1 + s)),
  /// and its Hessian, -h K (1 - 1/s^3), on the diagonal; with `secant`, the
  /// curvature of the secant through r = 0, -h K (1 - 1/s): a step that
  /// cannot overshoot a saturated spring (Newton's, where K / s^3 is small,
  /// does until the line search cuts it), at a linear rate.
  void addDerivatives(const VectorXd& v, const double h, VectorXd& grad,
                      MatrixXd* H) const {
    for (std::size_t j = 0; j < dofs.size(); ++j) {
      const double K = stiffness[j];
      const double z = ratio(j, v(dofs[j]), h);
      const double z2 = z * z, s = std::sqrt(1. + z2);
      const double r = target[j] - h * v(dofs[j]);
      grad(dofs[j]) += K * r * z2 / (s * (1. + s));
      // 1 - 1/s^3 = (s^3 - 1)/s^3 = z^2 (s^2 + s + 1) / ((1 + s) s^3).
      if (H != nullptr)
        (*H)(dofs[j], dofs[j]) -=
            secant ? h * K * z2 / (s * (1. + s))
                   : h * K * z2 * (s * s + s + 1.) / ((1. + s) * s * s * s);
    }
  }
  /// The spring's torque E'(r) = K r / s and stiffness E''(r) = K / s^3 of
  /// joint j at velocity v.
  double torque(const std::size_t j, const VectorXd& v, const double h) const {
    const double z = ratio(j, v(dofs[j]), h);
    return stiffness[j] * (target[j] - h * v(dofs[j])) / std::sqrt(1. + z * z);
  }
  double slope(const std::size_t j, const VectorXd& v, const double h) const {
    const double z = ratio(j, v(dofs[j]), h);
    const double s = std::sqrt(1. + z * z);
    return stiffness[j] / (s * s * s);
  }
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_SPRING_SATURATION_HPP_
