// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_BARRIER_SOLVER_HPP_
#define CROCODDYL_CQDC_BARRIER_SOLVER_HPP_

#include <Eigen/Cholesky>
#include <numeric>
#include <vector>

#include "crocoddyl_cqdc/arrowhead-llt.hpp"
#include "crocoddyl_cqdc/contact-data.hpp"
#include "crocoddyl_cqdc/fwd.hpp"
#include "crocoddyl_cqdc/spring-saturation.hpp"

namespace cqdc {

enum class BarrierStatus {
  Converged,        //!< Newton decrement below the tolerance
  MaxIterations,    //!< iteration limit reached before convergence
  LineSearchFailed,  //!< no decrease along the Newton direction
  Infeasible        //!< no strictly feasible starting point was found
};

const char* toString(BarrierStatus status);

/// Mutable state of one barrier solve (lives in the action data).
struct BarrierSolverData {
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  explicit BarrierSolverData(const std::size_t nv)
      : v(VectorXd::Zero(nv)),
        v_start(VectorXd::Zero(nv)),
        v_trial(VectorXd::Zero(nv)),
        grad(VectorXd::Zero(nv)),
        dv(VectorXd::Zero(nv)),
        Qdv(VectorXd::Zero(nv)),
        H(MatrixXd::Zero(nv, nv)),
        relaxation(0.),
        phase_z(VectorXd::Zero(nv + 1)),
        phase_trial(VectorXd::Zero(nv + 1)),
        phase_grad(VectorXd::Zero(nv + 1)),
        phase_dz(VectorXd::Zero(nv + 1)),
        phase_H(MatrixXd::Zero(nv + 1, nv + 1)),
        phase_llt(nv + 1),
        phase_iterations(0),
        iterations(0),
        decrement(0.),
        status(BarrierStatus::Converged),
        factorized(false) {
    std::vector<int> all(nv);
    std::iota(all.begin(), all.end(), 0);
    llt.setPattern(static_cast<Eigen::Index>(nv), {}, all);  // dense
  }

  /// Sizes the per-contact scratch (once, so that solves do not allocate)
  /// and sets the Hessian's sparsity: the separator's coordinates (the
  /// object's) couple with all, the others only within the groups that the
  /// contacts join (Q must be diagonal outside the separator).
  void allocate(const std::vector<ContactData>& contacts,
                const std::vector<int>& separator) {
    const Eigen::Index rows = 3 * static_cast<Eigen::Index>(contacts.size());
    const Eigen::Index nv = v.size();
    separating_A = MatrixXd::Zero(rows, nv);
    separating_QinvAt = MatrixXd::Zero(nv, rows);
    separating_QinvAt0 = MatrixXd::Zero(nv, rows);
    separating_S = MatrixXd::Zero(rows, rows);
    separating_target = VectorXd::Zero(rows);
    separating_y = VectorXd::Zero(rows);
    separating_set.assign(contacts.size(), 0);
    gram.clear();
    normal_map.clear();
    cone_map.clear();
    trial_w.assign(contacts.size(), Vector3d::Zero());
    for (const ContactData& c : contacts) {
      const Eigen::Index k = static_cast<Eigen::Index>(c.dofs.size());
      gram.emplace_back(MatrixXd::Zero(k, k));
      normal_map.emplace_back(VectorXd::Zero(k));
      cone_map.emplace_back(VectorXd::Zero(k));
    }
    setHessianPattern(contacts, separator);
    // The (r, k) of a contact's dofs whose H entry the factorization reads:
    // about half of the pair's square (the rest mirrors it), as runs of
    // consecutive rows of one column (consecutive in H and in the Gram
    // matrix too), which the assembly updates as vectors.
    hessian_runs.clear();
    for (const ContactData& c : contacts) {
      const Eigen::Index n = static_cast<Eigen::Index>(c.dofs.size());
      std::vector<EntryRun>& runs = hessian_runs.emplace_back();
      for (Eigen::Index k = 0; k < n; ++k)
        for (Eigen::Index r = 0; r < n; ++r) {
          if (!llt.reads(c.dofs[r], c.dofs[k])) continue;
          const Eigen::Index h = c.dofs[k] * nv + c.dofs[r];
          if (!runs.empty() && runs.back().k == k &&
              runs.back().r + runs.back().length == r &&
              runs.back().h + runs.back().length == h)
            ++runs.back().length;
          else
            runs.push_back({r, k, h, k * n + r, 1});
        }
    }
    // The separator's off-diagonal entries of Q, row by row (Q v's order).
    separator_entries.clear();
    for (const int r : separator)
      for (const int c : separator)
        if (r != c) separator_entries.push_back({r, c, c * nv + r});
    separator_nonzero.reserve(separator_entries.size());
  }

  /// Consecutive entries of one column of a contact's block of H: the first
  /// one's local (r, k) in the contact's dofs, its position in H and in the
  /// contact's Gram matrix (column-major), and how many rows follow.
  struct EntryRun {
    Eigen::Index r, k, h, g, length;
  };
  /// An entry of Q: its row, column and position (column-major).
  struct MatrixEntry {
    Eigen::Index row, col, position;
  };

  /// H with both entries of each symmetric pair (a solve sets the ones its
  /// factorization reads).
  MatrixXd symmetricHessian() const {
    MatrixXd out = H;
    for (Eigen::Index c = 0; c < out.cols(); ++c)
      for (Eigen::Index r = 0; r < out.rows(); ++r)
        if (r != c && llt.reads(r, c)) out(c, r) = out(r, c);
    return out;
  }

  VectorXd v;        //!< solution v* = dq / h
  VectorXd v_start;  //!< strictly feasible starting point
  VectorXd v_trial;  //!< line-search trial point
  VectorXd grad;     //!< gradient of the barrier objective at v
  VectorXd dv;       //!< Newton step
  VectorXd Qdv;      //!< Q dv (the line search's quadratic term)
  MatrixXd H;        //!< Hessian of the barrier objective at v
  ArrowheadLLT llt;  //!< factorization of H (exploits its sparsity)
  /// Depth [m] that the touching and penetrating contacts may keep beyond
  /// the step's non-penetration, gap = phi + relaxation (0 unless the step
  /// had no strictly feasible velocity: see BarrierSolver).
  double relaxation;
  /// The joints whose springs saturate (set by the caller before a solve;
  /// none: the quadratic springs of Q and b alone).
  SpringSaturation springs;
  // Scratch of the phase-I problem over z = (v, t) (used only when the
  // cheap starts fail).
  VectorXd phase_z, phase_trial, phase_grad, phase_dz;
  MatrixXd phase_H;
  Eigen::LLT<MatrixXd> phase_llt;
  int phase_iterations;  //!< Newton iterations of the last phase I (0: none)
  int iterations;    //!< Newton iterations of the last solve (all stages)
  double decrement;  //!< squared Newton decrement at exit
  BarrierStatus status;
  bool factorized;    //!< llt holds H at the solution (what the implicit
                      //!< derivatives solve with)
  // Per contact, fixed during a solve (W is): Wd'Wd and Wd'n; and the
  // Newton iteration's Wd'a (a = s n - mu^2 w_t, the cone's gradient).
  std::vector<MatrixXd> gram;        //!< Wd' Wd
  std::vector<VectorXd> normal_map;  //!< Wd' n
  std::vector<VectorXd> cone_map;    //!< Wd' a
  /// Per contact, the entries of H the factorization reads.
  std::vector<std::vector<EntryRun>> hessian_runs;
  /// The off-diagonal entries of Q's separator block.
  std::vector<MatrixEntry> separator_entries;
  /// Those of them that are not zero in the Q of the current solve (Q v's
  /// terms; a sphere's inertia is diagonal).
  std::vector<MatrixEntry> separator_nonzero;
  /// Per contact, W v at the last line-search trial (or ray point) whose
  /// barrier was evaluated: the next iteration's W v when it was accepted.
  std::vector<Vector3d> trial_w;
  // Scratch of the separating start (penetrating contacts), for all pairs:
  // the solve uses the top rows of the active ones.
  MatrixXd separating_A;       //!< stacked W of the active contacts
  MatrixXd separating_QinvAt;  //!< Q^-1 A'
  MatrixXd separating_S;       //!< A Q^-1 A'
  VectorXd separating_target;  //!< the normal velocities asked for
  VectorXd separating_y;       //!< S^-1 target
  std::vector<char> separating_set;  //!< the contacts the separating start constrains
  Eigen::LDLT<MatrixXd> separating_ldlt;  //!< of S (resized when the number
                                          //!< of active contacts changes)
  // The first round's Q^-1 A' and factorization, which every separating
  // speed's search starts from (the same set of contacts).
  MatrixXd separating_QinvAt0;
  Eigen::LDLT<MatrixXd> separating_ldlt0;

 private:
  void setHessianPattern(const std::vector<ContactData>& contacts,
                         const std::vector<int>& separator);
};

/**
 * @brief Newton's method on the log-barrier relaxation of the CQDC step.
 *
 *   min_v 1/2 v'Qv + b'v - 1/kappa sum_i log((J_n,i v + phi_i/h)^2
 *                                            - mu^2 |J_t,i v|^2)
 *
 * (plus, for the joints in data.springs, the saturated springs' difference
 * from their quadratic energy: SpringSaturation). Each active contact gives
 * W_i (3 x nv) and its normal n_i; J_n = n'W and
 * |J_t v| = |(I - nn')Wv|, so the barrier does not depend on the choice of
 * tangent basis. The line search keeps every iterate strictly inside the
 * cones. It follows the central path: Newton at a small kappa first (where
 * the start is well centred), then at growing kappa, warm-started, ending
 * at the requested kappa; 3, 17, 100 for kappa = 100. Between stages a
 * predictor step follows the path's tangent in 1/kappa (about one Newton
 * iteration saved per stage). The start is the point of lowest objective
 * on the segment from 0 to the contact-free minimizer; when the contacts
 * penetrate, the least-norm v that gives every contact a purely normal
 * separating velocity.
 *
 * When neither gives a strictly feasible v (many bodies sunk a little into
 * the object, as PyBullet leaves them), a phase-I problem decides:
 *
 *   min_(v, t) t  s.t.  (J_n,i v + phi_i/h + [phi_i <= 0] t, mu J_t,i v) in
 *                       the second-order cone, for every active contact,
 *
 * where only the touching and penetrating contacts get the slack t, so that
 * v = 0 with t large is strictly feasible: the problem always has a
 * solution. It is solved by a barrier method on (v, t) (with a small cost
 * on |v|, so that its iterates stay bounded), stopping at the first iterate
 * with t < 0, a strictly feasible start of the step itself. If no t < 0 is
 * left, no velocity separates those contacts in one step (a body wedged
 * between others, a fixed palm in a hinged object): the step is then
 * solved with gap = phi + relaxation on them, relaxation the smallest of
 * 0.1 mm 2^k (k = 0..9) above h t + 0.025 mm, i.e. those contacts may stay
 * that much deeper than a full recovery in one step asks; a second phase I
 * at the relaxed gaps gives a start well inside their cones. The relaxation
 * is a constant on each region of states (the derivatives, taken at fixed
 * relaxation, are exact there; it jumps between regions). States with a
 * start before phase I existed are solved exactly as before (relaxation
 * 0). Only a relaxation above 5.12 cm (a body sunk deeper than any finger
 * is thick) leaves the step Infeasible.
 *
 * The Newton systems are solved by ArrowheadLLT on the Hessian's sparsity
 * (the separator given to BarrierSolverData::allocate couples with all
 * coordinates, the others only within the groups that contacts join).
 */
class BarrierSolver {
 public:
  BarrierSolver();

  /// Solves in place; returns the status (also stored in data). Q must be
  /// diagonal outside the separator that data was allocated with.
  BarrierStatus solve(BarrierSolverData& data, const MatrixXd& Q,
                      const Eigen::LLT<MatrixXd>& Q_llt, const VectorXd& b,
                      std::vector<ContactData>& contacts, double mu, double h,
                      double kappa) const;

  double get_tolerance() const { return tolerance_; }
  void set_tolerance(double tolerance);
  int get_max_iterations() const { return max_iterations_; }
  void set_max_iterations(int max_iterations);
  /// Newton iterations tried at kappa itself before path following (0: none).
  int get_direct_iterations() const { return direct_iterations_; }
  void set_direct_iterations(int iterations);
  /// Path following starts at min(kappa, start) and reaches kappa in equal
  /// ratios of at most growth.
  double get_path_start() const { return path_start_; }
  double get_path_growth() const { return path_growth_; }
  void set_path(double start, double growth);
  /// Tangent (predictor) step between the stages of the path (default true).
  bool get_predictor() const { return predictor_; }
  void set_predictor(bool predictor) { predictor_ = predictor; }
  /// Saturated springs' secant curvature in the path's stages before the last
  /// (SpringSaturation::secant; default true: fewer Newton iterations,
  /// docs/performance.md). The last stage, and so the solution and its
  /// Hessian, are Newton's.
  bool get_secant_springs() const { return secant_springs_; }
  void set_secant_springs(bool secant) { secant_springs_ = secant; }

 private:
  // Gradient, Hessian and contact terms (s, alpha, w, f) at data.v, with
  // the Gram matrices that solve computed for these contacts; W v is read
  // from data.trial_w when trial_w holds it (the accepted trial).
  void evaluate(BarrierSolverData& data, const MatrixXd& Q, const VectorXd& b,
                std::vector<ContactData>& contacts, double mu, double h,
                double kappa, bool trial_w = false) const;
  // evaluate at the solution and factorize H there (data.factorized).
  void finish(BarrierSolverData& data, const MatrixXd& Q, const VectorXd& b,
              std::vector<ContactData>& contacts, double mu, double h,
              double kappa) const;
  // Barrier term -1/kappa sum log(alpha) at v, +inf outside the cones;
  // W v of each contact into w (sized as contacts) as it goes.
  double barrier(const VectorXd& v, const std::vector<ContactData>& contacts,
                 double mu, double h, double kappa,
                 std::vector<Vector3d>& w) const;
  // The same from the contacts' W v, scaled by theta.
  double barrierAt(const std::vector<Vector3d>& w, double theta,
                   const std::vector<ContactData>& contacts, double mu,
                   double h, double kappa) const;
  // Barrier objective at v, +inf outside the cones (data.Qdv is its scratch).
  double objective(BarrierSolverData& data, const VectorXd& v,
                   const MatrixXd& Q, const VectorXd& b,
                   const std::vector<ContactData>& contacts, double mu,
                   double h, double kappa) const;
  // Damped Newton at one kappa from data.v; counts into data.iterations.
  BarrierStatus newton(BarrierSolverData& data, const MatrixXd& Q,
                       const VectorXd& b, std::vector<ContactData>& contacts,
                       double mu, double h, double kappa, double tolerance,
                       int max_iterations) const;
  // Moves data.v along the central path's tangent from kappa to next_kappa.
  void predict(BarrierSolverData& data, const MatrixXd& Q, const VectorXd& b,
               const std::vector<ContactData>& contacts, double mu, double h,
               double kappa, double next_kappa) const;
  // Phase I (see the class comment): a strictly feasible data.v at the
  // smallest relaxation it finds (data.relaxation, the contacts' gap set);
  // false if that relaxation is above the largest.
  bool phaseOne(BarrierSolverData& data, const MatrixXd& Q,
                std::vector<ContactData>& contacts, double mu,
                double h) const;
  bool feasibleStart(BarrierSolverData& data, const MatrixXd& Q,
                     const Eigen::LLT<MatrixXd>& Q_llt,
                     const VectorXd& b, const std::vector<ContactData>& contacts,
                     double mu, double h, double kappa) const;

  double tolerance_;    //!< on the squared Newton decrement
  int max_iterations_;  //!< Newton iterations per solve, all stages
  int direct_iterations_;  //!< before falling back to path following
  double path_start_;      //!< first kappa of the path
  double path_growth_;     //!< largest kappa ratio between stages
  bool predictor_;         //!< tangent step between path stages
  bool secant_springs_;    //!< secant spring curvature before the last stage
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_BARRIER_SOLVER_HPP_
