// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_CONVEX_SHAPE_HPP_
#define CROCODDYL_CQDC_CONVEX_SHAPE_HPP_

#include <coal/collision_object.h>
#include <coal/shape/geometric_shapes.h>

#include <memory>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/// Collision shapes of contact pairs. A sphere pair (sphere S against X)
/// supports Sphere, Box, Capsule, Halfspace and Plane as X; a convex pair
/// (two shapes, neither needed to be a sphere) supports all of them.
enum class ShapeType {
  Sphere,
  Box,
  Capsule,
  Halfspace,
  Plane,
  Cylinder,
  Convex  //!< a convex mesh (coal::ConvexBase, e.g. coal.Convex)
};

/// Name of a shape type, as written in error messages.
const char* toString(ShapeType type);

/**
 * @brief One side of a convex contact pair, as read when the pair is built.
 *
 * `size`: radius (sphere), half sides (box), (radius, half length, 0)
 * (capsule, cylinder), the normal (halfspace, plane; `offset` then holds d
 * of n'x = d). `radius` is coal's swept-sphere radius of the shape. The
 * geometry is held so that the pair's distance query and its features use
 * the same shape even if the geometry model is edited afterwards.
 */
struct ConvexShape {
  ShapeType type = ShapeType::Sphere;
  Vector3d size = Vector3d::Zero();
  double offset = 0.;
  double radius = 0.;
  /// The shape's extent (largest half size): the scale of its tolerances.
  double scale = 0.;
  std::shared_ptr<coal::CollisionGeometry> geometry;
  /// The mesh when type is Convex (points in the shape's frame).
  const coal::ConvexBase* mesh = nullptr;

  /// Whether the shape's surface is curved other than by a swept sphere
  /// (coal's distances to it are iterative, not exact).
  bool curved() const { return type == ShapeType::Cylinder; }
};

/// Describes a geometry as a side of a convex pair, or returns false if its
/// shape is not supported (non-convex meshes, octrees, height fields...).
bool describeConvexShape(const std::shared_ptr<coal::CollisionGeometry>& geometry,
                         ConvexShape& shape);

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_CONVEX_SHAPE_HPP_
