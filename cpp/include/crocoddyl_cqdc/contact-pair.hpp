// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_CONTACT_PAIR_HPP_
#define CROCODDYL_CQDC_CONTACT_PAIR_HPP_

#include <pinocchio/geometry.hpp>
#include <vector>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/// Shapes that can face a sphere in a contact pair (their signed distance
/// field has a closed-form Hessian, needed for exact derivatives).
enum class ShapeType { Sphere, Box, Capsule, Halfspace, Plane };

/**
 * @brief A pair of collision geometries that may touch: the object and a hand
 * or environment geometry.
 *
 * One side of every pair is a sphere S (centre c, radius r); the other is a
 * convex shape X with signed distance field d_X. Then phi = d_X(c) - r, the
 * normal is grad d_X(c) and the contact frame moves with the Hessian of d_X,
 * which gives closed-form derivatives of phi, normal and witness points.
 */
struct ContactPair {
  std::string name;              //!< "object_geometry/other_geometry"
  std::size_t object_geometry;   //!< index of the object geometry
  std::size_t other_geometry;    //!< index of the hand or environment geometry
  bool sphere_is_object;         //!< whether S is the object side
  std::size_t sphere_geometry;   //!< index of S
  std::size_t shape_geometry;    //!< index of X
  pinocchio::JointIndex sphere_joint;  //!< parent joint of S
  pinocchio::JointIndex shape_joint;   //!< parent joint of X
  double sphere_radius;          //!< radius of S
  ShapeType shape_type;          //!< type of X
  Vector3d shape_size;  //!< X: radius (sphere), half sides (box),
                        //!< (radius, half length, 0) (capsule)
  std::vector<int> dofs;  //!< tangent coordinates that move S or X (sorted)
  /// Positions in dofs of the coordinates that move S, and X: outside them
  /// a body's Jacobian column and kinematic Hessian are zero.
  std::vector<int> sphere_dofs, shape_dofs;
};

/// Builds a pair from geometry names, or throws naming what is unsupported.
ContactPair makeContactPair(const pinocchio::GeometryModel& geometry,
                            const std::string& object_geometry,
                            const std::string& other_geometry);

/**
 * @brief Hessian of the signed distance field of X at a point.
 * @param pair    the pair (shape type and size of X)
 * @param c_local the sphere centre in the frame of X
 * @param n_local the unit gradient of d_X at c_local
 */
Matrix3d signedDistanceHessian(const ContactPair& pair,
                               const Vector3d& c_local,
                               const Vector3d& n_local);

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_CONTACT_PAIR_HPP_
