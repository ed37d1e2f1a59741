// BSD 3-Clause License.
#include "crocoddyl_cqdc/convex-feature.hpp"

#include <coal/shape/geometric_shapes.h>

#include <algorithm>
#include <cmath>

namespace cqdc {

namespace {

// The projection of d normal to the unit axis a, and its norm.
inline Vector3d normalPart(const Vector3d& d, const Vector3d& a, double& norm) {
  const Vector3d u = d - a.dot(d) * a;
  norm = u.norm();
  return u;
}

ConvexFeature feature(const ConvexFeature::Kind kind, const char* name,
                      const Vector3d& p, const Vector3d& axis,
                      const double radius) {
  ConvexFeature f;
  f.kind = kind;
  f.name = name;
  f.point = p;
  f.axis = axis;
  f.radius = radius;
  return f;
}

ConvexFeature point(const char* name, const Vector3d& p, const double radius) {
  return feature(ConvexFeature::Point, name, p, Vector3d::Zero(), radius);
}

ConvexFeature line(const char* name, const Vector3d& p, const Vector3d& axis,
                   const double radius) {
  return feature(ConvexFeature::Line, name, p, axis, radius);
}

ConvexFeature face(const char* name, const Vector3d& p, const Vector3d& normal,
                   const double radius) {
  return feature(ConvexFeature::Face, name, p, normal, radius);
}

// Box of half sides e: the faces whose planes hold the core point c.
ConvexFeature boxFeature(const Vector3d& e, const Vector3d& c, const Vector3d& d,
                         const double radius, const double tol) {
  int on[3], count = 0, free_axis = -1;
  Vector3d sign;
  for (int j = 0; j < 3; ++j) {
    sign(j) = c(j) > 0. ? 1. : (c(j) < 0. ? -1. : (d(j) >= 0. ? 1. : -1.));
    on[j] = std::abs(c(j)) >= e(j) - tol;
    count += on[j];
    if (!on[j]) free_axis = j;
  }
  if (count == 0) {  // inside (not a surface point): the face most along d
    int j = 0;
    d.cwiseAbs().maxCoeff(&j);
    on[j] = 1;
    count = 1;
  }
  Vector3d p = c;
  for (int j = 0; j < 3; ++j)
    if (on[j]) p(j) = sign(j) * e(j);
  if (count == 3) return point("vertex", p, radius);
  if (count == 2) return line("edge", p, Vector3d::Unit(free_axis), radius);
  int j = 0;
  while (!on[j]) ++j;
  return face("face", p, sign(j) * Vector3d::Unit(j), radius);
}

// Convex mesh: the vertices supporting d give the feature.
ConvexFeature meshFeature(const coal::ConvexBase& mesh, const Vector3d& c,
                          const Vector3d& d, const double radius,
                          const double tol) {
  const std::vector<coal::Vec3s>& v = *mesh.points;
  const unsigned int n = mesh.num_points;
  double h = -std::numeric_limits<double>::infinity();
  for (unsigned int i = 0; i < n; ++i) h = std::max(h, v[i].dot(d));
  // The support set: its first vertex, the one furthest from it, and the
  // one furthest from their line (collinear if that distance is ~0).
  unsigned int first = n, far = n, third = n;
  double far_distance = 0., third_distance = 0.;
  for (unsigned int i = 0; i < n; ++i) {
    if (v[i].dot(d) < h - tol) continue;
    if (first == n) {
      first = i;
      continue;
    }
    const double distance = (v[i] - v[first]).norm();
    if (distance > far_distance) {
      far_distance = distance;
      far = i;
    }
  }
  if (far == n || far_distance <= tol) return point("vertex", v[first], radius);
  const Vector3d axis = (v[far] - v[first]) / far_distance;
  for (unsigned int i = 0; i < n; ++i) {
    if (v[i].dot(d) < h - tol) continue;
    const double distance = axis.cross(v[i] - v[first]).norm();
    if (distance > third_distance) {
      third_distance = distance;
      third = i;
    }
  }
  if (third == n || third_distance <= tol) {
    const Vector3d p = v[first] + axis.dot(c - v[first]) * axis;
    return line("edge", p, axis, radius);
  }
  Vector3d normal = axis.cross(v[third] - v[first]).normalized();
  if (normal.dot(d) < 0.) normal = -normal;
  const Vector3d p = c - normal.dot(c - v[first]) * normal;
  return face("face", p, normal, radius);
}

}  // namespace

Vector3d ConvexFeature::support(const Vector3d& d) const {
  Vector3d s = point + radius * d;
  if (kind == Circle) {
    double norm;
    const Vector3d u = normalPart(d, axis, norm);
    if (norm > 0.) s += (circle_radius / norm) * u;
  }
  return s;
}

Matrix3d ConvexFeature::curvatureRadii(const Vector3d& d) const {
  Matrix3d R = radius * (Matrix3d::Identity() - d * d.transpose());
  if (kind == Circle) {
    double norm;
    const Vector3d u = normalPart(d, axis, norm);
    if (norm > 0.) {
      const Vector3d t = axis.cross(u / norm);
      R += (circle_radius / norm) * t * t.transpose();
    }
  }
  return R;
}

ConvexFeature identifyFeature(const ConvexShape& shape, const pinocchio::SE3& oM,
                              const Vector3d& witness, const Vector3d& outward,
                              const double tolerance) {
  const Matrix3d& R = oM.rotation();
  const Vector3d d = R.transpose() * outward;
  const Vector3d p = R.transpose() * (witness - oM.translation());
  const double tol = tolerance * shape.scale;
  ConvexFeature f;
  switch (shape.type) {
    case ShapeType::Sphere:
      f = point("sphere", Vector3d::Zero(), shape.size(0) + shape.radius);
      break;
    case ShapeType::Box:
      f = boxFeature(shape.size, p - shape.radius * d, d, shape.radius, tol);
      break;
    case ShapeType::Capsule: {
      const double radius = shape.size(0) + shape.radius, hl = shape.size(1);
      const double z = (p - radius * d)(2);
      if (std::abs(z) < hl - tol) {
        f = line("side", Vector3d(0., 0., z), Vector3d::UnitZ(), radius);
      } else {
        f = point("cap", Vector3d(0., 0., z > 0. ? hl : -hl), radius);
      }
      break;
    }
    case ShapeType::Cylinder: {
      const double r = shape.size(0), hl = shape.size(1);
      const Vector3d c = p - shape.radius * d;
      const double rho = c.head<2>().norm();
      bool on_cap = std::abs(c(2)) >= hl - tol, on_side = rho >= r - tol;
      if (!on_cap && !on_side) {  // inside: the nearer of cap and side
        on_cap = hl - std::abs(c(2)) < r - rho;
        on_side = !on_cap;
      }
      const double z = c(2) > 0. ? hl : -hl;
      if (on_cap && on_side) {
        f = feature(ConvexFeature::Circle, "rim", Vector3d(0., 0., z),
                    Vector3d::UnitZ(), shape.radius);
        f.circle_radius = r;
      } else if (on_cap) {
        f = face("cap", Vector3d(c(0), c(1), z), z * Vector3d::UnitZ() / hl,
                 shape.radius);
      } else {
        f = line("side", Vector3d(0., 0., c(2)), Vector3d::UnitZ(),
                 r + shape.radius);
      }
      break;
    }
    case ShapeType::Convex:
      f = meshFeature(*shape.mesh, p - shape.radius * d, d, shape.radius, tol);
      break;
    case ShapeType::Halfspace:
    case ShapeType::Plane: {
      // n'x <= d (halfspace); a plane is faced from the side of `outward`.
      Vector3d normal = shape.size;
      if (shape.type == ShapeType::Plane && normal.dot(d) < 0.) normal = -normal;
      const Vector3d c = p - shape.radius * d;
      const double offset = shape.size.dot(normal) * shape.offset;
      f = face("face", c - (normal.dot(c) - offset) * normal, normal, shape.radius);
      break;
    }
  }
  f.point = oM.act(f.point);
  f.axis = R * f.axis;
  return f;
}

}  // namespace cqdc
