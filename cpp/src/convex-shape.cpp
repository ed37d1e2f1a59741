// BSD 3-Clause License.
#include "crocoddyl_cqdc/convex-shape.hpp"

#include <coal/shape/geometric_shapes.h>

#include <algorithm>

namespace cqdc {

const char* toString(const ShapeType type) {
  switch (type) {
    case ShapeType::Sphere:
      return "sphere";
    case ShapeType::Box:
      return "box";
    case ShapeType::Capsule:
      return "capsule";
    case ShapeType::Halfspace:
      return "halfspace";
    case ShapeType::Plane:
      return "plane";
    case ShapeType::Cylinder:
      return "cylinder";
    case ShapeType::Convex:
      return "convex mesh";
  }
  return "unknown";
}

bool describeConvexShape(const std::shared_ptr<coal::CollisionGeometry>& geometry,
                         ConvexShape& shape) {
  const coal::CollisionGeometry* g = geometry.get();
  shape = ConvexShape();
  shape.geometry = geometry;
  if (const auto* s = dynamic_cast<const coal::Sphere*>(g)) {
    shape.type = ShapeType::Sphere;
    shape.size << s->radius, 0., 0.;
    shape.scale = s->radius;
  } else if (const auto* b = dynamic_cast<const coal::Box*>(g)) {
    shape.type = ShapeType::Box;
    shape.size = b->halfSide;
    shape.scale = b->halfSide.maxCoeff();
  } else if (const auto* c = dynamic_cast<const coal::Capsule*>(g)) {
    shape.type = ShapeType::Capsule;
    shape.size << c->radius, c->halfLength, 0.;
    shape.scale = std::max(c->radius, c->halfLength);
  } else if (const auto* c = dynamic_cast<const coal::Cylinder*>(g)) {
    shape.type = ShapeType::Cylinder;
    shape.size << c->radius, c->halfLength, 0.;
    shape.scale = std::max(c->radius, c->halfLength);
  } else if (const auto* m = dynamic_cast<const coal::ConvexBase*>(g)) {
    if (m->num_points == 0 || !m->points) return false;
    shape.type = ShapeType::Convex;
    shape.mesh = m;
    const std::vector<coal::Vec3s>& points = *m->points;
    for (unsigned int i = 0; i < m->num_points; ++i)
      shape.scale = std::max(shape.scale, (points[i] - m->center).norm());
  } else if (const auto* h = dynamic_cast<const coal::Halfspace*>(g)) {
    shape.type = ShapeType::Halfspace;
    shape.size = h->n;
    shape.offset = h->d;
    shape.scale = 1.;
  } else if (const auto* p = dynamic_cast<const coal::Plane*>(g)) {
    shape.type = ShapeType::Plane;
    shape.size = p->n;
    shape.offset = p->d;
    shape.scale = 1.;
  } else {
    return false;
  }
  const auto* base = dynamic_cast<const coal::ShapeBase*>(g);
  shape.radius = base != nullptr ? base->getSweptSphereRadius() : 0.;
  shape.scale += shape.radius;
  return true;
}

}  // namespace cqdc
