// BSD 3-Clause License.
#include "crocoddyl_cqdc/barrier-solver.hpp"

#include <cmath>
#include <limits>
#include <numeric>

namespace cqdc {

void BarrierSolverData::setHessianPattern(
    const std::vector<ContactData>& contacts,
    const std::vector<int>& separator) {
  const std::size_t nv = static_cast<std::size_t>(v.size());
  std::vector<bool> in_separator(nv, false);
  for (const int i : separator) in_separator[static_cast<std::size_t>(i)] = true;
  // Union-find: coordinates outside the separator that one contact moves
  // share a block.
  std::vector<std::size_t> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  const auto root = [&](std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (const ContactData& c : contacts) {
    std::size_t first = nv;
    for (const int dof : c.dofs) {
      const std::size_t i = static_cast<std::size_t>(dof);
      if (in_separator[i]) continue;
      if (first == nv) first = i;
      parent[root(i)] = root(first);
    }
  }
  std::vector<std::vector<int>> blocks;
  std::vector<std::size_t> block_of(nv, nv);
  for (std::size_t i = 0; i < nv; ++i) {
    if (in_separator[i]) continue;
    const std::size_t r = root(i);
    if (block_of[r] == nv) {
      block_of[r] = blocks.size();
      blocks.emplace_back();
    }
    blocks[block_of[r]].push_back(static_cast<int>(i));
  }
  llt.setPattern(static_cast<Eigen::Index>(nv), blocks, separator);
}

const char* toString(const BarrierStatus status) {
  switch (status) {
    case BarrierStatus::Converged:
      return "converged";
    case BarrierStatus::MaxIterations:
      return "max_iterations";
    case BarrierStatus::LineSearchFailed:
      return "line_search_failed";
    case BarrierStatus::Infeasible:
      return "infeasible";
  }
  return "unknown";
}

BarrierSolver::BarrierSolver()
    : tolerance_(1e-16),
      max_iterations_(300),
      direct_iterations_(0),
      path_start_(3.),
      path_growth_(30.),
      predictor_(true),
      secant_springs_(true) {}

void BarrierSolver::set_direct_iterations(const int iterations) {
  if (iterations < 0) {
    CQDC_THROW("Invalid argument: direct_iterations must be non-negative, got "
               << iterations);
  }
  direct_iterations_ = iterations;
}

void BarrierSolver::set_path(const double start, const double growth) {
  if (!(start > 0.) || !std::isfinite(start) || !(growth > 1.) ||
      !std::isfinite(growth)) {
    CQDC_THROW("Invalid argument: the path needs kappa_start > 0 and growth > "
               "1, got kappa_start = " << start << ", growth = " << growth);
  }
  path_start_ = start;
  path_growth_ = growth;
}

void BarrierSolver::set_tolerance(const double tolerance) {
  if (!(tolerance > 0.) || !std::isfinite(tolerance)) {
    CQDC_THROW("Invalid argument: the barrier tolerance must be positive, got "
               << tolerance);
  }
  // The squared Newton decrement stalls near 1e-20 in double precision.
  if (tolerance < 1e-20) {
    CQDC_THROW("Invalid argument: barrier tolerance "
               << tolerance
               << " is unreachable in double precision (use 1e-20 or more)");
  }
  tolerance_ = tolerance;
}

void BarrierSolver::set_max_iterations(const int max_iterations) {
  if (max_iterations < 1) {
    CQDC_THROW("Invalid argument: max_iterations must be at least 1, got "
               << max_iterations);
  }
  max_iterations_ = max_iterations;
}

namespace {

// Cone value alpha = s^2 - mu^2 |tangential w|^2 and s at velocity v;
// returns false outside the cone.
inline Vector3d relativeVelocity(const ContactData& c, const VectorXd& v) {
  Vector3d w = Vector3d::Zero();
  for (std::size_t k = 0; k < c.dofs.size(); ++k)
    w += c.Wd.col(static_cast<Eigen::Index>(k)) * v(c.dofs[k]);
  return w;
}

// The pair's friction coefficient in this step: mu, or 0 beyond the
// system's friction distance (ContactData::frictional).
inline double frictionOf(const ContactData& c, double mu) {
  return c.frictional ? mu : 0.;
}

inline bool coneValueAt(const ContactData& c, const Vector3d& w, double friction,
                        double h, double& s, double& alpha) {
  const double mu = frictionOf(c, friction);
  const double wn = c.n.dot(w);
  s = wn + c.gap / h;
  alpha = s * s - mu * mu * (w.squaredNorm() - wn * wn);
  return s > 0. && alpha > 0.;
}

inline bool coneValue(const ContactData& c, const VectorXd& v, double mu,
                      double h, double& s, double& alpha) {
  return coneValueAt(c, relativeVelocity(c, v), mu, h, s, alpha);
}

// out = Q v for a Q that is diagonal outside the Hessian's separator (the
// contract of BarrierSolverData::allocate): 52 multiplications where the
// dense product takes 484 (free_sphere).
void multiplyQ(const BarrierSolverData& data, const MatrixXd& Q,
               const VectorXd& v, VectorXd& out) {
  out = Q.diagonal().cwiseProduct(v);
  const double* q = Q.data();
  for (const BarrierSolverData::MatrixEntry& e : data.separator_nonzero)
    out(e.row) += q[e.position] * v(e.col);
}

bool isFeasible(const std::vector<ContactData>& contacts, const VectorXd& v,
                double mu, double h) {
  double s, alpha;
  for (const ContactData& c : contacts) {
    if (c.active && !coneValue(c, v, mu, h, s, alpha)) return false;
  }
  return true;
}

}  // namespace

double BarrierSolver::barrier(const VectorXd& v,
                              const std::vector<ContactData>& contacts,
                              double mu, double h, double kappa,
                              std::vector<Vector3d>& w) const {
  for (std::size_t i = 0; i < contacts.size(); ++i)
    if (contacts[i].active) w[i] = relativeVelocity(contacts[i], v);
  return barrierAt(w, 1., contacts, mu, h, kappa);  // 1 * w is w, exactly
}

double BarrierSolver::barrierAt(const std::vector<Vector3d>& w,
                                const double theta,
                                const std::vector<ContactData>& contacts,
                                double mu, double h, double kappa) const {
  double value = 0.;
  double s, alpha;
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const ContactData& c = contacts[i];
    if (!c.active) continue;
    if (!coneValueAt(c, theta * w[i], mu, h, s, alpha))
      return std::numeric_limits<double>::infinity();
    value -= std::log(alpha) / kappa;
  }
  return value;
}

double BarrierSolver::objective(BarrierSolverData& data, const VectorXd& v,
                                const MatrixXd& Q,
                                const VectorXd& b,
                                const std::vector<ContactData>& contacts,
                                double mu, double h, double kappa) const {
  multiplyQ(data, Q, v, data.Qdv);  // scratch: no temporary per call
  return 0.5 * v.dot(data.Qdv) + b.dot(v) + data.springs.value(v, h) +
         barrier(v, contacts, mu, h, kappa, data.trial_w);
}

void BarrierSolver::evaluate(BarrierSolverData& data, const MatrixXd& Q,
                             const VectorXd& b,
                             std::vector<ContactData>& contacts, double mu,
                             double h, double kappa, const bool trial_w) const {
  multiplyQ(data, Q, data.v, data.grad);
  data.grad += b;
  data.H = Q;
  data.springs.addDerivatives(data.v, h, data.grad, &data.H);
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    ContactData& c = contacts[i];
    if (!c.active) continue;
    const double mu2 = frictionOf(c, mu) * frictionOf(c, mu);
    c.w = trial_w ? data.trial_w[i] : relativeVelocity(c, data.v);
    const double wn = c.n.dot(c.w);
    c.s = wn + c.gap / h;
    const Vector3d tangential = c.w - wn * c.n;
    c.alpha = c.s * c.s - mu2 * tangential.squaredNorm();
    const Vector3d a = c.s * c.n - mu2 * tangential;
    const double scale = 2. / (kappa * c.alpha);
    c.f = scale * a;
    // The barrier's Hessian in w is D = scale (2/alpha aa' - (1 + mu^2) nn'
    // + mu^2 I) (positive definite), so W'DW = scale (2/alpha pa pa' -
    // (1 + mu^2) pn pn' + mu^2 W'W) with pa = W'a, pn = W'n: rank-two
    // updates of the solve's fixed Gram matrix, on the pair's dofs only.
    VectorXd& pa = data.cone_map[i];
    const VectorXd& pn = data.normal_map[i];
    const MatrixXd& gram = data.gram[i];
    const Eigen::Index n = static_cast<Eigen::Index>(c.dofs.size());
    for (Eigen::Index k = 0; k < n; ++k) pa(k) = c.Wd.col(k).dot(a);
    const double ca = scale * 2. / c.alpha, cn = scale * (1. + mu2),
                 cg = scale * mu2;
    for (Eigen::Index k = 0; k < n; ++k) data.grad(c.dofs[k]) -= scale * pa(k);
    // Only the entries the factorization reads (symmetricHessian fills the
    // mirror ones for a reader of the whole matrix), a column's run at a time.
    double* H = data.H.data();
    const double* g = gram.data();
    for (const BarrierSolverData::EntryRun& e : data.hessian_runs[i]) {
      const double sa = ca * pa(e.k), sn = cn * pn(e.k);
      double* __restrict out = H + e.h;
      const double* __restrict cone = pa.data() + e.r;
      const double* __restrict normal = pn.data() + e.r;
      const double* __restrict gram_column = g + e.g;
      // Two rows at a time in one SIMD register (Eigen's packets), the same
      // operations per entry as one at a time.
      Eigen::Index j = 0;
      for (; j + 1 < e.length; j += 2) {
        using Pair = Eigen::Map<const Eigen::Vector2d>;
        Eigen::Map<Eigen::Vector2d>(out + j) +=
            Pair(cone + j) * sa - Pair(normal + j) * sn + cg * Pair(gram_column + j);
      }
      if (j < e.length) out[j] += cone[j] * sa - normal[j] * sn + cg * gram_column[j];
    }
  }
}

bool BarrierSolver::feasibleStart(BarrierSolverData& data, const MatrixXd& Q,
                                  const Eigen::LLT<MatrixXd>& Q_llt,
                                  const VectorXd& b,
                                  const std::vector<ContactData>& contacts,
                                  double mu, double h, double kappa) const {
  // 1. The contact-free minimizer, or the best point (the lowest barrier
  // objective at kappa) on the way to it from zero: better centred than the
  // first feasible one, which can lie on a cone's boundary.
  data.v_trial = b;
  Q_llt.solveInPlace(data.v_trial);
  data.v_trial = -data.v_trial;
  if (isFeasible(contacts, data.v_trial, mu, h)) {
    data.v = data.v_trial;
    return true;
  }
  data.v.setZero();
  if (isFeasible(contacts, data.v, mu, h)) {
    double best = objective(data, data.v, Q, b, contacts, mu, h, kappa);
    double best_theta = 0.;
    // theta is a power of two (at least 2^-19), so Q (theta v) = theta Q v
    // and W (theta v) = theta W v without rounding: the products are formed
    // once, and each point's objective is the one computed at theta v, bit
    // for bit.
    multiplyQ(data, Q, data.v_trial, data.Qdv);
    const double curvature = data.v_trial.dot(data.Qdv);
    const double slope = b.dot(data.v_trial);
    for (std::size_t i = 0; i < contacts.size(); ++i)
      if (contacts[i].active)
        data.trial_w[i] = relativeVelocity(contacts[i], data.v_trial);
    double theta = 1.;
    for (int i = 0; i < 20; ++i, theta *= 0.5) {
      const double value = 0.5 * (theta * theta * curvature) + theta * slope +
                           data.springs.value(data.v_trial, h, theta) +
                           barrierAt(data.trial_w, theta, contacts, mu, h, kappa);
      if (value < best) {
        best = value;
        best_theta = theta;
      } else if (best_theta > 0.) {
        break;  // the objective is convex along the ray
      }
    }
    data.v = best_theta * data.v_trial;
    return true;
  }
  // 2. Penetration: least-norm (in Q) v whose relative velocity is purely
  // normal and separating, W_i v = t_i n_i, at the contacts that need it:
  // first those touching or penetrating (phi <= 0), then also any that the
  // solution leaves outside its cone. Asking it of every active contact
  // over-determines v when many bodies are near (the whole hand). A
  // contact outside the set keeps its rows, zeroed: the system's size is
  // the active contacts', so the factorization is not resized.
  std::size_t m = 0;
  for (const ContactData& c : contacts)
    if (c.active) ++m;
  const Eigen::Index rows = 3 * static_cast<Eigen::Index>(m);
  auto A = data.separating_A.topRows(rows);
  auto target = data.separating_target.head(rows);
  auto QinvAt = data.separating_QinvAt.leftCols(rows);
  auto S = data.separating_S.topLeftCorner(rows, rows);
  auto y = data.separating_y.head(rows);
  std::vector<char>& set = data.separating_set;
  // Separating speeds of 1 mm a step, then smaller ones (near bodies on the
  // other side leave little room), then larger ones (deep penetrations).
  static const double kMargins[] = {1e-3, 1e-4, 1e-5, 4e-3, 1.6e-2, 6.4e-2};
  for (const double step : kMargins) {
    const double margin = step / h;
    for (std::size_t i = 0; i < contacts.size(); ++i)
      set[i] = contacts[i].active && contacts[i].gap <= 0.;
    for (std::size_t round = 0; round <= contacts.size(); ++round) {
      std::size_t k = 0;
      for (std::size_t i = 0; i < contacts.size(); ++i) {
        const ContactData& c = contacts[i];
        if (!c.active) continue;
        if (set[i]) {
          A.middleRows(3 * k, 3) = c.W;
          target.segment<3>(3 * k) = (std::max(0., -c.gap / h) + margin) * c.n;
        } else {
          A.middleRows(3 * k, 3).setZero();
          target.segment<3>(3 * k).setZero();
        }
        ++k;
      }
      // The first round's set is the same at every separating speed: its
      // products and factorization are formed once (the same operations,
      // so the same numbers), the later rounds' anew.
      const bool first = round == 0;
      auto QinvAt0 = data.separating_QinvAt0.leftCols(rows);
      if (!first || step == kMargins[0]) {
        QinvAt = A.transpose();
        Q_llt.solveInPlace(QinvAt);
        S.noalias() = A * QinvAt;
        S.diagonal().array() += 1e-12 * (1. + S.diagonal().maxCoeff());
        Eigen::LDLT<MatrixXd>& ldlt =
            first ? data.separating_ldlt0 : data.separating_ldlt;
        ldlt.compute(S);
        if (first) QinvAt0 = QinvAt;
      }
      const Eigen::LDLT<MatrixXd>& ldlt =
          first ? data.separating_ldlt0 : data.separating_ldlt;
      y = ldlt.solve(target);
      if (first)
        data.v.noalias() = QinvAt0 * y;
      else
        data.v.noalias() = QinvAt * y;
      if (isFeasible(contacts, data.v, mu, h)) return true;
      // Constrain the contacts this v leaves outside their cones too.
      bool grown = false;
      double s, alpha;
      for (std::size_t i = 0; i < contacts.size(); ++i) {
        if (!contacts[i].active || set[i]) continue;
        if (!coneValue(contacts[i], data.v, mu, h, s, alpha)) {
          set[i] = 1;
          grown = true;
        }
      }
      if (!grown) break;
    }
  }
  return false;
}

namespace {

// The relaxations that phase I chooses from: 0.1 mm 2^k, k = 0..9.
constexpr double kFirstRelaxation = 1e-4;
constexpr int kRelaxations = 10;

// Phase I's barrier in z = (v, t) at one contact: its value -log alpha, and
// (when gradient is not null) its gradient and Hessian added to grad and H.
// relaxed: the contact's s includes the slack t (z's last coordinate).
// Returns false outside the cone.
bool phaseTerm(const ContactData& c, const VectorXd& z, const bool relaxed,
               const double mu, const double h, double& value,
               VectorXd* gradient, MatrixXd* H) {
  const Eigen::Index nv = z.size() - 1;
  const double t = relaxed ? z(nv) : 0.;
  Vector3d w = Vector3d::Zero();
  for (std::size_t k = 0; k < c.dofs.size(); ++k)
    w += c.Wd.col(static_cast<Eigen::Index>(k)) * z(c.dofs[k]);
  const double mu2 = frictionOf(c, mu) * frictionOf(c, mu);
  const double wn = c.n.dot(w);
  const double s = wn + c.gap / h + t;
  const Vector3d tangential = w - wn * c.n;
  const double alpha = s * s - mu2 * tangential.squaredNorm();
  if (!(s > 0.) || !(alpha > 0.)) return false;
  value -= std::log(alpha);
  if (gradient == nullptr) return true;
  // -log alpha in (w, t): gradient -2/alpha (a, s), a = s n - mu^2 w_t;
  // Hessian 4/alpha^2 (a, s)(a, s)' - 2/alpha [(1 + mu^2) nn' - mu^2 I, n;
  // n', 1] (the Hessian of alpha is constant).
  const Vector3d a = s * c.n - mu2 * tangential;
  const double g = 2. / alpha;
  const Matrix3d Hww = g * (g * a * a.transpose() -
                            (1. + mu2) * c.n * c.n.transpose() +
                            mu2 * Matrix3d::Identity());
  const Vector3d Hwt = g * (g * s * a - c.n);
  const double Htt = g * (g * s * s - 1.);
  const Eigen::Index k = static_cast<Eigen::Index>(c.dofs.size());
  const Eigen::Matrix<double, Eigen::Dynamic, 3> WtH =
      c.Wd.transpose() * Hww;  // only on failing states: allocation is fine
  const MatrixXd block = WtH * c.Wd;
  const VectorXd gw = -g * (c.Wd.transpose() * a);
  const VectorXd wt = c.Wd.transpose() * Hwt;
  for (Eigen::Index i = 0; i < k; ++i) {
    (*gradient)(c.dofs[i]) += gw(i);
    for (Eigen::Index j = 0; j < k; ++j)
      (*H)(c.dofs[i], c.dofs[j]) += block(i, j);
    if (relaxed) {
      (*H)(c.dofs[i], nv) += wt(i);
      (*H)(nv, c.dofs[i]) += wt(i);
    }
  }
  if (relaxed) {
    (*gradient)(nv) -= g * s;
    (*H)(nv, nv) += Htt;
  }
  return true;
}

}  // namespace

namespace {

// The barrier method on the phase-I problem of BarrierSolver's comment, at
// the contacts' current gaps, with a small velocity cost: min_(v, t) t +
// rho/2 v'Rv, R = Q nv / trace(Q) (Q's metric scaled to a mean diagonal of
// 1), rho = 1e-3 s/m. It keeps the iterates bounded where a wedged body
// could lower t only towards an asymptote, at ever larger v, and changes
// no decision of practical size (a slack of 1 mm a step is worth moving at
// 4.5 m/s). c (t + rho/2 v'Rv) - sum log alpha_i is minimized for growing
// weights c from v = 0 and t above every relaxed contact's depth; true as
// soon as t < target (data.v then satisfies every cone with s_i raised by
// t on the relaxed contacts), false once t - 2m/c > target shows that no
// t < target is left and t is known to a hundredth of the smallest
// relaxation, or after 20 weights (data.phase_z holds the last iterate, t
// last).
template <typename Relaxed>
bool phaseSolve(BarrierSolverData& data, const MatrixXd& Q,
                const std::vector<ContactData>& contacts, const double mu,
                const double h, const double target, const Relaxed& relaxed) {
  const Eigen::Index nv = data.v.size();
  double t = 0.;
  int m = 0;  // barrier terms (each of parameter 2)
  for (const ContactData& c : contacts) {
    if (!c.active) continue;
    ++m;
    if (relaxed(c)) t = std::max(t, -c.gap / h);
  }
  VectorXd& z = data.phase_z;
  z.setZero();
  z(nv) = t + 1e-3 / h;  // strictly feasible: v = 0, s_i >= 1 mm a step
  const double scale = 1e-3 * static_cast<double>(nv) / Q.trace();
  const auto value = [&](const VectorXd& point, const double weight) {
    double f = weight * (point(nv) + 0.5 * scale * point.head(nv).dot(
                                                 Q * point.head(nv)));
    for (const ContactData& c : contacts)
      if (c.active &&
          !phaseTerm(c, point, relaxed(c), mu, h, f, nullptr, nullptr))
        return std::numeric_limits<double>::infinity();
    return f;
  };
  const double first = kFirstRelaxation / h;  // the smallest relaxation, as t
  double weight = 2. * m / z(nv);  // a duality gap of about t at the start
  for (int stage = 0; stage < 20; ++stage, weight *= 4.) {
    double f = value(z, weight);
    for (int it = 0; it < 50; ++it) {
      data.phase_grad.head(nv).noalias() = (weight * scale) * (Q * z.head(nv));
      data.phase_grad(nv) = weight;
      data.phase_H.setZero();
      data.phase_H.topLeftCorner(nv, nv) = (weight * scale) * Q;
      double unused = 0.;
      for (const ContactData& c : contacts)
        if (c.active)
          phaseTerm(c, z, relaxed(c), mu, h, unused, &data.phase_grad,
                    &data.phase_H);
      data.phase_llt.compute(data.phase_H);
      if (data.phase_llt.info() != Eigen::Success) break;
      data.phase_dz = -data.phase_llt.solve(data.phase_grad);
      const double decrement = -data.phase_grad.dot(data.phase_dz);
      ++data.phase_iterations;
      if (!(decrement > 1e-10)) break;
      double step = 1.;
      double trial = std::numeric_limits<double>::infinity();
      for (int ls = 0; ls < 60; ++ls, step *= 0.5) {
        data.phase_trial = z + step * data.phase_dz;
        trial = value(data.phase_trial, weight);
        if (trial <= f - 0.25 * step * decrement) break;
      }
      if (!(trial <= f - 0.25 * step * decrement)) break;
      z = data.phase_trial;
      f = trial;
      if (z(nv) < target) {
        data.v = z.head(nv);
        return true;
      }
      if (decrement < 1e-2) break;  // central enough
    }
    // Near the centre for this weight the objective is within 2m/c of its
    // minimum: once t - 2m/c > target no t < target is left (up to the
    // velocity cost), and t is known well enough once 2m/c is a hundredth
    // of the smallest relaxation.
    if (z(nv) - 2. * m / weight > target && 2. * m / weight <= 0.01 * first) break;
  }
  return false;
}

}  // namespace

bool BarrierSolver::phaseOne(BarrierSolverData& data, const MatrixXd& Q,
                             std::vector<ContactData>& contacts,
                             const double mu, const double h) const {
  // The touching and penetrating contacts get the slack.
  const auto relaxed = [](const ContactData& c) { return c.phi + c.offset <= 0.; };
  bool any = false;
  for (const ContactData& c : contacts) any = any || (c.active && relaxed(c));
  if (!any) return false;  // then v = 0 is strictly feasible: not called
  const Eigen::Index nv = data.v.size();
  if (phaseSolve(data, Q, contacts, mu, h, 0., relaxed)) return true;
  // No separation in one step: the smallest relaxation at least h t, with a
  // quarter of the smallest one to spare, and a start inside its cones (a
  // second phase I, now stopping at t below a tenth of the smallest
  // relaxation: the first one's iterate can be far out and near the cones'
  // boundaries); a larger relaxation if that fails.
  const double t = data.phase_z(nv);
  double relaxation = kFirstRelaxation;
  for (int k = 0; k < kRelaxations; ++k, relaxation *= 2.) {
    if (relaxation < h * t + 0.25 * kFirstRelaxation) continue;
    data.relaxation = relaxation;
    for (ContactData& c : contacts)
      c.gap = c.phi + c.offset + (relaxed(c) ? relaxation : 0.);
    if (phaseSolve(data, Q, contacts, mu, h, -0.1 * kFirstRelaxation / h,
                   relaxed))
      return true;
  }
  data.relaxation = 0.;
  for (ContactData& c : contacts) c.gap = c.phi + c.offset;
  return false;
}

BarrierStatus BarrierSolver::newton(BarrierSolverData& data, const MatrixXd& Q,
                                    const VectorXd& b,
                                    std::vector<ContactData>& contacts,
                                    double mu, double h, double kappa,
                                    double tolerance, int max_iterations) const {
  // The quadratic part 1/2 v'Qv + b'v, then updated along each step.
  multiplyQ(data, Q, data.v, data.Qdv);
  double quadratic = 0.5 * data.v.dot(data.Qdv) + b.dot(data.v);
  double value = quadratic + data.springs.value(data.v, h) +
                 barrier(data.v, contacts, mu, h, kappa, data.trial_w);
  double previous = std::numeric_limits<double>::infinity();
  for (int it = 0; it < max_iterations; ++it) {
    // data.trial_w holds W v: from the barrier at the start, then from the
    // accepted trial (the line search's last barrier).
    evaluate(data, Q, b, contacts, mu, h, kappa, std::isfinite(value));
    // H = Q + sum W'DW is positive definite (Q is, D is): a failure means
    // values out of range.
    if (!data.llt.compute(data.H)) return BarrierStatus::LineSearchFailed;
    data.dv = data.grad;
    data.llt.solveInPlace(data.dv);
    data.dv = -data.dv;
    data.decrement = -data.grad.dot(data.dv);
    ++data.iterations;
    // Converged, or stalled at the precision of double arithmetic: Newton's
    // quadratic convergence stops shrinking the decrement.
    const bool last = data.decrement <= tolerance ||
                      (data.decrement <= 1e-10 && data.decrement > 0.5 * previous);
    previous = data.decrement;
    // Near the solution the objective cannot resolve the decrease any more
    // (relative precision 1e-16): take full steps, keeping feasibility only.
    const bool local = data.decrement <= 1e-8 * (1. + std::abs(value));
    // Along v + t dv the quadratic part is q(v) + t (Qv + b)'dv +
    // t^2/2 dv'Q dv: one product with Q per iteration, not one per trial.
    multiplyQ(data, Q, data.dv, data.Qdv);
    const double curvature = data.dv.dot(data.Qdv);
    const double slope = data.Qdv.dot(data.v) + b.dot(data.dv);
    double step = 1.;
    double trial_value = std::numeric_limits<double>::infinity();
    for (int ls = 0; ls < 60; ++ls, step *= 0.5) {
      data.v_trial = data.v + step * data.dv;
      trial_value = quadratic + step * slope + 0.5 * step * step * curvature +
                    data.springs.value(data.v_trial, h) +
                    barrier(data.v_trial, contacts, mu, h, kappa, data.trial_w);
      if (local && std::isfinite(trial_value)) break;
      if (trial_value <= value - 0.25 * step * data.decrement) break;
    }
    if (!std::isfinite(trial_value) ||
        (!local && trial_value > value - 0.25 * step * data.decrement)) {
      return BarrierStatus::LineSearchFailed;
    }
    data.v = data.v_trial;
    value = trial_value;
    quadratic += step * slope + 0.5 * step * step * curvature;
    if (last) return BarrierStatus::Converged;
  }
  return BarrierStatus::MaxIterations;
}

void BarrierSolver::predict(BarrierSolverData& data, const MatrixXd& Q,
                            const VectorXd& b,
                            const std::vector<ContactData>& contacts,
                            double mu, double h, double kappa,
                            double next_kappa) const {
  // The central path v(t), t = 1/kappa, is smooth in t: differentiating its
  // stationarity Qv + b - t sum W'g(v) = 0 (where t sum W'g = Qv + b) gives
  // dv/dt = kappa H^-1 (Qv + b). One step to t = 1/next_kappa, with the
  // factorization of H the last Newton iteration left, starts the next stage
  // close to its centre. The step is shortened until strictly feasible and
  // kept only if it lowers the next stage's objective.
  multiplyQ(data, Q, data.v, data.grad);
  data.grad += b;
  data.springs.addDerivatives(data.v, h, data.grad, nullptr);
  data.dv = data.grad;
  data.llt.solveInPlace(data.dv);
  data.dv *= -(1. - kappa / next_kappa);
  const double current = objective(data, data.v, Q, b, contacts, mu, h, next_kappa);
  double step = 1.;
  for (int ls = 0; ls < 8; ++ls, step *= 0.5) {
    data.v_trial = data.v + step * data.dv;
    if (objective(data, data.v_trial, Q, b, contacts, mu, h, next_kappa) < current) {
      data.v = data.v_trial;
      return;
    }
  }
}

BarrierStatus BarrierSolver::solve(BarrierSolverData& data, const MatrixXd& Q,
                                   const Eigen::LLT<MatrixXd>& Q_llt,
                                   const VectorXd& b,
                                   std::vector<ContactData>& contacts,
                                   double mu, double h, double kappa) const {
  data.iterations = 0;
  data.decrement = 0.;
  data.factorized = false;
  data.separator_nonzero.clear();  // capacity reserved: no allocation
  for (const BarrierSolverData::MatrixEntry& e : data.separator_entries)
    if (Q.data()[e.position] != 0.) data.separator_nonzero.push_back(e);
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const ContactData& c = contacts[i];
    if (!c.active) continue;
    data.gram[i].noalias() = c.Wd.transpose().lazyProduct(c.Wd);
    data.normal_map[i].noalias() = c.Wd.transpose() * c.n;
  }
  data.relaxation = 0.;
  data.phase_iterations = 0;
  for (ContactData& c : contacts) c.gap = c.phi + c.offset;
  if (!feasibleStart(data, Q, Q_llt, b, contacts, mu, h,
                     std::min(path_start_, kappa)) &&
      !phaseOne(data, Q, contacts, mu, h)) {
    data.status = BarrierStatus::Infeasible;
    return data.status;
  }
  data.v_start = data.v;
  data.status = BarrierStatus::MaxIterations;
  if (direct_iterations_ > 0) {
    data.status = newton(data, Q, b, contacts, mu, h, kappa, tolerance_,
                         std::min(direct_iterations_, max_iterations_));
    // Path following restarts from the feasible start, not from where the
    // direct attempt stopped (possibly close to a cone boundary).
    if (data.status != BarrierStatus::Converged) data.v = data.v_start;
  }
  if (data.status != BarrierStatus::Converged) {
    // Path following: from a strongly smoothed problem (a central start, far
    // from the cone boundaries, where Newton converges fast) up to kappa in
    // equal ratios of at most path_growth_, each stage warm-started by the
    // previous one; the last stage solves at kappa itself.
    const double start = std::min(path_start_, kappa);
    const int stages = static_cast<int>(
        std::ceil(std::log(kappa / start) / std::log(path_growth_) - 1e-12));
    const double growth =
        stages > 0 ? std::pow(kappa / start, 1. / stages) : 1.;
    double k = start;
    for (int stage = 0; stage <= stages; ++stage, k *= growth) {
      const bool final = stage == stages;
      if (final) k = kappa;
      data.springs.secant = secant_springs_ && !final;
      // Intermediate stages stop at a squared self-concordant decrement of 1.
      const double tol = final ? tolerance_ : 1.0 / k;
      data.status = newton(data, Q, b, contacts, mu, h, k, tol,
                           max_iterations_ - data.iterations);
      if (data.iterations >= max_iterations_) break;
      if (!final && predictor_ && data.status == BarrierStatus::Converged)
        predict(data, Q, b, contacts, mu, h, k,
                stage + 1 == stages ? kappa : k * growth);
    }
  }
  data.springs.secant = false;
  finish(data, Q, b, contacts, mu, h, kappa);
  return data.status;
}

void BarrierSolver::finish(BarrierSolverData& data, const MatrixXd& Q,
                           const VectorXd& b, std::vector<ContactData>& contacts,
                           double mu, double h, double kappa) const {
  evaluate(data, Q, b, contacts, mu, h, kappa);
  data.factorized = data.llt.compute(data.H);
}

}  // namespace cqdc
