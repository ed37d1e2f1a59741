// BSD 3-Clause License.
#include "crocoddyl_cqdc/convex-contact.hpp"

#include <pinocchio/spatial.hpp>

#include <cmath>

namespace cqdc {

namespace {

typedef Eigen::Matrix<double, 3, 2> Matrix32d;
typedef Eigen::Matrix<double, 2, 9> Matrix29d;
typedef Eigen::Matrix<double, 3, 9> Matrix39d;

// Orthonormal basis of the plane normal to the unit vector n.
inline Matrix32d tangentBasis(const Vector3d& n) {
  const Vector3d e = std::abs(n(0)) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
  Matrix32d T;
  T.col(0) = n.cross(e).normalized();
  T.col(1) = n.cross(T.col(0));
  return T;
}

// Sines below this make two edges parallel.
constexpr double kParallel = 1e-9;

}  // namespace

ConvexConstraints convexConstraints(const ConvexFeature& s, const ConvexFeature& x,
                                    const Vector3d& n) {
  ConvexConstraints c;
  const auto face = [&](const int side) {
    const Matrix32d T = tangentBasis(n);
    c.count = 2;
    c.direction[0] = T.col(0);
    c.direction[1] = T.col(1);
    c.side[0] = c.side[1] = side;
  };
  if (x.kind == ConvexFeature::Face) {
    face(1);
  } else if (s.kind == ConvexFeature::Face) {
    face(0);
  } else {
    if (s.kind == ConvexFeature::Line) {
      c.direction[c.count] = s.axis;
      c.side[c.count++] = 0;
    }
    if (x.kind == ConvexFeature::Line &&
        (c.count == 0 || s.axis.cross(x.axis).norm() > kParallel)) {
      c.direction[c.count] = x.axis;
      c.side[c.count++] = 1;
    }
  }
  return c;
}

bool refineConvexContact(const ConvexFeature& s, const ConvexFeature& x, Vector3d& n,
                         double& phi, Vector3d& pS, Vector3d& pX) {
  const ConvexConstraints c = convexConstraints(s, x, n);
  // The normal the constraints fix, or n made orthogonal to the one kept.
  if (c.count == 2 && c.side[0] == c.side[1]) {
    n = c.side[0] == 1 ? x.axis : Vector3d(-s.axis);
  } else if (c.count == 2) {
    const Vector3d cross = s.axis.cross(x.axis).normalized();
    n = cross.dot(n) >= 0. ? cross : Vector3d(-cross);
  } else if (c.count == 1) {
    n -= c.direction[0].dot(n) * c.direction[0];
    if (!(n.norm() > 0.5)) return false;
    n.normalize();
  }
  Vector3d a, b, delta;
  bool converged = c.count == 2;
  for (int iteration = 0; iteration < 20 && !converged; ++iteration) {
    // Newton on the sphere of normals for max -(h_S(-n) + h_X(n)): the
    // gradient is P (pS - pX), the Hessian -(R_S + R_X + phi P).
    a = s.support(-n);
    b = x.support(n);
    delta = a - b;
    const double value = n.dot(delta);
    const Matrix32d T = tangentBasis(n);
    const Eigen::Matrix2d M =
        T.transpose() * (s.curvatureRadii(-n) + x.curvatureRadii(n)) * T +
        value * Eigen::Matrix2d::Identity();
    const Eigen::Vector2d g = T.transpose() * delta;
    Eigen::Vector2d y;
    if (c.count == 0) {
      if (!(M(0, 0) > 0. && M.determinant() > 0.)) return false;
      y = M.inverse() * g;
    } else {
      const Eigen::Vector2d e = (T.transpose() * c.direction[0]).normalized();
      const Eigen::Vector2d f(-e(1), e(0));
      const double mff = f.dot(M * f);
      if (!(mff > 0.)) return false;
      y = (f.dot(g) / mff) * f;
    }
    n = (n + T * y).normalized();
    converged = y.norm() <= 1e-12;
  }
  if (!converged) return false;
  a = s.support(-n);
  b = x.support(n);
  delta = a - b;
  phi = n.dot(delta);
  pS = a;
  pX = b;
  // The witness points slide along the flat directions until pS - pX is
  // along n (the tangential part of delta is along them at the optimum).
  if (c.count == 1) {
    const Vector3d& e = c.direction[0];
    if (c.side[0] == 0) {
      pS -= e.dot(delta) * e;
    } else {
      pX += e.dot(delta) * e;
    }
  } else if (c.count == 2 && c.side[0] == c.side[1]) {
    if (c.side[0] == 1) {
      pX = pS - phi * n;
    } else {
      pS = pX + phi * n;
    }
  } else if (c.count == 2) {
    // delta + eS aS - eX aX = phi n: two equations on the tangent plane.
    const Matrix32d T = tangentBasis(n);
    Eigen::Matrix2d E;
    E.col(0) = T.transpose() * c.direction[0];
    E.col(1) = -(T.transpose() * c.direction[1]);
    const Eigen::Vector2d alpha = E.inverse() * (-(T.transpose() * delta));
    pS += alpha(0) * c.direction[0];
    pX += alpha(1) * c.direction[1];
  }
  return std::isfinite(phi) && pS.allFinite() && pX.allFinite();
}

void convexFrameDerivatives(const ConvexFeature& s, const ConvexFeature& x,
                            const Vector3d& n, const double phi,
                            ConvexFrameMaps& maps) {
  const ConvexConstraints c = convexConstraints(s, x, n);
  const Matrix32d T = tangentBasis(n);
  const Matrix3d RS = s.curvatureRadii(-n), RX = x.curvatureRadii(n);
  const Matrix3d cross_n = -pinocchio::skew(n);  // omega -> omega x n
  // Right-hand side G xi = T'(w + R_S (omega_S x n) + R_X (omega_X x n)).
  Matrix39d rhs;
  rhs.leftCols<3>().setIdentity();
  rhs.middleCols<3>(3) = RS * cross_n;
  rhs.rightCols<3>() = RX * cross_n;
  const Matrix29d G = T.transpose() * rhs;
  const Eigen::Matrix2d M =
      T.transpose() * (RS + RX) * T + phi * Eigen::Matrix2d::Identity();
  // The constraints e' dn = e' (omega_B x n), as rows on xi.
  Matrix29d C = Matrix29d::Zero();
  Eigen::Matrix2d E = Eigen::Matrix2d::Zero();  // the directions, tangent plane
  for (int i = 0; i < c.count; ++i) {
    E.col(i) = T.transpose() * c.direction[i];
    C.row(i).segment<3>(3 + 3 * c.side[i]) =
        c.direction[i].transpose() * cross_n;
  }
  Matrix29d Y;  // T' dn
  if (c.count == 0) {
    Y = M.inverse() * G;
  } else if (c.count == 1) {
    const Eigen::Vector2d e = E.col(0).normalized();
    const Eigen::Vector2d f(-e(1), e(0));
    const Eigen::Matrix<double, 1, 9> along = C.row(0) / E.col(0).norm();
    Y = e * along +
        f * ((f.transpose() * G - f.dot(M * e) * along) / f.dot(M * f));
  } else {
    Y = E.transpose().inverse() * C;
  }
  // The slides: M Y - G = T'(slide of pS - slide of pX), along the kept
  // flat directions (zero without them).
  const Matrix29d slide = M * Y - G;
  Matrix39d slideS = Matrix39d::Zero(), slideX = Matrix39d::Zero();
  if (c.count == 1) {
    const Eigen::Vector2d e = E.col(0).normalized();
    const Matrix39d along = (T * e) * (e.transpose() * slide);
    if (c.side[0] == 0) {
      slideS = along;
    } else {
      slideX = -along;
    }
  } else if (c.count == 2 && c.side[0] == c.side[1]) {
    if (c.side[0] == 0) {
      slideS = T * slide;
    } else {
      slideX = -(T * slide);
    }
  } else if (c.count == 2) {
    Eigen::Matrix2d D = E;
    D.col(1) = -D.col(1);
    const Matrix29d lambda = D.inverse() * slide;
    slideS = c.direction[0] * lambda.row(0);
    slideX = c.direction[1] * lambda.row(1);
  }
  maps.dn.noalias() = T * Y;
  // dn - omega x n, for each body.
  Matrix39d relative = maps.dn;
  relative.middleCols<3>(3) -= cross_n;
  maps.dpS.noalias() = -RS * relative;
  maps.dpS += slideS;
  relative = maps.dn;
  relative.rightCols<3>() -= cross_n;
  maps.dpX.noalias() = RX * relative;
  maps.dpX += slideX;
}

}  // namespace cqdc
