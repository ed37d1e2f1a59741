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

// A new step of the pair: its distance, whether it is active, no force.
inline void startContact(const double phi, const double detection_distance,
                         ContactData& c) {
  c.phi = phi;
  c.active = c.phi <= detection_distance;
  c.lambda.setZero();
  c.force.setZero();
  c.f.setZero();
}

// The public fields, from the object's side, and the tangents.
inline void setPublicFrame(const ContactPair& pair, ContactData& c) {
  const double sign = pair.s_is_object ? 1. : -1.;
  c.normal = sign * c.n;
  c.point_object = pair.s_is_object ? c.pS : c.pX;
  c.point_other = pair.s_is_object ? c.pX : c.pS;
  c.t1 = tangentOf(c.normal);
  c.t2 = c.normal.cross(c.t1);
}

// W = (velocity of pS on S) - (velocity of pX on X), without temporaries.
inline void computeRelativeJacobian(const ContactPair& pair,
                                    const std::vector<Matrix6Xd>& jacobians,
                                    ContactData& c) {
  pointJacobian(jacobians[pair.joint_s], c.pS, c.W);
  const Matrix6Xd& JX = jacobians[pair.joint_x];
  const Matrix3d skew_pX = pinocchio::skew(c.pX);
  for (Eigen::Index j = 0; j < c.W.cols(); ++j) {
    const Vector3d vX = JX.col(j).head<3>() - skew_pX * JX.col(j).tail<3>();
    c.W.col(j) -= vX;
  }
  for (std::size_t k = 0; k < c.dofs.size(); ++k)
    c.Wd.col(static_cast<Eigen::Index>(k)) = c.W.col(c.dofs[k]);
}

// Relative tolerance of the feature identification: coal's witness points
// are exact to about 1e-12 m on polytopes and capsules (GJK and EPA at
// the tolerances below), to 1e-7 of the size when a cylinder is involved.
constexpr double kFeatureTolerance = 1e-7;
constexpr double kCurvedFeatureTolerance = 1e-5;
// A refined solution farther than this from coal's (phi, and the witness
// points) is rejected: the features were ambiguous. coal's own errors are
// far below: about 1e-12 m, 1e-7 m on phi with a cylinder, whose witness
// points can then be off by about sqrt(2 r 1e-7) along its surface.
constexpr double kRefineAgreement = 1e-6;
constexpr double kRefinePointAgreement = 1e-5;
constexpr double kCurvedRefinePointAgreement = 3e-4;

void computeConvexContact(const ContactPair& pair,
                          const pinocchio::GeometryModel& geometry,
                          const pinocchio::Data& pd,
                          const std::vector<Matrix6Xd>& jacobians,
                          const double detection_distance,
                          ContactDistance& query, ContactData& c) {
  const pinocchio::SE3 oMs =
      pd.oMi[pair.joint_s] * geometry.geometryObjects[pair.geometry_s].placement;
  const pinocchio::SE3 oMx =
      pd.oMi[pair.joint_x] * geometry.geometryObjects[pair.geometry_x].placement;
  const bool curved = pair.shape_s.curved() || pair.shape_x.curved();
  coal::DistanceRequest request(true);
  request.enable_signed_distance = true;
  // GJK is exact on polytopes and swept spheres at this tolerance; EPA on
  // curved shapes does not get much below 1e-7 (if it fails, the query is
  // asked again at coal's defaults).
  request.gjk_tolerance = 1e-10;
  request.epa_tolerance = curved ? 1e-7 : 1e-10;
  const coal::Transform3s tx = pinocchio::toCoalTransform3s(oMx);
  const coal::Transform3s ts = pinocchio::toCoalTransform3s(oMs);
  coal::DistanceResult result;
  query.compute(tx, ts, request, result);
  if (!(std::abs(result.min_distance) < 1e10) || !result.normal.allFinite()) {
    coal::DistanceRequest fallback(true);
    fallback.enable_signed_distance = true;
    result = coal::DistanceResult();
    query.compute(tx, ts, fallback, result);
  }
  // coal's normal points from its first object, X, to S.
  startContact(result.min_distance, detection_distance, c);
  c.n = result.normal.normalized();
  c.pX = result.nearest_points[0];
  c.pS = result.nearest_points[1];
  c.refined = false;
  c.feature_s = ConvexFeature();
  c.feature_x = ConvexFeature();
  if (c.active) {
    const double tolerance =
        curved ? kCurvedFeatureTolerance : kFeatureTolerance;
    c.feature_s = identifyFeature(pair.shape_s, oMs, c.pS, -c.n, tolerance);
    c.feature_x = identifyFeature(pair.shape_x, oMx, c.pX, c.n, tolerance);
    Vector3d n = c.n, pS, pX;
    double phi;
    const double points =
        curved ? kCurvedRefinePointAgreement : kRefinePointAgreement;
    if (refineConvexContact(c.feature_s, c.feature_x, n, phi, pS, pX) &&
        std::abs(phi - c.phi) <= kRefineAgreement &&
        (pS - c.pS).norm() <= points && (pX - c.pX).norm() <= points) {
      c.n = n;
      c.phi = phi;
      c.pS = pS;
      c.pX = pX;
      c.refined = true;
    }
  }
  c.c = c.pS;
  setPublicFrame(pair, c);
  if (c.active) computeRelativeJacobian(pair, jacobians, c);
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
  for (const ContactPair& pair : system.get_pairs()) {
    if (pair.kind == PairKind::Convex) {
      distances.emplace_back(pair.shape_x.geometry.get(),
                             pair.shape_s.geometry.get());
    } else {
      distances.emplace_back(
          geometry.geometryObjects[pair.geometry_x].geometry.get(),
          geometry.geometryObjects[pair.geometry_s].geometry.get());
    }
  }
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
    if (pair.kind == PairKind::Convex) {
      computeConvexContact(pair, geometry, pd, jacobians, detection_distance,
                           distances[i], c);
      continue;
    }
    const auto& gs = geometry.geometryObjects[pair.geometry_s];
    const auto& gx = geometry.geometryObjects[pair.geometry_x];
    const pinocchio::SE3 oMs = pd.oMi[pair.joint_s] * gs.placement;
    const pinocchio::SE3 oMx = pd.oMi[pair.joint_x] * gx.placement;
    ContactDistance& query = distances[i];
    if (query.x != gx.geometry.get() || query.s != gs.geometry.get())
      query = ContactDistance(gx.geometry.get(), gs.geometry.get());
    coal::DistanceResult result;
    query.compute(pinocchio::toCoalTransform3s(oMx),
                  pinocchio::toCoalTransform3s(oMs), request, result);
    startContact(result.min_distance, detection_distance, c);
    // Normal from X to S (coal's normal points from its first object).
    c.n = result.normal.normalized();
    c.c = oMs.translation();
    const double r = pair.sphere_radius;
    c.pS = c.c - r * c.n;
    c.pX = c.c - (c.phi + r) * c.n;
    setPublicFrame(pair, c);
    if (!c.active) continue;
    const Matrix3d& R = oMx.rotation();
    const Vector3d c_local = R.transpose() * (c.c - oMx.translation());
    c.K = R * signedDistanceHessian(pair, c_local, R.transpose() * c.n) *
          R.transpose();
    computeRelativeJacobian(pair, jacobians, c);
  }
  for (std::size_t i = 0; i < contacts.size(); ++i)
    contacts[i].frictional = system.hasFriction(i, contacts[i].phi);
}

void computeContactForces(const QuasiDynamicSystem& system, const double mu,
                          std::vector<ContactData>& contacts) {
  const std::vector<ContactPair>& pairs = system.get_pairs();
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    ContactData& c = contacts[i];
    if (!c.active) continue;
    c.force = pairs[i].s_is_object ? c.f : Vector3d(-c.f);
    c.lambda(0) = c.force.dot(c.normal);
    const double m = c.frictional ? mu : 0.;
    c.lambda(1) = m > 0. ? c.force.dot(c.t1) / m : 0.;
    c.lambda(2) = m > 0. ? c.force.dot(c.t2) / m : 0.;
  }
}

void addContactForceDerivatives(const ContactPair& pair, const ContactData& c,
                                const std::vector<Matrix6Xd>& jacobians,
                                const std::vector<Tensor3x>& hessians,
                                const VectorXd& v_full, const double friction,
                                const double h, const double kappa,
                                ContactDerivativeData& d, MatrixXd& dG_dq) {
  const double mu = c.frictional ? friction : 0.;
  // Only the dofs that move S or X enter: every matrix below is restricted
  // to them (k columns), and the contribution lands on dG_dq(dofs, dofs).
  const std::vector<int>& dofs = c.dofs;
  const Eigen::Index k = static_cast<Eigen::Index>(dofs.size());
  const Eigen::Index nv = v_full.size();
  for (Eigen::Index a = 0; a < k; ++a) {
    d.JS.col(a) = jacobians[pair.joint_s].col(dofs[a]);
    d.JX.col(a) = jacobians[pair.joint_x].col(dofs[a]);
    d.v(a) = v_full(dofs[a]);
  }
  const double mu2 = mu * mu;

  // How the contact frame moves with q (3 x k).
  if (pair.kind == PairKind::Sphere) {
    const double r = pair.sphere_radius;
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
  } else {
    // d phi = n' W (envelope theorem); the normal and the witness points'
    // slides are linear in (W, omega_S, omega_X) (convexFrameDerivatives).
    convexFrameDerivatives(c.feature_s, c.feature_x, c.n, c.phi, d.maps);
    d.dphi.noalias() = c.n.transpose() * c.Wd;
    const auto wS = d.JS.bottomRows<3>();
    const auto wX = d.JX.bottomRows<3>();
    // Small products: coefficient-wise (lazyProduct), as below.
    d.dn.noalias() = d.maps.dn.leftCols<3>().lazyProduct(c.Wd);
    d.dn.noalias() += d.maps.dn.middleCols<3>(3).lazyProduct(wS);
    d.dn.noalias() += d.maps.dn.rightCols<3>().lazyProduct(wX);
    pointJacobian(d.JS, c.pS, d.dpS);
    d.dpS.noalias() += d.maps.dpS.leftCols<3>().lazyProduct(c.Wd);
    d.dpS.noalias() += d.maps.dpS.middleCols<3>(3).lazyProduct(wS);
    d.dpS.noalias() += d.maps.dpS.rightCols<3>().lazyProduct(wX);
    pointJacobian(d.JX, c.pX, d.dpX);
    d.dpX.noalias() += d.maps.dpX.leftCols<3>().lazyProduct(c.Wd);
    d.dpX.noalias() += d.maps.dpX.middleCols<3>(3).lazyProduct(wS);
    d.dpX.noalias() += d.maps.dpX.rightCols<3>().lazyProduct(wX);
  }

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
  } sides[2] = {{pair.joint_s, &d.JS, &c.pS, &d.dpS, 1., &pair.dofs_s},
                {pair.joint_x, &d.JX, &c.pX, &d.dpX, -1., &pair.dofs_x}};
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
