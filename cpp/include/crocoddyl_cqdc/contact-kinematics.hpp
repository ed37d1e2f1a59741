// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_CONTACT_KINEMATICS_HPP_
#define CROCODDYL_CQDC_CONTACT_KINEMATICS_HPP_

#include <coal/distance.h>

#include <pinocchio/multibody.hpp>
#include <vector>

#include "crocoddyl_cqdc/contact-data.hpp"
#include "crocoddyl_cqdc/convex-contact.hpp"
#include "crocoddyl_cqdc/fwd.hpp"
#include "crocoddyl_cqdc/quasi-dynamic-system.hpp"

namespace cqdc {

typedef pinocchio::Data::Tensor3x Tensor3x;

/**
 * @brief Contact kinematics of a quasi-dynamic system, in Pinocchio's style:
 * free functions over (system, data) that fill the contacts' data.
 *
 * Signed distances come from coal; the contact frame, witness points and
 * the relative-velocity Jacobian W of each pair follow from the placements
 * and WORLD joint Jacobians, and their derivatives in q from the kinematic
 * Hessians and the local geometry: the Hessian of the shape's signed
 * distance field (sphere pairs), the features at the witness points
 * (convex pairs).
 */

/// WORLD Jacobians of the joints carrying a contact, indexed by joint
/// (pinocchio::computeJointJacobians must have run on pd).
void getContactJointJacobians(const QuasiDynamicSystem& system,
                              const pinocchio::Data& pd,
                              std::vector<Matrix6Xd>& jacobians);

/// WORLD kinematic Hessians of the same joints
/// (pinocchio::computeJointKinematicHessians must have run on pd).
void getContactJointKinematicHessians(const QuasiDynamicSystem& system,
                                      const pinocchio::Data& pd,
                                      std::vector<Tensor3x>& hessians);

/// The distance query of one pair, built once: coal::distance sets up a
/// GJK/EPA solver (about 8 heap allocations) at every call.
struct ContactDistance {
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  ContactDistance(const coal::CollisionGeometry* x,
                  const coal::CollisionGeometry* s)
      : x(x), s(s), compute(x, s) {}

  const coal::CollisionGeometry* x;  //!< X, the query's first object
  const coal::CollisionGeometry* s;  //!< S
  coal::ComputeDistance compute;
};
typedef std::vector<ContactDistance, Eigen::aligned_allocator<ContactDistance>>
    ContactDistanceVector;

/// One query per pair of the system (in the action data).
ContactDistanceVector makeContactDistances(const QuasiDynamicSystem& system);

/// Signed distance, frame, witness points and, for the pairs within the
/// system's detection distance (active), the Jacobian W; clears the forces.
/// A sphere pair's query whose geometries the system no longer holds is
/// rebuilt (a convex pair keeps the shapes it was built with). An active
/// convex pair's result is refined at its features (refineConvexContact).
void computeContactKinematics(const QuasiDynamicSystem& system,
                              const pinocchio::Data& pd,
                              const std::vector<Matrix6Xd>& jacobians,
                              ContactDistanceVector& distances,
                              std::vector<ContactData>& contacts);

/// Force on the object and its duals lambda in the basis (normal, t1, t2),
/// from the barrier's force f on the sphere side (after the solve).
void computeContactForces(const QuasiDynamicSystem& system, double mu,
                          std::vector<ContactData>& contacts);

/// Scratch of addContactForceDerivatives for one pair with k dofs, sized
/// once (in the action data) so that calcDiff does not allocate.
struct ContactDerivativeData {
  explicit ContactDerivativeData(const Eigen::Index k)
      : JS(6, k), JX(6, k), dJv(6, k), v(k), dc(3, k), Wc(3, k), dn(3, k),
        dpS(3, k), dpX(3, k), A(3, k), fdp(3, k), df_dq(3, k), dphi(k),
        dphi_h(k), B(k, k), df_dw(Matrix3d::Zero()) {
    maps.dn.setZero();
    maps.dpS.setZero();
    maps.dpX.setZero();
  }

  Matrix6Xd JS, JX;  //!< the bodies' Jacobians on the pair's dofs
  Matrix6Xd dJv;     //!< d(J v)/dq of one body
  VectorXd v;        //!< v on the pair's dofs
  Matrix3Xd dc, Wc, dn, dpS, dpX;  //!< motion of the contact frame in q
  Matrix3Xd A;       //!< d(W v)/dq at fixed v
  Matrix3Xd fdp, df_dq;
  Eigen::RowVectorXd dphi;  //!< d phi / dq
  Eigen::RowVectorXd dphi_h;  //!< d phi / dq / h
  MatrixXd B;        //!< d(W' f)/dq, on the pair's dofs
  // Kept for the force's total derivative, df/dx = df_dq + df_dw W dv/dx:
  // df_dq (above) is its partial in q at fixed v, on the pair's dofs.
  Matrix3d df_dw;    //!< partial of f in the relative velocity w
  ConvexFrameMaps maps;  //!< convex pairs: the frame's motion
};

/**
 * @brief Adds the partial in q of the optimality condition's contact term,
 * -d/dq (W' f(W v, n, phi)) at fixed v, to dG_dq on the pair's dofs.
 *
 * Differentiates W (kinematic Hessians of both bodies and the motion of
 * the witness points), the normal n (through the distance field's Hessian K
 * for a sphere pair, convexFrameDerivatives for a convex pair) and phi
 * (d phi / dq = n' W, at the centre of S for a sphere pair).
 */
void addContactForceDerivatives(const ContactPair& pair, const ContactData& c,
                                const std::vector<Matrix6Xd>& jacobians,
                                const std::vector<Tensor3x>& hessians,
                                const VectorXd& v, double mu, double h,
                                double kappa, ContactDerivativeData& scratch,
                                MatrixXd& dG_dq);

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_CONTACT_KINEMATICS_HPP_
