// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_CONTACT_KINEMATICS_HPP_
#define CROCODDYL_CQDC_CONTACT_KINEMATICS_HPP_

#include <pinocchio/multibody.hpp>
#include <vector>

#include "crocoddyl_cqdc/contact-data.hpp"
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
 * Hessians and the Hessian of the shape's signed distance field.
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

/// Signed distance, frame, witness points and, for the pairs within the
/// system's detection distance (active), the Jacobian W; clears the forces.
void computeContactKinematics(const QuasiDynamicSystem& system,
                              const pinocchio::Data& pd,
                              const std::vector<Matrix6Xd>& jacobians,
                              std::vector<ContactData>& contacts);

/// Force on the object and its duals lambda in the basis (normal, t1, t2),
/// from the barrier's force f on the sphere side (after the solve).
void computeContactForces(const QuasiDynamicSystem& system, double mu,
                          std::vector<ContactData>& contacts);

/**
 * @brief Adds the partial in q of the optimality condition's contact term,
 * -d/dq (W' f(W v, n, phi)) at fixed v, to dG_dq on the pair's dofs.
 *
 * Differentiates W (kinematic Hessians of both bodies and the motion of
 * the witness points), the normal n (through the distance field's Hessian K)
 * and phi (d phi / dq = n' W at the centre of S).
 */
void addContactForceDerivatives(const ContactPair& pair, const ContactData& c,
                                const std::vector<Matrix6Xd>& jacobians,
                                const std::vector<Tensor3x>& hessians,
                                const VectorXd& v, double mu, double h,
                                double kappa, MatrixXd& dG_dq);

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_CONTACT_KINEMATICS_HPP_
