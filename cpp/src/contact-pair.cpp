// BSD 3-Clause License.
#include "crocoddyl_cqdc/contact-pair.hpp"

#include <coal/shape/geometric_shapes.h>

namespace cqdc {

namespace {

std::size_t findGeometry(const pinocchio::GeometryModel& geometry,
                         const std::string& name) {
  if (!geometry.existGeometryName(name)) {
    std::ostringstream names;
    for (const auto& g : geometry.geometryObjects) names << " " << g.name;
    CQDC_THROW("Invalid argument: unknown geometry '" << name
                                                      << "'; known geometries:"
                                                      << names.str());
  }
  return geometry.getGeometryId(name);
}

// Describes X, or returns false if the shape has no supported distance field.
bool describeShape(const coal::CollisionGeometry* g, ShapeType& type,
                   Vector3d& size) {
  if (const auto* s = dynamic_cast<const coal::Sphere*>(g)) {
    type = ShapeType::Sphere;
    size << s->radius, 0., 0.;
  } else if (const auto* b = dynamic_cast<const coal::Box*>(g)) {
    type = ShapeType::Box;
    size = b->halfSide;
  } else if (const auto* c = dynamic_cast<const coal::Capsule*>(g)) {
    type = ShapeType::Capsule;
    size << c->radius, c->halfLength, 0.;
  } else if (dynamic_cast<const coal::Halfspace*>(g) != nullptr) {
    type = ShapeType::Halfspace;
    size.setZero();
  } else if (dynamic_cast<const coal::Plane*>(g) != nullptr) {
    type = ShapeType::Plane;
    size.setZero();
  } else {
    return false;
  }
  return true;
}

}  // namespace

ContactPair makeContactPair(const pinocchio::GeometryModel& geometry,
                            const std::string& object_geometry,
                            const std::string& other_geometry) {
  ContactPair pair;
  pair.name = object_geometry + "/" + other_geometry;
  pair.object_geometry = findGeometry(geometry, object_geometry);
  pair.other_geometry = findGeometry(geometry, other_geometry);
  const auto& go = geometry.geometryObjects[pair.object_geometry];
  const auto& gb = geometry.geometryObjects[pair.other_geometry];
  const auto* so = dynamic_cast<const coal::Sphere*>(go.geometry.get());
  const auto* sb = dynamic_cast<const coal::Sphere*>(gb.geometry.get());
  pair.sphere_radius = 0.;
  pair.shape_type = ShapeType::Sphere;
  pair.shape_size.setZero();
  // A sphere facing a shape with a closed-form distance field makes a
  // sphere pair. Prefer the hand/environment side as S: fingertips are
  // spheres, and the object may then be any such shape.
  bool sphere = false;
  if (sb != nullptr || so != nullptr) {
    pair.s_is_object = (sb == nullptr);
    const auto& gx = pair.s_is_object ? gb : go;
    sphere = describeShape(gx.geometry.get(), pair.shape_type, pair.shape_size);
  }
  if (sphere) {
    pair.kind = PairKind::Sphere;
    pair.geometry_s =
        pair.s_is_object ? pair.object_geometry : pair.other_geometry;
    pair.geometry_x =
        pair.s_is_object ? pair.other_geometry : pair.object_geometry;
    pair.sphere_radius = static_cast<const coal::Sphere*>(
                             geometry.geometryObjects[pair.geometry_s]
                                 .geometry.get())
                             ->radius;
  } else {
    // Any two convex shapes: S is the hand or environment side.
    pair.kind = PairKind::Convex;
    pair.s_is_object = false;
    pair.geometry_s = pair.other_geometry;
    pair.geometry_x = pair.object_geometry;
    for (const auto* g : {&gb, &go}) {
      ConvexShape& shape = g == &gb ? pair.shape_s : pair.shape_x;
      if (!describeConvexShape(g->geometry, shape)) {
        CQDC_THROW("Invalid argument: unsupported geometry '"
                   << g->name << "' in contact pair '" << pair.name
                   << "': supported shapes are sphere, box, capsule, "
                      "cylinder, convex mesh (coal.Convex, e.g. a mesh's "
                      "convex hull), halfspace and plane");
      }
    }
    const auto unbounded = [](const ConvexShape& shape) {
      return shape.type == ShapeType::Halfspace || shape.type == ShapeType::Plane;
    };
    if (unbounded(pair.shape_s) && unbounded(pair.shape_x)) {
      CQDC_THROW("Invalid argument: unsupported contact pair '"
                 << pair.name << "': a "
                 << toString(pair.shape_x.type) << " against a "
                 << toString(pair.shape_s.type)
                 << " (at most one side may be a halfspace or a plane)");
    }
  }
  pair.joint_s = geometry.geometryObjects[pair.geometry_s].parentJoint;
  pair.joint_x = geometry.geometryObjects[pair.geometry_x].parentJoint;
  if (pair.joint_s == pair.joint_x) {
    CQDC_THROW("Invalid argument: contact pair '"
               << pair.name << "' joins two geometries of the same body");
  }
  return pair;
}

Matrix3d signedDistanceHessian(const ContactPair& pair,
                               const Vector3d& c_local,
                               const Vector3d& n_local) {
  const Matrix3d I = Matrix3d::Identity();
  const Matrix3d P = I - n_local * n_local.transpose();
  switch (pair.shape_type) {
    case ShapeType::Sphere:
      // Distance to a point: curvature 1/rho across the normal.
      return P / std::max(c_local.norm(), 1e-12);
    case ShapeType::Capsule: {
      const double hl = pair.shape_size(1);
      const double z = std::min(std::max(c_local(2), -hl), hl);
      const Vector3d core(0., 0., z);
      const double rho = std::max((c_local - core).norm(), 1e-12);
      if (std::abs(c_local(2)) < hl) {
        // Distance to the axis line: no curvature along the axis.
        return (P - Vector3d::UnitZ() * Vector3d::UnitZ().transpose()) / rho;
      }
      return P / rho;
    }
    case ShapeType::Box: {
      const Vector3d& e = pair.shape_size;
      Vector3d excess;
      int outside = 0;
      for (int j = 0; j < 3; ++j) {
        excess(j) = std::max(std::abs(c_local(j)) - e(j), 0.);
        if (excess(j) > 0.) ++outside;
      }
      // Inside or facing a face, the distance field is affine.
      if (outside <= 1) return Matrix3d::Zero();
      const double rho = std::max(excess.norm(), 1e-12);
      if (outside == 2) {
        Vector3d axis = Vector3d::Zero();
        for (int j = 0; j < 3; ++j)
          if (excess(j) == 0.) axis(j) = 1.;
        return (P - axis * axis.transpose()) / rho;  // edge: a line
      }
      return P / rho;  // vertex: a point
    }
    case ShapeType::Halfspace:
    case ShapeType::Plane:
      return Matrix3d::Zero();
    case ShapeType::Cylinder:
    case ShapeType::Convex:
      break;  // convex pairs only
  }
  return Matrix3d::Zero();
}

}  // namespace cqdc
