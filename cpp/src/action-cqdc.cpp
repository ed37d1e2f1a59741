// BSD 3-Clause License.
#include "crocoddyl_cqdc/action-cqdc.hpp"

#include <coal/distance.h>
#include <omp.h>

#include <cstring>
#include <typeinfo>
#include <cmath>
#include <limits>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/collision/coal-pinocchio-conversions.hpp>

#include "crocoddyl_cqdc/parameters.hpp"

namespace cqdc {

namespace {

inline Matrix3d skew(const Vector3d& a) {
  Matrix3d m;
  m << 0., -a(2), a(1), a(2), 0., -a(0), -a(1), a(0), 0.;
  return m;
}

// Linear-velocity Jacobian of the material point at p of a body whose WORLD
// spatial Jacobian is J: v_p = v_O + omega x p.
inline Matrix3Xd pointJacobian(const Matrix6Xd& J, const Vector3d& p) {
  return J.topRows<3>() - skew(p) * J.bottomRows<3>();
}

// Whether r is a crocoddyl::ResidualModelState. Crocoddyl's multibody
// headers do not compile against Pinocchio 4's, so the class is recognised
// by its RTTI name (the comparison libstdc++'s dynamic_cast makes as well).
inline bool isCrocoddylStateResidual(const crocoddyl::ResidualModelAbstract& r) {
  return std::strcmp(typeid(r).name(),
                     "N9crocoddyl21ResidualModelStateTplIdEE") == 0;
}

// A unit vector orthogonal to n.
inline Vector3d tangentOf(const Vector3d& n) {
  const Vector3d e = std::abs(n(0)) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
  return n.cross(e).normalized();
}

}  // namespace

ActionModelCQDC::ActionModelCQDC(std::shared_ptr<QuasiDynamicSystem> system,
                                 std::shared_ptr<crocoddyl::CostModelSum> costs,
                                 const double h, const double kappa)
    : Base(system->get_state(), system->get_nu(), costs->get_nr()),
      system_(system),
      costs_(costs),
      h_(h),
      kappa_(kappa) {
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
  const pinocchio::Model& model = *system_->get_model();
  contact_joints_.assign(static_cast<std::size_t>(model.njoints), 0);
  for (const ContactPair& p : system_->get_pairs()) {
    contact_joints_[p.sphere_joint] = 1;
    contact_joints_[p.shape_joint] = 1;
  }
  contact_joints_[0] = 0;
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
  if (!omp_in_parallel()) throw std::invalid_argument(d->error);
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

void ActionModelCQDC::computeContacts(Data* d) const {
  const pinocchio::Model& model = *system_->get_model();
  const pinocchio::GeometryModel& geometry = *system_->get_geometry();
  pinocchio::Data& pd = d->pinocchio;
  for (std::size_t j = 1; j < contact_joints_.size(); ++j) {
    if (contact_joints_[j])
      pinocchio::getJointJacobian(model, pd, j, pinocchio::WORLD,
                                  d->joint_jacobians[j]);
  }
  const double detection_distance = system_->get_detection_distance();
  coal::DistanceRequest request(true);
  request.enable_signed_distance = true;
  const std::vector<ContactPair>& pairs = system_->get_pairs();
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const ContactPair& pair = pairs[i];
    ContactPoint& c = d->contacts[i];
    const auto& gs = geometry.geometryObjects[pair.sphere_geometry];
    const auto& gx = geometry.geometryObjects[pair.shape_geometry];
    const pinocchio::SE3 oMs = pd.oMi[pair.sphere_joint] * gs.placement;
    const pinocchio::SE3 oMx = pd.oMi[pair.shape_joint] * gx.placement;
    coal::DistanceResult result;
    coal::distance(gx.geometry.get(), pinocchio::toCoalTransform3s(oMx),
                   gs.geometry.get(), pinocchio::toCoalTransform3s(oMs),
                   request, result);
    c.phi = result.min_distance;
    c.active = c.phi <= detection_distance;
    c.lambda.setZero();
    c.force.setZero();
    c.f.setZero();
    // Normal from X to S (coal's normal points from its first object).
    c.n = result.normal.normalized();
    c.c = oMs.translation();
    const double r = pair.sphere_radius;
    c.pS = c.c - r * c.n;
    c.pX = c.c - (c.phi + r) * c.n;
    const double sign = pair.sphere_is_object ? 1. : -1.;
    c.normal = sign * c.n;
    c.point_object = pair.sphere_is_object ? c.pS : c.pX;
    c.point_other = pair.sphere_is_object ? c.pX : c.pS;
    if (!c.active) continue;
    const Matrix3d& R = oMx.rotation();
    const Vector3d c_local = R.transpose() * (c.c - oMx.translation());
    c.K = R * signedDistanceHessian(pair, c_local, R.transpose() * c.n) *
          R.transpose();
    c.W = pointJacobian(d->joint_jacobians[pair.sphere_joint], c.pS) -
          pointJacobian(d->joint_jacobians[pair.shape_joint], c.pX);
    for (std::size_t k = 0; k < c.dofs.size(); ++k)
      c.Wd.col(static_cast<Eigen::Index>(k)) = c.W.col(c.dofs[k]);
  }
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
  const VectorXd& stiffness = system_->get_stiffness();
  const std::vector<int>& hand = system_->get_hand_idx_v();
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    d->b(hand[i]) = -stiffness(k) * u(k);
  }
  computeContacts(d);
  const double mu = system_->get_friction();
  const BarrierStatus status =
      solver_.solve(d->solver, d->Q, d->Q_llt, d->b, d->contacts, mu, h_, kappa_);
  if (status == BarrierStatus::Infeasible) {
    std::ostringstream msg;
    msg << "No strictly feasible velocity for the contact cones at this "
           "configuration; penetrating pairs:";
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
  pinocchio::integrate(model, x, d->dq, d->xnext);
  const std::vector<ContactPair>& pairs = system_->get_pairs();
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    ContactPoint& c = d->contacts[i];
    if (!c.active) continue;
    c.force = pairs[i].sphere_is_object ? c.f : Vector3d(-c.f);
    c.t1 = tangentOf(c.normal);
    c.t2 = c.normal.cross(c.t1);
    c.lambda(0) = c.force.dot(c.normal);
    c.lambda(1) = mu > 0. ? c.force.dot(c.t1) / mu : 0.;
    c.lambda(2) = mu > 0. ? c.force.dot(c.t2) / mu : 0.;
  }
  costs_->calc(d->costs, x, u);
  d->cost = d->costs->cost;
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

void ActionModelCQDC::addContactDerivatives(Data* d, const ContactPoint& c,
                                            const ContactPair& pair) const {
  // Only the dofs that move S or X enter: every matrix below is restricted
  // to them (k columns), and the contribution lands on dG_dq(dofs, dofs).
  const std::vector<int>& dofs = c.dofs;
  const Eigen::Index k = static_cast<Eigen::Index>(dofs.size());
  const Eigen::Index nv = static_cast<Eigen::Index>(state_->get_ndx());
  const Matrix6Xd JS = d->joint_jacobians[pair.sphere_joint](Eigen::all, dofs);
  const Matrix6Xd JX = d->joint_jacobians[pair.shape_joint](Eigen::all, dofs);
  const VectorXd v = d->solver.v(dofs);
  const double r = pair.sphere_radius;
  const double mu2 = system_->get_friction() * system_->get_friction();

  // How the contact frame moves with q (3 x k).
  const Matrix3Xd dc = pointJacobian(JS, c.c);
  const Matrix3Xd Wc = dc - pointJacobian(JX, c.c);
  const Eigen::RowVectorXd dphi = c.n.transpose() * Wc;
  const Matrix3Xd dn = -skew(c.n) * JX.bottomRows<3>() + c.K * Wc;
  const Matrix3Xd dpS = dc - r * dn;
  const Matrix3Xd dpX = dc - (c.phi + r) * dn - c.n * dphi;

  // A = d(W v)/dq at fixed v and B = d(W' f)/dq at fixed f, from the
  // kinematic Hessians H(m, i, j) = dJ(m, i)/dq_j of both bodies.
  Matrix3Xd A = Matrix3Xd::Zero(3, k);
  MatrixXd B = MatrixXd::Zero(k, k);
  const struct {
    pinocchio::JointIndex joint;
    const Matrix6Xd* J;
    const Vector3d* p;
    const Matrix3Xd* dp;
    double sign;
  } sides[2] = {{pair.sphere_joint, &JS, &c.pS, &dpS, 1.},
                {pair.shape_joint, &JX, &c.pX, &dpX, -1.}};
  Matrix6Xd dJv(6, k);
  for (const auto& side : sides) {
    if (side.joint == 0) continue;
    const double* H = d->joint_hessians[side.joint].data();
    const Vector3d& p = *side.p;
    Eigen::Matrix<double, 6, 1> F;
    F.head<3>() = c.f;
    F.tail<3>() = p.cross(c.f);
    const Vector3d omega = side.J->bottomRows<3>() * v;
    dJv.setZero();
    for (Eigen::Index b = 0; b < k; ++b) {
      for (Eigen::Index a = 0; a < k; ++a) {
        const Eigen::Map<const Eigen::Matrix<double, 6, 1>> h(
            H + 6 * dofs[a] + 6 * nv * dofs[b]);
        dJv.col(b) += h * v(a);
        B(a, b) += side.sign * h.dot(F);
      }
    }
    A += side.sign * (dJv.topRows<3>() - skew(p) * dJv.bottomRows<3>() +
                      skew(omega) * (*side.dp));
    B.noalias() -= side.sign * side.J->bottomRows<3>().transpose() *
                   (skew(c.f) * (*side.dp));
  }

  // Partials of the contact force f(w, n, s) at the solution.
  const double wn = c.n.dot(c.w);
  const Vector3d tangential = c.w - wn * c.n;
  const Vector3d a = c.s * c.n - mu2 * tangential;
  const double scale = 2. / (kappa_ * c.alpha);
  Matrix3d df_dw = c.n * c.n.transpose() -
                   mu2 * (Matrix3d::Identity() - c.n * c.n.transpose()) -
                   (2. / c.alpha) * a * a.transpose();
  df_dw *= scale;
  const Vector3d df_ds = scale * (c.n - (2. * c.s / c.alpha) * a);
  const Matrix3d da_dn = (1. + mu2) * c.n * c.w.transpose() +
                         (c.s + mu2 * wn) * Matrix3d::Identity();
  const Matrix3d df_dn =
      scale * (da_dn - (2. * (c.s + mu2 * wn) / c.alpha) * a * c.w.transpose());
  const Matrix3Xd df_dq = df_dw * A + df_dn * dn + df_ds * (dphi / h_);
  B.noalias() += c.Wd.transpose() * df_dq;
  d->dG_dq(dofs, dofs) -= B;
}

void ActionModelCQDC::calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                               const Eigen::Ref<const VectorXd>& x,
                               const Eigen::Ref<const VectorXd>& u) {
  Data* d = static_cast<Data*>(data.get());
  if (!validateDiff(d, x, &u)) return;
  const pinocchio::Model& model = *system_->get_model();
  pinocchio::Data& pd = d->pinocchio;
  const int io = system_->get_object_idx_v(), no = system_->get_object_nv();

  // dv*/du = H^-1 [0; K_r].
  d->dv_du.setZero();
  const VectorXd& stiffness = system_->get_stiffness();
  const std::vector<int>& hand = system_->get_hand_idx_v();
  for (std::size_t i = 0; i < hand.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    d->dv_du(hand[i], k) = stiffness(k);
  }
  d->solver.llt.solveInPlace(d->dv_du);

  // Partial of the optimality condition Qv + b - sum W'f = 0 in q.
  d->dG_dq.setZero();
  pinocchio::computeGeneralizedGravityDerivatives(
      system_->get_object_model(), d->object,
      x.segment(system_->get_object_idx_q(), system_->get_object_nq()),
      d->gravity_dq);
  d->dG_dq.block(io, io, no, no) = d->gravity_dq;
  const std::vector<ContactPair>& pairs = system_->get_pairs();
  bool any_active = false;
  for (const ContactPoint& c : d->contacts) any_active = any_active || c.active;
  if (any_active) {
    pinocchio::computeJointKinematicHessians(model, pd, x);
    for (std::size_t j = 1; j < contact_joints_.size(); ++j) {
      if (contact_joints_[j])
        pinocchio::getJointKinematicHessian(model, pd, j, pinocchio::WORLD,
                                            d->joint_hessians[j]);
    }
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      if (d->contacts[i].active)
        addContactDerivatives(d, d->contacts[i], pairs[i]);
    }
  }
  d->dv_dq = -d->solver.llt.solve(d->dG_dq);

  pinocchio::dIntegrate(model, x, d->dq, d->Jq, pinocchio::ARG0);
  pinocchio::dIntegrate(model, x, d->dq, d->Jv, pinocchio::ARG1);
  // d integrate / dv is the identity on the hand and a block on the object.
  d->Fx = h_ * d->dv_dq;
  d->Fu = h_ * d->dv_du;
  d->Fx.middleRows(io, no) =
      h_ * d->Jv.block(io, io, no, no) * d->dv_dq.middleRows(io, no);
  d->Fu.middleRows(io, no) =
      h_ * d->Jv.block(io, io, no, no) * d->dv_du.middleRows(io, no);
  d->Fx += d->Jq;
  if (!d->Fx.allFinite() || !d->Fu.allFinite()) {
    fail(d, x, "The dynamics derivatives are not finite at this (x, u)");
    return;
  }

  costs_->calcDiff(d->costs, x, u);
  d->Lx = d->costs->Lx;
  d->Lu = d->costs->Lu;
  d->Lxx = d->costs->Lxx;
  d->Lxu = d->costs->Lxu;
  d->Luu = d->costs->Luu;
  if (!d->Lx.allFinite() || !d->Lu.allFinite() || !d->Lxx.allFinite() ||
      !d->Lxu.allFinite() || !d->Luu.allFinite()) {
    fail(d, x, "The cost derivatives are not finite at this (x, u): values "
               "out of range");
  }
}

void ActionModelCQDC::calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                               const Eigen::Ref<const VectorXd>& x) {
  Data* d = static_cast<Data*>(data.get());
  if (!validateDiff(d, x, nullptr)) return;
  costs_->calcDiff(d->costs, x);
  d->Lx = d->costs->Lx;
  d->Lxx = d->costs->Lxx;
  if (!d->Lx.allFinite() || !d->Lxx.allFinite()) {
    fail(d, x, "The cost derivatives are not finite at this x: values out "
               "of range");
  }
}

std::shared_ptr<crocoddyl::ActionDataAbstract> ActionModelCQDC::createData() {
  return std::allocate_shared<Data>(Eigen::aligned_allocator<Data>(), this);
}

bool ActionModelCQDC::checkData(
    const std::shared_ptr<ActionDataAbstract>& data) {
  return std::dynamic_pointer_cast<Data>(data) != nullptr;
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
      solver(model->get_state()->get_ndx()),
      Q(MatrixXd::Zero(static_cast<Eigen::Index>(model->get_state()->get_ndx()),
                       static_cast<Eigen::Index>(model->get_state()->get_ndx()))),
      Q_llt(static_cast<Eigen::Index>(model->get_state()->get_ndx())),
      Q_revision(std::numeric_limits<std::size_t>::max()),
      Q_h(0.) {
  for (const ContactPair& p : model->get_system()->get_pairs())
    contacts.emplace_back(p.name, model->get_state()->get_ndx(), p.dofs);
  const std::size_t nv = model->get_state()->get_ndx();
  const std::size_t nu = model->get_nu();
  const pinocchio::Model& pm = *model->get_system()->get_model();
  b = VectorXd::Zero(nv);
  dq = VectorXd::Zero(nv);
  dv_dq = MatrixXd::Zero(nv, nv);
  dv_du = MatrixXd::Zero(nv, nu);
  dG_dq = MatrixXd::Zero(nv, nv);
  const Eigen::Index no = model->get_system()->get_object_nv();
  gravity_dq = MatrixXd::Zero(no, no);
  Jq = MatrixXd::Zero(nv, nv);
  Jv = MatrixXd::Zero(nv, nv);
  joint_jacobians.assign(static_cast<std::size_t>(pm.njoints),
                         Matrix6Xd::Zero(6, nv));
  joint_hessians.resize(static_cast<std::size_t>(pm.njoints));
  for (ContactPair const& p : model->get_system()->get_pairs()) {
    for (const pinocchio::JointIndex j : {p.sphere_joint, p.shape_joint}) {
      if (j != 0 && joint_hessians[j].size() == 0) {
        joint_hessians[j] = Tensor3x(6, static_cast<Eigen::Index>(nv),
                                     static_cast<Eigen::Index>(nv));
        joint_hessians[j].setZero();
      }
    }
  }
}

}  // namespace cqdc
