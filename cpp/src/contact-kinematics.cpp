// BSD 3-Clause License.
#include "crocoddyl_cqdc/contact-kinematics.hpp"

#include <coal/distance.h>

#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>
#include <pinocchio/collision/coal-pinocchio-conversions.hpp>
#include <pinocchio/spatial.hpp>

namespace cqdc {

namespace {

// Linear-velocity Jacobian of the material point at p of a body whose WORLD
// spatial Jacobian is J: v_p = v_O + omega x p.
// Written into out (3 x cols of J), without a temporary.
template <typename Jacobian>
inline void pointJacobian(const Jacobian& J, const Vector3d& p, Matrix3Xd& out) {
  out.noalias() = pinocchio::skew(p) * J.template bottomRows<3>();
  out = J.template topRows<3>() - out;
}

// A unit vector orthogonal to n.
inline Vector3d tangentOf(const Vector3d& n) {
  const Vector3d e = std::abs(n(0)) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
  return n.cross(e).normalized();
}

}  // namespace

void getContactJointJacobians(const QuasiDynamicSystem& system,
                              const pinocchio::Data& pd,
                              std::vector<Matrix6Xd>& jacobians) {
  for (const pinocchio::JointIndex j : system.get_contact_joints())
    pinocchio::getJointJacobian(*system.get_model(), pd, j, pinocchio::WORLD,
                                jacobians[j]);
}

void getContactJointKinematicHessians(const QuasiDynamicSystem& system,
                                      const pinocchio::Data& pd,
                                      std::vector<Tensor3x>& hessians) {
  for (const pinocchio::JointIndex j : system.get_contact_joints())
    pinocchio::getJointKinematicHessian(*system.get_model(), pd, j,
                                        pinocchio::WORLD, hessians[j]);
}

ContactDistanceVector makeContactDistances(const QuasiDynamicSystem& system) {
  const pinocchio::GeometryModel& geometry = *system.get_geometry();
  ContactDistanceVector distances;
  for (const ContactPair& pair : system.get_pairs())
    distances.emplace_back(
        geometry.geometryObjects[pair.shape_geometry].geometry.get(),
        geometry.geometryObjects[pair.sphere_geometry].geometry.get());
  return distances;
}

void computeContactKinematics(const QuasiDynamicSystem& system,
                              const pinocchio::Data& pd,
                              const std::vector<Matrix6Xd>& jacobians,
                              ContactDistanceVector& distances,
                              std::vector<ContactData>& contacts) {
  const pinocchio::GeometryModel& geometry = *system.get_geometry();
  const double detection_distance = system.get_detection_distance();
  coal::DistanceRequest request(true);
  request.enable_signed_distance = true;
  const std::vector<ContactPair>& pairs = system.get_pairs();
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const ContactPair& pair = pairs[i];
    ContactData& c = contacts[i];
    const auto& gs = geometry.geometryObjects[pair.sphere_geometry];
    const auto& gx = geometry.geometryObjects[pair.shape_geometry];
    const pinocchio::SE3 oMs = pd.oMi[pair.sphere_joint] * gs.placement;
    const pinocchio::SE3 oMx = pd.oMi[pair.shape_joint] * gx.placement;
    ContactDistance& query = distances[i];
    if (query.shape != gx.geometry.get() || query.sphere != gs.geometry.get())
      query = ContactDistance(gx.geometry.get(), gs.geometry.get());
    coal::DistanceResult result;
    query.compute(pinocchio::toCoalTransform3s(oMx),
                  pinocchio::toCoalTransform3s(oMs), request, result);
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
    c.t1 = tangentOf(c.normal);
    c.t2 = c.normal.cross(c.t1);
    if (!c.active) continue;
    const Matrix3d& R = oMx.rotation();
    const Vector3d c_local = R.transpose() * (c.c - oMx.translation());
    c.K = R * signedDistanceHessian(pair, c_local, R.transpose() * c.n) *
          R.transpose();
    // W = (velocity of pS on S) - (velocity of pX on X), without temporaries.
    pointJacobian(jacobians[pair.sphere_joint], c.pS, c.W);
    const Matrix6Xd& JX = jacobians[pair.shape_joint];
    const Matrix3d skew_pX = pinocchio::skew(c.pX);
    for (Eigen::Index j = 0; j < c.W.cols(); ++j) {
      const Vector3d vX = JX.col(j).head<3>() - skew_pX * JX.col(j).tail<3>();
      c.W.col(j) -= vX;
    }
    for (std::size_t k = 0; k < c.dofs.size(); ++k)
      c.Wd.col(static_cast<Eigen::Index>(k)) = c.W.col(c.dofs[k]);
  }
}

void computeContactForces(const QuasiDynamicSystem& system, const double mu,
                          std::vector<ContactData>& contacts) {
  const std::vector<ContactPair>& pairs = system.get_pairs();
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    ContactData& c = contacts[i];
    if (!c.active) continue;
    c.force = pairs[i].sphere_is_object ? c.f : Vector3d(-c.f);
    c.lambda(0) = c.force.dot(c.normal);
    c.lambda(1) = mu > 0. ? c.force.dot(c.t1) / mu : 0.;
    c.lambda(2) = mu > 0. ? c.force.dot(c.t2) / mu : 0.;
  }
}

void addContactForceDerivatives(const ContactPair& pair, const ContactData& c,
                                const std::vector<Matrix6Xd>& jacobians,
                                const std::vector<Tensor3x>& hessians,
                                const VectorXd& v_full, const double mu,
                                const double h, const double kappa,
                                ContactDerivativeData& d, MatrixXd& dG_dq) {
  // Only the dofs that move S or X enter: every matrix below is restricted
  // to them (k columns), and the contribution lands on dG_dq(dofs, dofs).
  const std::vector<int>& dofs = c.dofs;
  const Eigen::Index k = static_cast<Eigen::Index>(dofs.size());
  const Eigen::Index nv = v_full.size();
  for (Eigen::Index a = 0; a < k; ++a) {
    d.JS.col(a) = jacobians[pair.sphere_joint].col(dofs[a]);
    d.JX.col(a) = jacobians[pair.shape_joint].col(dofs[a]);
    d.v(a) = v_full(dofs[a]);
  }
  const double r = pair.sphere_radius;
  const double mu2 = mu * mu;

  // How the contact frame moves with q (3 x k).
  pointJacobian(d.JS, c.c, d.dc);
  pointJacobian(d.JX, c.c, d.Wc);
  d.Wc = d.dc - d.Wc;
  d.dphi.noalias() = c.n.transpose() * d.Wc;
  d.dn.noalias() = -pinocchio::skew(c.n) * d.JX.bottomRows<3>();
  d.df_dq.noalias() = c.K * d.Wc;  // scratch until df_dq is computed below
  d.dn += d.df_dq;
  d.dpS = d.dc - r * d.dn;
  d.dpX = d.dc - (c.phi + r) * d.dn;
  d.dpX.noalias() -= c.n * d.dphi;

  // A = d(W v)/dq at fixed v and B = d(W' f)/dq at fixed f, from the
  // kinematic Hessians H(m, i, j) = dJ(m, i)/dq_j of both bodies.
  d.A.setZero();
  d.B.setZero();
  const struct {
    pinocchio::JointIndex joint;
    const Matrix6Xd* J;
    const Vector3d* p;
    const Matrix3Xd* dp;
    double sign;
    const std::vector<int>* support;
  } sides[2] = {{pair.sphere_joint, &d.JS, &c.pS, &d.dpS, 1., &pair.sphere_dofs},
                {pair.shape_joint, &d.JX, &c.pX, &d.dpX, -1., &pair.shape_dofs}};
  for (const auto& side : sides) {
    if (side.joint == 0) continue;
    const double* H = hessians[side.joint].data();
    const Vector3d& p = *side.p;
    Eigen::Matrix<double, 6, 1> F;
    F.head<3>() = c.f;
    F.tail<3>() = p.cross(c.f);
    const Vector3d omega = side.J->bottomRows<3>() * d.v;
    d.dJv.setZero();
    // The Hessian is zero unless both coordinates move the body.
    for (const int b : *side.support) {
      for (const int a : *side.support) {
        const Eigen::Map<const Eigen::Matrix<double, 6, 1>> hab(
            H + 6 * dofs[a] + 6 * nv * dofs[b]);
        d.dJv.col(b) += hab * d.v(a);
        d.B(a, b) += side.sign * hab.dot(F);
      }
    }
    // A += sign (dJv_lin - [p] dJv_ang + [omega] dp), term by term.
    d.fdp.noalias() = pinocchio::skew(p) * d.dJv.bottomRows<3>();
    d.fdp = d.dJv.topRows<3>() - d.fdp;
    d.df_dq.noalias() = pinocchio::skew(omega) * (*side.dp);
    d.fdp += d.df_dq;
    d.A += side.sign * d.fdp;
    // Small products: coefficient-wise beats the blocked GEMM kernel. Rows
    // of the body's Jacobian outside its support are zero: skipped.
    d.fdp.noalias() = pinocchio::skew(c.f).lazyProduct(*side.dp);
    for (const int a : *side.support)
      d.B.row(a).noalias() -=
          side.sign * side.J->col(a).tail<3>().transpose().lazyProduct(d.fdp);
  }

  // Partials of the contact force f(w, n, s) at the solution.
  const double wn = c.n.dot(c.w);
  const Vector3d tangential = c.w - wn * c.n;
  const Vector3d a = c.s * c.n - mu2 * tangential;
  const double scale = 2. / (kappa * c.alpha);
  Matrix3d& df_dw = d.df_dw;
  df_dw = c.n * c.n.transpose() -
          mu2 * (Matrix3d::Identity() - c.n * c.n.transpose()) -
          (2. / c.alpha) * a * a.transpose();
  df_dw *= scale;
  const Vector3d df_ds = scale * (c.n - (2. * c.s / c.alpha) * a);
  const Matrix3d da_dn = (1. + mu2) * c.n * c.w.transpose() +
                         (c.s + mu2 * wn) * Matrix3d::Identity();
  const Matrix3d df_dn =
      scale * (da_dn - (2. * (c.s + mu2 * wn) / c.alpha) * a * c.w.transpose());
  d.df_dq.noalias() = df_dw.lazyProduct(d.A);
  d.df_dq.noalias() += df_dn.lazyProduct(d.dn);
  d.dphi_h = d.dphi / h;
  d.df_dq.noalias() += df_ds * d.dphi_h;
  d.B.noalias() += c.Wd.transpose().lazyProduct(d.df_dq);
  for (Eigen::Index b = 0; b < k; ++b)
    for (Eigen::Index a = 0; a < k; ++a) dG_dq(dofs[a], dofs[b]) -= d.B(a, b);
}

}  // namespace cqdc
