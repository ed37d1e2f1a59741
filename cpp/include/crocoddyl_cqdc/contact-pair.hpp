// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_CONTACT_PAIR_HPP_
#define CROCODDYL_CQDC_CONTACT_PAIR_HPP_

#include <pinocchio/geometry.hpp>
#include <vector>

#include "crocoddyl_cqdc/convex-shape.hpp"
#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/// How a pair's distance and derivatives are computed.
enum class PairKind {
  /// Sphere S against a shape X with a closed-form distance field: exact.
  Sphere,
  /// Any two convex shapes: coal's distance, refined at the witness points'
  /// features (convex-contact.hpp).
  Convex
};

/**
 * @brief A pair of collision geometries that may touch: the object and a hand
 * or environment geometry.
 *
 * Internally a pair is a side S against a side X, the normal n pointing from
 * X to S. Sphere pairs (PairKind::Sphere): S is a sphere (centre c, radius
 * r) and X a sphere, box, capsule, halfspace or plane with signed distance
 * field d_X; then phi = d_X(c) - r, the normal is grad d_X(c) and the
 * contact frame moves with the Hessian of d_X. Convex pairs
 * (PairKind::Convex): any two convex shapes (also a sphere against a
 * cylinder or a mesh), S the hand or environment side and X the object;
 * the frame moves with the local geometry of the features at the witness
 * points.
 */
struct ContactPair {
  std::string name;              //!< "object_geometry/other_geometry"
  PairKind kind;
  std::size_t object_geometry;   //!< index of the object geometry
  std::size_t other_geometry;    //!< index of the hand or environment geometry
  bool s_is_object;              //!< whether S is the object side
  std::size_t geometry_s;        //!< index of S
  std::size_t geometry_x;        //!< index of X
  pinocchio::JointIndex joint_s;  //!< parent joint of S
  pinocchio::JointIndex joint_x;  //!< parent joint of X
  // Sphere pairs.
  double sphere_radius;          //!< radius of S
  ShapeType shape_type;          //!< type of X
  Vector3d shape_size;  //!< X: radius (sphere), half sides (box),
                        //!< (radius, half length, 0) (capsule)
  // Convex pairs.
  ConvexShape shape_s, shape_x;  //!< the two shapes, as when the pair was built
  std::vector<int> dofs;  //!< tangent coordinates that move S or X (sorted)
  /// Positions in dofs of the coordinates that move S, and X: outside them
  /// a body's Jacobian column and kinematic Hessian are zero.
  std::vector<int> dofs_s, dofs_x;
};

/// Whether the pair's other side is fixed environment geometry (the table):
/// no joint moves it, so its force is a reaction, not the hand's.
inline bool isEnvironmentPair(const ContactPair& pair) {
  return (pair.s_is_object ? pair.joint_x : pair.joint_s) == 0;
}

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
