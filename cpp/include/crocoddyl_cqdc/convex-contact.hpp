// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_CONVEX_CONTACT_HPP_
#define CROCODDYL_CQDC_CONVEX_CONTACT_HPP_

#include "crocoddyl_cqdc/convex-feature.hpp"
#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * @brief The contact of two convex features S and X, in closed form.
 *
 * The signed distance of two convex bodies is phi = max over unit n of
 * -(h_S(-n) + h_X(n)), h the support functions, n from X to S (the same in
 * separation and in penetration). At the optimum the witness points are the
 * support points, pS = s_S(-n) and pX = s_X(n), with pS - pX = phi n. Near
 * the witness points the features give h in closed form; the flat
 * directions of S and X (edges, faces, a capsule's axis) constrain n to
 * stay orthogonal to them, and the witness points slide along them.
 *
 * Which flat directions constrain n: a face fixes it (face owner: X's face
 * when both are faces); two edges not parallel fix it (n along their cross
 * product); one edge, or two parallel ones (S's is kept), leave one degree
 * of freedom; otherwise n has two.
 */
struct ConvexConstraints {
  int count = 0;                    //!< number of flat directions kept (0..2)
  Vector3d direction[2];            //!< the flat directions (world)
  int side[2] = {0, 0};             //!< 0: of S, 1: of X
};

/// The flat directions of the features that constrain the normal n.
ConvexConstraints convexConstraints(const ConvexFeature& s, const ConvexFeature& x,
                                    const Vector3d& n);

/**
 * @brief Solves the pair's distance problem at the features, starting from
 * coal's normal n (from X to S): Newton's method on the normal (quadratic;
 * exact at once for polytopes). On success sets n, phi and the witness
 * points and returns true; returns false (outputs unspecified) if it does
 * not converge or the features do not make a maximum there.
 */
bool refineConvexContact(const ConvexFeature& s, const ConvexFeature& x, Vector3d& n,
                         double& phi, Vector3d& pS, Vector3d& pX);

/// The motion of a convex pair's contact frame, linear in the 9-vector
/// [w; omega_S; omega_X] (w: velocity of S's material point at pS relative
/// to X's at pX; omega: the bodies' angular velocities, world).
struct ConvexFrameMaps {
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  Eigen::Matrix<double, 3, 9> dn;   //!< of the normal
  Eigen::Matrix<double, 3, 9> dpS;  //!< of pS, beyond its material motion
  Eigen::Matrix<double, 3, 9> dpX;  //!< of pX, beyond its material motion
};

/**
 * @brief Derivatives of the normal and witness points of a convex pair.
 *
 * Differentiating the optimality conditions: with R_S, R_X the features'
 * radii of curvature (world, on the tangent plane P = I - nn'),
 *
 *   (R_S + R_X + phi P) dn = P w + R_S (omega_S x n) + R_X (omega_X x n)
 *                            + (slide of pS - slide of pX),
 *   e' dn = e' (omega_B x n) for each flat direction e of body B,
 *
 * the slides lying along the flat directions; then
 * dpS = v_S(pS) - R_S (dn - omega_S x n) + slide of pS and
 * dpX = v_X(pX) + R_X (dn - omega_X x n) + slide of pX. A sphere facing any
 * shape gives back the sphere pair's formulas (K = (R_X + (phi + r) P)^-1);
 * a face gives dn = omega x n (the face owner's rotation). Exact while the
 * features do not change; one-sided on the degenerate contacts (face against
 * face or edge, parallel edges), where convexConstraints chooses.
 */
void convexFrameDerivatives(const ConvexFeature& s, const ConvexFeature& x,
                            const Vector3d& n, double phi, ConvexFrameMaps& maps);

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_CONVEX_CONTACT_HPP_
