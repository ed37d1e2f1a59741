// BSD 3-Clause License.
#include "crocoddyl_cqdc/plan-interpolator.hpp"

#include <algorithm>
#include <cmath>
#include <pinocchio/algorithm/joint-configuration.hpp>

namespace cqdc {

PlanInterpolator::PlanInterpolator(std::shared_ptr<const pinocchio::Model> model_ptr,
                                   const std::vector<int>& hand_q,
                                   const VectorXd& times, const MatrixXd& xs,
                                   const MatrixXd& forces, const Method method)
    : model_(std::move(model_ptr)),
      hand_q_(hand_q),
      times_(times),
      knots_(xs.transpose()),
      method_(method) {
  if (model_ == nullptr) CQDC_THROW("Invalid argument: the model is null");
  const pinocchio::Model& model = *model_;
  const Eigen::Index n = times.size() - 1;
  if (n < 1 || xs.rows() != n + 1 || forces.rows() != n) {
    CQDC_THROW("Invalid argument: need N + 1 >= 2 times and knots and N steps "
               "of forces, got " << times.size() << ", " << xs.rows() << ", "
               << forces.rows());
  }
  if (xs.cols() != model.nq) {
    CQDC_THROW("Invalid argument: the knots have " << xs.cols()
               << " columns, the model's nq is " << model.nq);
  }
  for (const int k : hand_q) {
    if (k < 0 || k >= model.nq)
      CQDC_THROW("Invalid argument: hand index " << k << " is outside [0, "
                 << model.nq << ")");
  }
  if (!times.allFinite() || !xs.allFinite() || !forces.allFinite())
    CQDC_THROW("Invalid argument: the plan contains NaN or infinite values");
  h_ = times.tail(n) - times.head(n);
  if ((h_.array() <= 0.).any())
    CQDC_THROW("Invalid argument: knot times must increase");
  const Eigen::Index m = static_cast<Eigen::Index>(hand_q.size());
  MatrixXd joints(m, n + 1);  // one column per knot
  for (Eigen::Index k = 0; k < m; ++k)
    joints.row(k) = xs.col(hand_q[static_cast<std::size_t>(k)]).transpose();
  c0_ = joints.leftCols(n);
  const MatrixXd delta = joints.rightCols(n) - c0_;
  if (method == Method::Linear) {
    c1_ = delta;
    c2_ = c3_ = MatrixXd::Zero(m, n);
  } else {
    MatrixXd tangents(m, n + 1);
    const MatrixXd slopes =
        delta.array().rowwise() / h_.transpose().array();
    tangents.col(0) = slopes.col(0);
    tangents.col(n) = slopes.col(n - 1);
    for (Eigen::Index i = 1; i < n; ++i)
      tangents.col(i) = 0.5 * (slopes.col(i - 1) + slopes.col(i));
    const MatrixXd m0 =
        tangents.leftCols(n).array().rowwise() * h_.transpose().array();
    const MatrixXd m1 =
        tangents.rightCols(n).array().rowwise() * h_.transpose().array();
    c1_ = m0;
    c2_ = 3. * delta - 2. * m0 - m1;
    c3_ = m0 + m1 - 2. * delta;
  }
  const auto h = h_.transpose().array();
  d1_ = c1_.array().rowwise() / h;
  d2_ = (2. * c2_).array().rowwise() / h;
  d3_ = (3. * c3_).array().rowwise() / h;
  force_knots_.resize(forces.cols(), n + 1);
  force_knots_.col(0) = forces.row(0).transpose();
  force_knots_.rightCols(n) = forces.transpose();
}

std::shared_ptr<PlanInterpolator> PlanInterpolator::replan(
    const VectorXd& times, const MatrixXd& xs, const MatrixXd& forces) const {
  return std::make_shared<PlanInterpolator>(model_, hand_q_, times, xs, forces,
                                            method_);
}

std::pair<Eigen::Index, double> PlanInterpolator::segment(double t) const {
  // Clamping lets NaN through (every comparison is false).
  if (!std::isfinite(t))
    CQDC_THROW("Invalid argument: the time " << t << " is not finite");
  const Eigen::Index n = h_.size();
  t = std::min(std::max(t, times_(0)), times_(n));
  // The last knot time not after t (bisect_right - 1), within [0, n - 1].
  const double* begin = times_.data();
  const Eigen::Index upper = std::upper_bound(begin, begin + n + 1, t) - begin;
  const Eigen::Index i = std::min(std::max<Eigen::Index>(upper - 1, 0), n - 1);
  return {i, (t - times_(i)) / h_(i)};
}

template <typename Out>
void PlanInterpolator::positions(const Eigen::Index i, const double s,
                                 Out&& out) const {
  out = c0_.col(i) + s * (c1_.col(i) + s * (c2_.col(i) + s * c3_.col(i)));
}

template <typename Out>
void PlanInterpolator::velocities(const Eigen::Index i, const double s,
                                  Out&& out) const {
  out = d1_.col(i) + s * (d2_.col(i) + s * d3_.col(i));
}

template <typename Out>
void PlanInterpolator::forcesAt(const Eigen::Index i, const double s,
                                Out&& out) const {
  out = (1. - s) * force_knots_.col(i) + s * force_knots_.col(i + 1);
}

VectorXd PlanInterpolator::configuration(const double t) const {
  const auto [i, s] = segment(t);
  // At the end the knot itself: the geodesic may reach it as -quaternion.
  VectorXd out = knots_.col(i + 1);
  if (s < 1.) pinocchio::interpolate(*model_, knots_.col(i), knots_.col(i + 1), s, out);
  VectorXd joints(static_cast<Eigen::Index>(hand_q_.size()));
  positions(i, s, joints);
  for (std::size_t k = 0; k < hand_q_.size(); ++k)
    out(hand_q_[k]) = joints(static_cast<Eigen::Index>(k));
  return out;
}

MatrixXd PlanInterpolator::configurations(const VectorXd& times) const {
  MatrixXd out(times.size(), model_->nq);
  for (Eigen::Index k = 0; k < times.size(); ++k)
    out.row(k) = configuration(times(k)).transpose();
  return out;
}

VectorXd PlanInterpolator::jointPositions(const double t) const {
  const auto [i, s] = segment(t);
  VectorXd out(c0_.rows());
  positions(i, s, out);
  return out;
}

VectorXd PlanInterpolator::jointVelocities(const double t) const {
  const auto [i, s] = segment(t);
  VectorXd out(d1_.rows());
  velocities(i, s, out);
  return out;
}

VectorXd PlanInterpolator::forces(const double t) const {
  const auto [i, s] = segment(t);
  VectorXd out(force_knots_.rows());
  forcesAt(i, s, out);
  return out;
}

void PlanInterpolator::sample(const VectorXd& times, MatrixXd& positions_out,
                              MatrixXd& velocities_out,
                              MatrixXd& forces_out) const {
  positions_out.resize(times.size(), c0_.rows());
  velocities_out.resize(times.size(), d1_.rows());
  forces_out.resize(times.size(), force_knots_.rows());
  for (Eigen::Index k = 0; k < times.size(); ++k) {
    const auto [i, s] = segment(times(k));
    positions(i, s, positions_out.row(k).transpose());
    velocities(i, s, velocities_out.row(k).transpose());
    forcesAt(i, s, forces_out.row(k).transpose());
  }
}

}  // namespace cqdc
