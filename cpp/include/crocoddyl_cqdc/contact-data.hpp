// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_CONTACT_DATA_HPP_
#define CROCODDYL_CQDC_CONTACT_DATA_HPP_

#include <string>
#include <vector>

#include "crocoddyl_cqdc/convex-feature.hpp"
#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * @brief What one contact pair is at one step: geometry, Jacobian, force
 * (one per pair in the action data; Python name ContactData, alias
 * ContactPoint).
 *
 * Internally the pair is side S against side X (a sphere against a shape,
 * or two convex shapes; see ContactPair): n points from X to S and W maps v
 * to the velocity of S's point pS relative to X's point pX. The public
 * fields are from the object's side: `normal` points from the other body
 * into the object and `force` is the force on the object.
 */
struct ContactData {
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

  ContactData(const std::string& name, const std::size_t nv,
              const std::vector<int>& dofs)
      : name(name),
        active(false),
        frictional(true),
        phi(0.),
        refined(false),
        W(3, nv),
        dofs(dofs),
        Wd(3, dofs.size()),
        gap(0.),
        s(0.),
        alpha(0.),
        offset(0.) {
    normal.setZero();
    point_object.setZero();
    point_other.setZero();
    t1.setZero();
    t2.setZero();
    lambda.setZero();
    force.setZero();
    n.setZero();
    c.setZero();
    pS.setZero();
    pX.setZero();
    K.setZero();
    W.setZero();
    Wd.setZero();
    w.setZero();
    f.setZero();
  }

  // Results, from the object's side.
  std::string name;      //!< name of the contact pair
  bool active;           //!< within the detection distance
  bool frictional;       //!< its cone has friction (QuasiDynamicSystem::hasFriction)
  double phi;            //!< signed distance (negative: penetration)
  Vector3d normal;       //!< unit normal, from the other body to the object
  Vector3d point_object;  //!< witness point on the object (world)
  Vector3d point_other;   //!< witness point on the other body (world)
  Vector3d t1;      //!< first tangent (world), orthonormal to normal
  Vector3d t2;      //!< second tangent, normal x t1
  Vector3d lambda;  //!< dual: [normal; t1; t2] (paper eq. 4):
                    //!< force = lambda0 normal + mu (lambda1 t1 + lambda2 t2)
  Vector3d force;   //!< contact force on the object (world)

  // Kinematics of the pair (side S against side X).
  Vector3d n;    //!< normal from X to S
  Vector3d c;    //!< centre of S (sphere pairs; pS for convex pairs)
  Vector3d pS;   //!< witness point on S
  Vector3d pX;   //!< witness point on X
  Matrix3d K;    //!< Hessian of the distance field of X at c (world;
                 //!< sphere pairs)
  // Convex pairs, when active: the features at the witness points, and
  // whether the closed-form solution at them was accepted (else coal's
  // values are kept: the features were ambiguous, near a change of feature).
  ConvexFeature feature_s, feature_x;
  bool refined;
  Matrix3Xd W;   //!< relative velocity Jacobian of pS w.r.t. pX
  std::vector<int> dofs;  //!< the columns of W that can be nonzero
  Matrix3Xd Wd;  //!< W restricted to dofs (the solver works on it)

  // Barrier terms at the solution (set by BarrierSolver::solve, evaluate).
  double gap;    //!< phi as the barrier sees it: phi, plus the solve's
                 //!< relaxation on a touching or penetrating contact
  double s;      //!< J_n v + gap/h
  double alpha;  //!< s^2 - mu^2 |J_t v|^2
  Vector3d w;    //!< W v
  Vector3d f;    //!< force on S (world)
  double offset;  //!< added to phi in the barrier's gap: the Coulomb
                  //!< correction's mu h |v_t| (ActionModelCQDC), else 0
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_CONTACT_DATA_HPP_
