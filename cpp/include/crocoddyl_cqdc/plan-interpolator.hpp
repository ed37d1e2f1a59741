// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_PLAN_INTERPOLATOR_HPP_
#define CROCODDYL_CQDC_PLAN_INTERPOLATOR_HPP_

#include <pinocchio/multibody.hpp>
#include <utility>
#include <vector>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * @brief An MPC plan between its knots, for a controller running faster.
 *
 * Knots x_0 .. x_N at times t_0 < .. < t_N (the rows of xs) and, per step,
 * the contact forces of the step x_i -> x_{i+1}, flattened per row. A
 * step's force balances the configuration it ends in, so forces[i] belongs
 * to knot i + 1; before t_1 the first step's is held. At any time (clamped
 * to [t_0, t_N]):
 * - the configuration: the object on Pinocchio's geodesic between knots, the
 *   hand joints as below;
 * - the hand joint positions and velocities: linear (constant velocity over
 *   a step, the model's semantics) or cubic (C1 Hermite, Catmull-Rom knot
 *   tangents: continuous velocities for a PD tracker);
 * - the forces, piecewise linear.
 * Every segment is a polynomial in s in [0, 1] whose coefficients are built
 * once. The model is shared: replan() makes the interpolator of another plan
 * on the same model, hand joints and method.
 */
class PlanInterpolator {
 public:
  enum class Method { Linear, Cubic };

  PlanInterpolator(std::shared_ptr<const pinocchio::Model> model,
                   const std::vector<int>& hand_q, const VectorXd& times,
                   const MatrixXd& xs, const MatrixXd& forces, Method method);

  /// The interpolator of another plan on the same model, joints and method.
  std::shared_ptr<PlanInterpolator> replan(const VectorXd& times,
                                           const MatrixXd& xs,
                                           const MatrixXd& forces) const;

  /// Segment i holding t (clamped to the plan) and the fraction s elapsed.
  std::pair<Eigen::Index, double> segment(double t) const;
  VectorXd configuration(double t) const;
  /// configuration(t) for each of times, one row each.
  MatrixXd configurations(const VectorXd& times) const;
  VectorXd jointPositions(double t) const;
  VectorXd jointVelocities(double t) const;  //!< [rad/s]
  VectorXd forces(double t) const;           //!< flattened as a row of forces
  /// Positions, velocities and forces at each of times, one row each.
  void sample(const VectorXd& times, MatrixXd& positions,
              MatrixXd& velocities, MatrixXd& forces) const;

  const VectorXd& get_times() const { return times_; }
  MatrixXd get_xs() const { return knots_.transpose(); }
  MatrixXd get_step_forces() const {
    return force_knots_.rightCols(force_knots_.cols() - 1).transpose();
  }
  Method get_method() const { return method_; }
  const pinocchio::Model& get_model() const { return *model_; }
  const std::vector<int>& get_hand_q() const { return hand_q_; }

 private:
  // Position, velocity and force polynomials of segment i at s, into out.
  template <typename Out>
  void positions(Eigen::Index i, double s, Out&& out) const;
  template <typename Out>
  void velocities(Eigen::Index i, double s, Out&& out) const;
  template <typename Out>
  void forcesAt(Eigen::Index i, double s, Out&& out) const;

  std::shared_ptr<const pinocchio::Model> model_;
  std::vector<int> hand_q_;
  VectorXd times_;
  VectorXd h_;           //!< segment durations
  MatrixXd knots_;       //!< knots, one column each (contiguous, as
                         //!< Pinocchio's quaternion maps need)
  Method method_;
  // Per segment (one column each): p(s) = c0 + s (c1 + s (c2 + s c3)) and
  // dp/dt = d1 + s (d2 + s d3).
  MatrixXd c0_, c1_, c2_, c3_, d1_, d2_, d3_;
  MatrixXd force_knots_;  //!< one column per knot: the steps' forces, the
                          //!< first one held before t_1
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_PLAN_INTERPOLATOR_HPP_
