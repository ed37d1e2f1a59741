// BSD 3-Clause License.
#include "crocoddyl_cqdc/action-cqdc.hpp"

#include <omp.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <typeinfo>


namespace cqdc {

namespace {

// Whether r is a crocoddyl::ResidualModelState. Crocoddyl's multibody
// headers do not compile against Pinocchio 4's, so the class is recognised
// by its RTTI name (the comparison libstdc++'s dynamic_cast makes as well).
inline bool isCrocoddylStateResidual(const crocoddyl::ResidualModelAbstract& r) {
  return std::strcmp(typeid(r).name(),
                     "N9crocoddyl21ResidualModelStateTplIdEE") == 0;
}

}  // namespace

ActionModelCQDC::ActionModelCQDC(std::shared_ptr<QuasiDynamicSystem> system,
                                 std::shared_ptr<crocoddyl::CostModelSum> costs,
                                 const double h, const double kappa)
    : Base(system->get_state(), system->get_nu(), costs->get_nr()),
      system_(system),
      costs_(costs),
      h_(h),
      kappa_(kappa),
      force_weight_(0.),
      torque_weight_(0.),
      torque_limit_(std::numeric_limits<double>::infinity()),
      derivative_kappa_(0.),
      coulomb_iterations_(0),
      object_wrench_(Vector6d::Zero()) {
  if (costs_->get_nu() != nu_) {
    CQDC_THROW("Invalid argument: the costs have nu = "
               << costs_->get_nu() << ", the system has nu = " << nu_);
  }
  if (costs_->get_state()->get_nx() != state_->get_nx() ||
      costs_->get_state()->get_ndx() != state_->get_ndx()) {
    CQDC_THROW("Invalid argument: the costs are over a state of nx = "
               << costs_->get_state()->get_nx() << ", the system has nx = "
               << state_->get_nx() << " (use system.state)");
  }
  // ResidualModelState takes its Jacobian as the identity on a state that is
  // not multibody: wrong on the SE(3) block of a free object.
  if (system_->get_object_nq() != system_->get_object_nv()) {
    for (const auto& item : costs_->get_costs()) {
      const auto& residual = item.second->cost->get_residual();
      if (residual && isCrocoddylStateResidual(*residual)) {
        CQDC_THROW("Invalid argument: cost '"
                   << item.first
                   << "' holds a crocoddyl.ResidualModelState, whose "
                      "derivatives are wrong on the free object's SE(3) "
                      "block; use ResidualModelConfiguration instead");
      }
    }
  }
  set_h(h);
  set_kappa(kappa);
}

void ActionModelCQDC::computeQ(MatrixXd& Q) const {
  Q.setZero();
  const int io = system_->get_object_idx_v(), no = system_->get_object_nv();
  Q.block(io, io, no, no) = system_->get_object_mass() / h_;
  const VectorXd& stiffness = system_->get_stiffness();
  const std::vector<int>& hand = system_->get_hand_idx_v();
  for (std::size_t i = 0; i < hand.size(); ++i)
    Q(hand[i], hand[i]) = h_ * stiffness(static_cast<Eigen::Index>(i));
}

void ActionModelCQDC::updateQ(Data* d) const {
  // Q lives in the data (nodes run in parallel) and follows the system's
  // parameters: a revision check per calc, a recomputation when they change.
  if (d->Q_revision == system_->get_revision() && d->Q_h == h_) return;
  computeQ(d->Q);
  d->Q_llt.compute(d->Q);
  d->Q_revision = system_->get_revision();
  d->Q_h = h_;
}

void ActionModelCQDC::fail(Data* d, const Eigen::Ref<const VectorXd>& x,
                           const std::string& message) const {
  // Recorded also when thrown, so that a calcDiff after a failed calc
  // reports the same cause.
  if (&message != &d->error) d->error = message;
  d->cost = std::numeric_limits<double>::infinity();
  if (x.size() == d->xnext.size() && x.allFinite()) {
    d->xnext = x;
  } else {
    d->xnext = state_->zero();
  }
  // Inside any OpenMP parallel construct, also a one-thread (inactive) one:
  // an exception must not leave it (std::terminate). omp_in_parallel() is
  // false in Crocoddyl's loop with nthreads = 1; omp_get_level() is not.
  if (omp_get_level() == 0) throw std::invalid_argument(d->error);
}

bool ActionModelCQDC::validate(Data* d, const Eigen::Ref<const VectorXd>& x,
                               const Eigen::Ref<const VectorXd>* u) const {
  const bool x_size = static_cast<std::size_t>(x.size()) == state_->get_nx();
  const bool u_size = u == nullptr || static_cast<std::size_t>(u->size()) == nu_;
  if (x_size && u_size && x.allFinite() && (u == nullptr || u->allFinite()) &&
      pinocchio::isNormalized(*system_->get_model(), x, 1e-6)) {
    return true;
  }
  // The message is built only on failure: calc runs in the solver's loop.
  std::ostringstream msg;
  if (!x_size) {
    msg << "Invalid argument: x has wrong dimension (it is " << x.size()
        << ", it should be " << state_->get_nx() << ")";
  } else if (!x.allFinite()) {
    msg << "Invalid argument: x contains NaN or infinite values";
  } else if (!u_size) {
    msg << "Invalid argument: u has wrong dimension (it is " << u->size()
        << ", it should be " << nu_ << ")";
  } else if (u != nullptr && !u->allFinite()) {
    msg << "Invalid argument: u contains NaN or infinite values";
  } else {
    msg << "Invalid argument: x is not a valid configuration (a quaternion "
           "is not of unit norm)";
  }
  fail(d, x, msg.str());
  return false;
}

bool ActionModelCQDC::validateDiff(Data* d, const Eigen::Ref<const VectorXd>& x,
                                   const Eigen::Ref<const VectorXd>* u) const {
  // The data's error is that of the calc before (Crocoddyl calls calc at the
  // same point first): differentiating a failed step would bury its cause.
  if (!d->error.empty()) {
    if (!validate(d, x, u)) return false;
    fail(d, x, d->error);
    return false;
  }
  return validate(d, x, u);
}

void ActionModelCQDC::calc(const std::shared_ptr<ActionDataAbstract>& data,
                           const Eigen::Ref<const VectorXd>& x,
                           const Eigen::Ref<const VectorXd>& u) {
  Data* d = static_cast<Data*>(data.get());
  d->error.clear();
  if (!validate(d, x, &u)) return;
  updateQ(d);
  const pinocchio::Model& model = *system_->get_model();
  pinocchio::Data& pd = d->pinocchio;
  pinocchio::computeJointJacobians(model, pd, x);
  // Generalized gravity of the object (the hand is gravity compensated).
  const int io = system_->get_object_idx_v(), no = system_->get_object_nv();
  d->b.setZero();
  d->b.segment(io, no) = pinocchio::computeGeneralizedGravity(
      system_->get_object_model(), d->object,
      x.segment(system_->get_object_idx_q(), system_->get_object_nq()));
  if (!object_wrench_.isZero(0.)) addObjectWrench(d);
  const VectorXd& stiffness = system_->get_stiffness();
  const std::vector<int>& hand = system_->get_hand_idx_v();
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    d->b(hand[i]) = -stiffness(k) * u(k);
  }
  // The joints whose actuators limit their springs' torque (capacity kept:
  // no allocation after the first calc).
  d->solver.springs.clear();
  const VectorXd& limit = system_->get_actuator_limit();
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    if (std::isfinite(limit(k)))
      d->solver.springs.add(hand[i], static_cast<int>(k), stiffness(k), limit(k),
                            u(k));
  }
  getContactJointJacobians(*system_, pd, d->joint_jacobians);
  computeContactKinematics(*system_, pd, d->joint_jacobians, d->distances,
                           d->contacts);
  const double mu = system_->get_friction();
  for (ContactData& c : d->contacts) c.offset = 0.;
  BarrierStatus status =
      solver_.solve(d->solver, d->Q, d->Q_llt, d->b, d->contacts, mu, h_, kappa_);
  for (int k = 0; k < coulomb_iterations_ && status != BarrierStatus::Infeasible;
       ++k) {
    // Each frictional pair's boundary layer mu h |v_t| at the last solution
    // (c.w = W v), added to its gap: at the fixed point a sliding pair ends
    // the step touching instead of that far off.
    for (ContactData& c : d->contacts) {
      if (!c.active || !c.frictional) continue;
      c.offset = mu * h_ * (c.w - c.n.dot(c.w) * c.n).norm();
    }
    status = solver_.solve(d->solver, d->Q, d->Q_llt, d->b, d->contacts, mu,
                           h_, kappa_);
  }
  if (status == BarrierStatus::Infeasible) {
    std::ostringstream msg;
    msg << "No strictly feasible velocity for the contact cones at this "
           "configuration, even with the penetrating pairs allowed to stay "
           "5.12 cm deeper (the largest relaxation); penetrating pairs:";
    for (std::size_t i = 0; i < d->contacts.size(); ++i)
      if (d->contacts[i].active && d->contacts[i].phi < 0.)
        msg << " " << system_->get_pairs()[i].name << " (phi = "
            << d->contacts[i].phi << ")";
    fail(d, x, msg.str());
    return;
  }
  d->dq = h_ * d->solver.v;
  if (!d->dq.allFinite()) {
    fail(d, x,
         "The barrier solve gave a non-finite velocity (inputs out of range: "
         "|u| or the configuration too large?)");
    return;
  }
  if (!d->solver.factorized) {
    fail(d, x,
         "The barrier's Hessian at the solution is not positive definite "
         "(values out of range): no derivatives at this (x, u)");
    return;
  }
  pinocchio::integrate(model, x, d->dq, d->xnext);
  computeContactForces(*system_, mu, d->contacts);
  costs_->calc(d->costs, x, u);
  d->cost = d->costs->cost;
  if (force_weight_ > 0.) {
    const std::vector<ContactPair>& pairs = system_->get_pairs();
    for (std::size_t i = 0; i < d->contacts.size(); ++i) {
      const ContactData& c = d->contacts[i];
      if (c.active && !isEnvironmentPair(pairs[i]))
        d->cost += 0.5 * force_weight_ * c.f.squaredNorm();
    }
  }
  d->cost += torqueCost(d, u);
  if (!std::isfinite(d->cost)) {
    fail(d, x, "The cost is not finite at this (x, u): values out of range");
  }
}

void ActionModelCQDC::calc(const std::shared_ptr<ActionDataAbstract>& data,
                           const Eigen::Ref<const VectorXd>& x) {
  Data* d = static_cast<Data*>(data.get());
  d->error.clear();
  if (!validate(d, x, nullptr)) return;
  d->xnext = x;
  costs_->calc(d->costs, x);
  d->cost = d->costs->cost;
  if (!std::isfinite(d->cost)) {
    fail(d, x, "The cost is not finite at this x: values out of range");
  }
}

void ActionModelCQDC::calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                               const Eigen::Ref<const VectorXd>& x,
                               const Eigen::Ref<const VectorXd>& u) {
  Data* d = static_cast<Data*>(data.get());
  if (!validateDiff(d, x, &u)) return;
  const pinocchio::Model& model = *system_->get_model();
  pinocchio::Data& pd = d->pinocchio;
  const int io = system_->get_object_idx_v(), no = system_->get_object_nv();
  double kappa = kappa_;
  const bool resolve = derivative_kappa_ > 0. || coulomb_iterations_ > 0;
  if (resolve) {
    // The smoothed convex step at this (x, u), from calc's kinematics; calc's
    // next state and public forces stay those of its own step.
    if (derivative_kappa_ > 0.) {
      for (std::size_t i = 0; i < d->contacts.size(); ++i)
        d->contacts[i].frictional = system_->hasFriction(i, 0., false);
      kappa = derivative_kappa_;
    }
    for (std::size_t i = 0; i < d->contacts.size(); ++i) {
      d->coulomb_offsets[i] = d->contacts[i].offset;  // calc's, restored below
      d->contacts[i].offset = 0.;
    }
    const BarrierStatus status =
        solver_.solve(d->solver, d->Q, d->Q_llt, d->b, d->contacts,
                      system_->get_friction(), h_, kappa);
    if (status == BarrierStatus::Infeasible || !d->solver.factorized) {
      fail(d, x, "The smoothed convex step of calcDiff (derivative_kappa or "
                 "coulomb_iterations) has no solution with a positive "
                 "definite Hessian at this (x, u)");
      return;
    }
  }

  // dv*/du = H^-1 [0; E''(r)]: the springs' stiffness at their stretch (K_r
  // where no actuator limits them).
  springSlopes(d);
  d->dv_du.setZero();
  const std::vector<int>& hand = system_->get_hand_idx_v();
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    d->dv_du(hand[i], k) = d->spring_slope(k);
  }
  d->solver.llt.solveInPlace(d->dv_du);

  // Partial of the optimality condition Qv + b - sum W'f = 0 in q.
  d->dG_dq.setZero();
  pinocchio::computeGeneralizedGravityDerivatives(
      system_->get_object_model(), d->object,
      x.segment(system_->get_object_idx_q(), system_->get_object_nq()),
      d->gravity_dq);
  d->dG_dq.block(io, io, no, no) = d->gravity_dq;
  if (!object_wrench_.isZero(0.)) addObjectWrenchDerivative(d);
  const std::vector<ContactPair>& pairs = system_->get_pairs();
  bool any_active = false;
  for (const ContactData& c : d->contacts) any_active = any_active || c.active;
  if (any_active) {
    // The joint Jacobians are those of the calc at this x.
    pinocchio::computeJointKinematicHessians(model, pd);
    getContactJointKinematicHessians(*system_, pd, d->joint_hessians);
    const double mu = system_->get_friction();
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      if (d->contacts[i].active)
        addContactForceDerivatives(pairs[i], d->contacts[i], d->joint_jacobians,
                                   d->joint_hessians, d->solver.v, mu, h_,
                                   kappa, d->contact_derivatives[i], d->dG_dq);
    }
  }
  d->dv_dq = d->dG_dq;
  d->solver.llt.solveInPlace(d->dv_dq);
  d->dv_dq = -d->dv_dq;
  if (derivative_kappa_ > 0.) {  // the flags of calc's sharp step again
    for (std::size_t i = 0; i < d->contacts.size(); ++i)
      d->contacts[i].frictional = system_->hasFriction(i, d->contacts[i].phi);
  }
  if (coulomb_iterations_ > 0)
    for (std::size_t i = 0; i < d->contacts.size(); ++i)
      d->contacts[i].offset = d->coulomb_offsets[i];

  pinocchio::dIntegrate(model, x, d->dq, d->Jq, pinocchio::ARG0);
  pinocchio::dIntegrate(model, x, d->dq, d->Jv, pinocchio::ARG1);
  // d integrate / dv is the identity on the hand and a block on the object.
  d->Fx = h_ * d->dv_dq;
  d->Fu = h_ * d->dv_du;
  d->Fx.middleRows(io, no).noalias() =
      h_ * d->Jv.block(io, io, no, no).lazyProduct(d->dv_dq.middleRows(io, no));
  d->Fu.middleRows(io, no).noalias() =
      h_ * d->Jv.block(io, io, no, no).lazyProduct(d->dv_du.middleRows(io, no));
  d->Fx += d->Jq;
  if (!isFinite(d->Fx) || !isFinite(d->Fu)) {
    fail(d, x, "The dynamics derivatives are not finite at this (x, u)");
    return;
  }

  costs_->calcDiff(d->costs, x, u);  // writes Lx ... Luu (shared memory)
  if (force_weight_ > 0.) addForceCostDerivatives(d);
  if (torque_weight_ > 0.) addTorqueCostDerivatives(d);
  if (!isFinite(d->Lx) || !isFinite(d->Lu) || !isFinite(d->Lxx) ||
      !isFinite(d->Lxu) || !isFinite(d->Luu)) {
    fail(d, x, "The cost derivatives are not finite at this (x, u): values "
               "out of range");
  }
}

void ActionModelCQDC::addForceCostDerivatives(Data* d) const {
  // f_i = f(W_i v*(x, u), n_i(x), phi_i(x)): its partial in q at fixed v (on
  // the pair's dofs, from addContactForceDerivatives) plus df/dw W dv*/dx.
  // The table's reaction is left out: it is no squeeze of the hand's.
  const std::vector<ContactPair>& pairs = system_->get_pairs();
  for (std::size_t i = 0; i < d->contacts.size(); ++i) {
    const ContactData& c = d->contacts[i];
    if (!c.active || isEnvironmentPair(pairs[i])) continue;
    const ContactDerivativeData& cd = d->contact_derivatives[i];
    d->force_dx.setZero();
    d->force_du.setZero();
    for (std::size_t a = 0; a < c.dofs.size(); ++a) {
      const Eigen::Index k = static_cast<Eigen::Index>(a);
      const Vector3d column = cd.df_dw * c.Wd.col(k);  // df/dv of dof a
      d->force_dx.col(c.dofs[a]) += cd.df_dq.col(k);
      d->force_dx.noalias() += column * d->dv_dq.row(c.dofs[a]);
      d->force_du.noalias() += column * d->dv_du.row(c.dofs[a]);
    }
    const double w = force_weight_;
    d->Lx.noalias() += w * d->force_dx.transpose() * c.f;
    d->Lu.noalias() += w * d->force_du.transpose() * c.f;
    d->Lxx.noalias() += w * d->force_dx.transpose() * d->force_dx;
    d->Lxu.noalias() += w * d->force_dx.transpose() * d->force_du;
    d->Luu.noalias() += w * d->force_du.transpose() * d->force_du;
  }
}

void ActionModelCQDC::springSlopes(Data* d) const {
  d->spring_slope = system_->get_stiffness();
  const SpringSaturation& springs = d->solver.springs;
  for (std::size_t j = 0; j < springs.dofs.size(); ++j)
    d->spring_slope(springs.controls[j]) = springs.slope(j, d->solver.v, h_);
}

double ActionModelCQDC::torqueCost(Data* d,
                                   const Eigen::Ref<const VectorXd>& u) const {
  // tau = K_r (u - dq_r), or the saturated spring's E'(u - dq_r): the spring
  // torque at the step's end, which the optimality condition equates to the
  // contact forces' torque on the hand.
  const VectorXd& stiffness = system_->get_stiffness();
  const std::vector<int>& hand = system_->get_hand_idx_v();
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    d->joint_torque(k) = stiffness(k) * (u(k) - d->dq(hand[i]));
  }
  const SpringSaturation& springs = d->solver.springs;
  for (std::size_t j = 0; j < springs.dofs.size(); ++j)
    d->joint_torque(springs.controls[j]) = springs.torque(j, d->solver.v, h_);
  double cost = 0.;
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    const double tau = d->joint_torque(k);
    const double excess = std::max(std::abs(tau) - torque_limit_, 0.);
    d->torque_excess(k) = tau < 0. ? -excess : excess;
    cost += 0.5 * torque_weight_ * excess * excess;
  }
  return cost;
}

void ActionModelCQDC::addTorqueCostDerivatives(Data* d) const {
  // d tau / dx = -E'' h dv_r/dx, d tau / du = E'' (I - h dv_r/du) with the
  // spring's stiffness E'' (K_r unless saturated; springSlopes); joints
  // within the limit add nothing (the penalty's second derivative is 0 there).
  const std::vector<int>& hand = system_->get_hand_idx_v();
  const double w = torque_weight_;
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    if (d->torque_excess(k) == 0.) continue;
    const double slope = d->spring_slope(k);
    d->torque_dx.row(k) = (-slope * h_) * d->dv_dq.row(hand[i]);
    d->torque_du.row(k) = (-slope * h_) * d->dv_du.row(hand[i]);
    d->torque_du(k, k) += slope;
    const double e = d->torque_excess(k);
    d->Lx.noalias() += (w * e) * d->torque_dx.row(k).transpose();
    d->Lu.noalias() += (w * e) * d->torque_du.row(k).transpose();
    d->Lxx.noalias() += w * d->torque_dx.row(k).transpose() * d->torque_dx.row(k);
    d->Lxu.noalias() += w * d->torque_dx.row(k).transpose() * d->torque_du.row(k);
    d->Luu.noalias() += w * d->torque_du.row(k).transpose() * d->torque_du.row(k);
  }
}

void ActionModelCQDC::calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                               const Eigen::Ref<const VectorXd>& x) {
  Data* d = static_cast<Data*>(data.get());
  if (!validateDiff(d, x, nullptr)) return;
  costs_->calcDiff(d->costs, x);  // writes Lx, Lxx (shared memory)
  if (!isFinite(d->Lx) || !isFinite(d->Lxx)) {
    fail(d, x, "The cost derivatives are not finite at this x: values out "
               "of range");
  }
}

std::shared_ptr<crocoddyl::ActionDataAbstract> ActionModelCQDC::createData() {
  return std::allocate_shared<Data>(Eigen::aligned_allocator<Data>(), this);
}

bool ActionModelCQDC::checkData(
    const std::shared_ptr<ActionDataAbstract>& data) {
  // A data of this class made by a model of another system (or other costs)
  // has other sizes: calc would index past them.
  const std::shared_ptr<Data> d = std::dynamic_pointer_cast<Data>(data);
  if (!d) return false;
  const std::vector<ContactPair>& pairs = system_->get_pairs();
  if (d->contacts.size() != pairs.size() ||
      d->pinocchio.oMi.size() !=
          static_cast<std::size_t>(system_->get_model()->njoints) ||
      d->dv_du.rows() != static_cast<Eigen::Index>(state_->get_ndx()) ||
      d->dv_du.cols() != static_cast<Eigen::Index>(nu_) ||
      d->costs->costs.size() != costs_->get_costs().size())
    return false;
  for (std::size_t i = 0; i < pairs.size(); ++i)
    if (d->contacts[i].name != pairs[i].name ||
        d->contacts[i].dofs != pairs[i].dofs)
      return false;
  return true;
}

std::shared_ptr<crocoddyl::ActionModelBase> ActionModelCQDC::cloneAsDouble()
    const {
  return std::allocate_shared<ActionModelCQDC>(
      Eigen::aligned_allocator<ActionModelCQDC>(), *this);
}

std::shared_ptr<crocoddyl::ActionModelBase> ActionModelCQDC::cloneAsFloat()
    const {
  throw std::runtime_error(
      "ActionModelCQDC supports double precision only (coal distance "
      "queries are double precision)");
}

const std::shared_ptr<QuasiDynamicSystem>& ActionModelCQDC::get_system() const {
  return system_;
}
const std::shared_ptr<crocoddyl::CostModelSum>& ActionModelCQDC::get_costs()
    const {
  return costs_;
}
double ActionModelCQDC::get_h() const { return h_; }
void ActionModelCQDC::set_h(const double h) {
  if (!(h > 0.) || !std::isfinite(h))
    CQDC_THROW("Invalid argument: h must be positive and finite, got " << h);
  h_ = h;
}
double ActionModelCQDC::get_force_weight() const { return force_weight_; }
void ActionModelCQDC::set_force_weight(const double weight) {
  if (!(weight >= 0.) || !std::isfinite(weight))
    CQDC_THROW("Invalid argument: force_weight must be non-negative and "
               "finite, got " << weight);
  force_weight_ = weight;
}
double ActionModelCQDC::get_torque_weight() const { return torque_weight_; }
void ActionModelCQDC::set_torque_weight(const double weight) {
  if (!(weight >= 0.) || !std::isfinite(weight))
    CQDC_THROW("Invalid argument: torque_weight must be non-negative and "
               "finite, got " << weight);
  torque_weight_ = weight;
}
double ActionModelCQDC::get_derivative_kappa() const { return derivative_kappa_; }
void ActionModelCQDC::set_derivative_kappa(const double kappa) {
  if (!(kappa >= 0.) || !std::isfinite(kappa))
    CQDC_THROW("Invalid argument: derivative_kappa must be >= 0 and finite (0: "
               "off), got " << kappa);
  derivative_kappa_ = kappa;
}
int ActionModelCQDC::get_coulomb_iterations() const { return coulomb_iterations_; }
void ActionModelCQDC::set_coulomb_iterations(const int iterations) {
  if (iterations < 0)
    CQDC_THROW("Invalid argument: coulomb_iterations must be >= 0 (0: the "
               "convex step), got " << iterations);
  coulomb_iterations_ = iterations;
}
const Vector6d& ActionModelCQDC::get_object_wrench() const {
  return object_wrench_;
}
void ActionModelCQDC::set_object_wrench(const Vector6d& wrench) {
  if (!isFinite(wrench))
    CQDC_THROW("Invalid argument: object_wrench contains NaN or infinite values");
  object_wrench_ = wrench;
}

void ActionModelCQDC::addObjectWrench(Data* d) const {
  // The object's joint is the child of the universe: its LOCAL Jacobian's
  // own columns are its motion subspace S, and [R'f; R'm] is the wrench in
  // its frame at its origin.
  const pinocchio::Model& model = *system_->get_model();
  const int io = system_->get_object_idx_v(), no = system_->get_object_nv();
  d->object_jacobian.setZero();
  pinocchio::getJointJacobian(model, d->pinocchio, system_->get_object_joint(),
                              pinocchio::LOCAL, d->object_jacobian);
  const Matrix3d& R = d->pinocchio.oMi[system_->get_object_joint()].rotation();
  Vector6d local;
  local.head<3>().noalias() = R.transpose() * object_wrench_.head<3>();
  local.tail<3>().noalias() = R.transpose() * object_wrench_.tail<3>();
  d->b.segment(io, no).noalias() -=
      d->object_jacobian.middleCols(io, no).transpose() * local;
}

void ActionModelCQDC::addObjectWrenchDerivative(Data* d) const {
  // R'w turns with the object: R exp(S_a dq) gives d(R'w) = [R'w]x S_a dq,
  // with S_a the angular rows of S (the Jacobian is calc's, at this x).
  const int io = system_->get_object_idx_v(), no = system_->get_object_nv();
  const Matrix3d& R = d->pinocchio.oMi[system_->get_object_joint()].rotation();
  const auto S = d->object_jacobian.middleCols(io, no);
  // At most 6 columns: on the stack (no allocation in calcDiff).
  typedef Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 6> Matrix3Xd6;
  typedef Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 6> Matrix6Xd6;
  const Matrix3Xd6 S_angular = S.bottomRows<3>();
  Matrix6Xd6 dlocal(6, no);
  dlocal.topRows<3>().noalias() =
      pinocchio::skew(Vector3d(R.transpose() * object_wrench_.head<3>())) *
      S_angular;
  dlocal.bottomRows<3>().noalias() =
      pinocchio::skew(Vector3d(R.transpose() * object_wrench_.tail<3>())) *
      S_angular;
  d->dG_dq.block(io, io, no, no).noalias() -= S.transpose() * dlocal;
}

double ActionModelCQDC::get_torque_limit() const { return torque_limit_; }
void ActionModelCQDC::set_torque_limit(const double limit) {
  if (!(limit > 0.) || std::isnan(limit))
    CQDC_THROW("Invalid argument: torque_limit must be positive (inf: no "
               "limit), got " << limit);
  torque_limit_ = limit;
}
double ActionModelCQDC::get_kappa() const { return kappa_; }
void ActionModelCQDC::set_kappa(const double kappa) {
  if (!(kappa > 0.) || !std::isfinite(kappa))
    CQDC_THROW("Invalid argument: kappa must be positive and finite, got "
               << kappa);
  kappa_ = kappa;
}
const VectorXd& ActionModelCQDC::get_stiffness() const {
  return system_->get_stiffness();
}
double ActionModelCQDC::get_friction() const {
  return system_->get_friction();
}
double ActionModelCQDC::get_detection_distance() const {
  return system_->get_detection_distance();
}
const BarrierSolver& ActionModelCQDC::get_solver() const { return solver_; }
BarrierSolver& ActionModelCQDC::get_solver() { return solver_; }
MatrixXd ActionModelCQDC::get_Q() const {
  const Eigen::Index nv = static_cast<Eigen::Index>(state_->get_ndx());
  MatrixXd Q(nv, nv);
  computeQ(Q);
  return Q;
}

void ActionModelCQDC::print(std::ostream& os) const {
  os << "ActionModelCQDC {nq=" << state_->get_nx()
     << ", nv=" << state_->get_ndx() << ", nu=" << nu_ << ", h=" << h_
     << ", kappa=" << kappa_ << ", mu=" << system_->get_friction()
     << ", pairs=" << system_->get_pairs().size() << "}";
}

ActionDataCQDC::ActionDataCQDC(ActionModelCQDC* const model)
    : Base(model),
      pinocchio(*model->get_system()->get_model()),
      object(model->get_system()->get_object_model()),
      costs(model->get_costs()->createData(&shared)),
      distances(makeContactDistances(*model->get_system())),
      solver(model->get_state()->get_ndx()),
      Q(MatrixXd::Zero(static_cast<Eigen::Index>(model->get_state()->get_ndx()),
                       static_cast<Eigen::Index>(model->get_state()->get_ndx()))),
      Q_llt(static_cast<Eigen::Index>(model->get_state()->get_ndx())),
      Q_revision(std::numeric_limits<std::size_t>::max()),
      Q_h(0.) {
  // The costs write their derivatives straight into this data.
  costs->shareMemory(this);
  for (const ContactPair& p : model->get_system()->get_pairs()) {
    contacts.emplace_back(p.name, model->get_state()->get_ndx(), p.dofs);
    contact_derivatives.emplace_back(static_cast<Eigen::Index>(p.dofs.size()));
  }
  coulomb_offsets.assign(contacts.size(), 0.);
  // The object's coordinates couple with every finger in the barrier's
  // Hessian; the fingers' joints only through it.
  const QuasiDynamicSystem& system = *model->get_system();
  std::vector<int> object_dofs(static_cast<std::size_t>(system.get_object_nv()));
  std::iota(object_dofs.begin(), object_dofs.end(), system.get_object_idx_v());
  solver.allocate(contacts, object_dofs);
  const std::size_t nv = model->get_state()->get_ndx();
  const std::size_t nu = model->get_nu();
  const pinocchio::Model& pm = *model->get_system()->get_model();
  b = VectorXd::Zero(nv);
  dq = VectorXd::Zero(nv);
  dv_dq = MatrixXd::Zero(nv, nv);
  dv_du = MatrixXd::Zero(nv, nu);
  dG_dq = MatrixXd::Zero(nv, nv);
  force_dx = MatrixXd::Zero(3, nv);
  force_du = MatrixXd::Zero(3, nu);
  joint_torque = VectorXd::Zero(nu);
  spring_slope = VectorXd::Zero(nu);
  solver.springs.reserve(nu);
  torque_excess = VectorXd::Zero(nu);
  torque_dx = MatrixXd::Zero(nu, nv);
  torque_du = MatrixXd::Zero(nu, nu);
  const Eigen::Index no = model->get_system()->get_object_nv();
  gravity_dq = MatrixXd::Zero(no, no);
  object_jacobian = Matrix6Xd::Zero(6, nv);
  Jq = MatrixXd::Zero(nv, nv);
  Jv = MatrixXd::Zero(nv, nv);
  joint_jacobians.assign(static_cast<std::size_t>(pm.njoints),
                         Matrix6Xd::Zero(6, nv));
  joint_hessians.resize(static_cast<std::size_t>(pm.njoints));
  for (ContactPair const& p : model->get_system()->get_pairs()) {
    for (const pinocchio::JointIndex j : {p.joint_s, p.joint_x}) {
      if (j != 0 && joint_hessians[j].size() == 0) {
        joint_hessians[j] = Tensor3x(6, static_cast<Eigen::Index>(nv),
                                     static_cast<Eigen::Index>(nv));
        joint_hessians[j].setZero();
      }
    }
  }
}

}  // namespace cqdc
