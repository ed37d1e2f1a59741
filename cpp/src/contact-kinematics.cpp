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
template <typename Jacobian>
inline Matrix3Xd pointJacobian(const Jacobian& J, const Vector3d& p) {
  return J.template topRows<3>() - pinocchio::skew(p) * J.template bottomRows<3>();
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

void computeContactKinematics(const QuasiDynamicSystem& system,
                              const pinocchio::Data& pd,
                              const std::vector<Matrix6Xd>& jacobians,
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
    c.t1 = tangentOf(c.normal);
    c.t2 = c.normal.cross(c.t1);
    if (!c.active) continue;
    const Matrix3d& R = oMx.rotation();
    const Vector3d c_local = R.transpose() * (c.c - oMx.translation());
    c.K = R * signedDistanceHessian(pair, c_local, R.transpose() * c.n) *
          R.transpose();
    c.W = pointJacobian(jacobians[pair.sphere_joint], c.pS) -
          pointJacobian(jacobians[pair.shape_joint], c.pX);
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
                                MatrixXd& dG_dq) {
  // Only the dofs that move S or X enter: every matrix below is restricted
  // to them (k columns), and the contribution lands on dG_dq(dofs, dofs).
  const std::vector<int>& dofs = c.dofs;
  const Eigen::Index k = static_cast<Eigen::Index>(dofs.size());
  const Eigen::Index nv = v_full.size();
  const Matrix6Xd JS = jacobians[pair.sphere_joint](Eigen::all, dofs);
  const Matrix6Xd JX = jacobians[pair.shape_joint](Eigen::all, dofs);
  const VectorXd v = v_full(dofs);
  const double r = pair.sphere_radius;
  const double mu2 = mu * mu;

  // How the contact frame moves with q (3 x k).
  const Matrix3Xd dc = pointJacobian(JS, c.c);
  const Matrix3Xd Wc = dc - pointJacobian(JX, c.c);
  const Eigen::RowVectorXd dphi = c.n.transpose() * Wc;
  const Matrix3Xd dn = -pinocchio::skew(c.n) * JX.bottomRows<3>() + c.K * Wc;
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
    const double* H = hessians[side.joint].data();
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
    A += side.sign * (dJv.topRows<3>() - pinocchio::skew(p) * dJv.bottomRows<3>() +
                      pinocchio::skew(omega) * (*side.dp));
    // Small products: coefficient-wise beats the blocked GEMM kernel.
    const Matrix3Xd fdp = pinocchio::skew(c.f).lazyProduct(*side.dp);
    B.noalias() -= side.sign * side.J->bottomRows<3>().transpose().lazyProduct(fdp);
  }

  // Partials of the contact force f(w, n, s) at the solution.
  const double wn = c.n.dot(c.w);
  const Vector3d tangential = c.w - wn * c.n;
  const Vector3d a = c.s * c.n - mu2 * tangential;
  const double scale = 2. / (kappa * c.alpha);
  Matrix3d df_dw = c.n * c.n.transpose() -
                   mu2 * (Matrix3d::Identity() - c.n * c.n.transpose()) -
                   (2. / c.alpha) * a * a.transpose();
  df_dw *= scale;
  const Vector3d df_ds = scale * (c.n - (2. * c.s / c.alpha) * a);
  const Matrix3d da_dn = (1. + mu2) * c.n * c.w.transpose() +
                         (c.s + mu2 * wn) * Matrix3d::Identity();
  const Matrix3d df_dn =
      scale * (da_dn - (2. * (c.s + mu2 * wn) / c.alpha) * a * c.w.transpose());
  Matrix3Xd df_dq = df_dw.lazyProduct(A);
  df_dq.noalias() += df_dn.lazyProduct(dn);
  df_dq.noalias() += df_ds * (dphi / h);
  B.noalias() += c.Wd.transpose().lazyProduct(df_dq);
  dG_dq(dofs, dofs) -= B;
}

}  // namespace cqdc
