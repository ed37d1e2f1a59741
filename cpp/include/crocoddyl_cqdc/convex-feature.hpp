// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_CONVEX_FEATURE_HPP_
#define CROCODDYL_CQDC_CONVEX_FEATURE_HPP_

#include <pinocchio/spatial.hpp>

#include "crocoddyl_cqdc/convex-shape.hpp"
#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * @brief The local geometry of one side of a convex pair at its witness
 * point (world frame): the feature of the shape that carries the point.
 *
 * Every supported shape is, near its witness point, a core feature with a
 * sphere of `radius` swept around it:
 *
 * - Point: a vertex (box, mesh), a sphere's centre, a capsule's end point;
 * - Line: an edge (box, mesh), a capsule's or cylinder's axis (its side);
 *   flat along `axis`;
 * - Face: a face (box, mesh, cylinder cap, halfspace, plane) of outward
 *   normal `axis`; flat in the whole tangent plane;
 * - Circle: a cylinder's rim, of centre `point`, `axis` and radius
 *   `circle_radius`.
 *
 * Its support point in an outward unit direction d (the shape's point
 * furthest along d, up to a slide along the flat directions) is
 * support(d) = point + radius d (+ circle_radius u, u the unit projection of
 * d normal to the circle's axis), and the Hessian of its support function
 * (the radii of curvature, R = d support / d d on the plane normal to d) is
 * radius (I - dd') (+ circle_radius / |u~| t t', t = axis x u, for the rim).
 * Flat directions have infinite radius: they are constraints instead (the
 * normal stays orthogonal to them).
 */
struct ConvexFeature {
  enum Kind { Point, Line, Face, Circle };

  Kind kind = Point;
  const char* name = "";  //!< "vertex", "edge", "face", "sphere", "cap", "side", "rim"
  Vector3d point = Vector3d::Zero();  //!< a point of the core feature
  Vector3d axis = Vector3d::Zero();   //!< line direction, face normal, circle axis
  double radius = 0.;                 //!< swept radius around the core
  double circle_radius = 0.;          //!< Circle only

  /// Support point in the outward unit direction d.
  Vector3d support(const Vector3d& d) const;
  /// Radii of curvature at d: the Hessian of the support function (finite
  /// part; zero along d).
  Matrix3d curvatureRadii(const Vector3d& d) const;
};

/**
 * @brief The feature of `shape` (placed at oM) that holds the witness point
 * `witness` when the outward normal there is `outward` (world frame).
 *
 * Boxes, capsules and cylinders are classified by the witness point's
 * position (which faces' planes it lies on, within `tolerance` times the
 * shape's size); meshes by the vertices that support `outward` (within the
 * same relative tolerance). The feature's point is the witness point
 * projected on it, so that a degenerate contact (face against face) keeps
 * coal's choice of witness point.
 */
ConvexFeature identifyFeature(const ConvexShape& shape, const pinocchio::SE3& oM,
                              const Vector3d& witness, const Vector3d& outward,
                              double tolerance);

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_CONVEX_FEATURE_HPP_
