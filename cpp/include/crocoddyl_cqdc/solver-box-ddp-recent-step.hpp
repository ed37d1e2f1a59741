// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_SOLVER_BOX_DDP_RECENT_STEP_HPP_
#define CROCODDYL_CQDC_SOLVER_BOX_DDP_RECENT_STEP_HPP_

#include <crocoddyl/core/solvers/box-ddp.hpp>
#include <vector>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {

/**
 * SolverBoxDDP whose line search, at each iteration of a solve, starts at the
 * step length that recent solves accepted at that iteration.
 *
 * In receding horizon the solves follow each other on close problems, and
 * Crocoddyl's line search tries its step lengths from 1 down every time: on
 * the free sphere the second iteration accepts 1/4 to 1/32, after 3 to 6
 * rollouts of the horizon. Here iteration i of a solve starts at the largest
 * step length accepted at iteration i over the last `window` solves, one
 * step of the list longer if the last of them accepted its first trial (the
 * start then grows back), and goes down the solver's list (`alphas`) from
 * there. A line search that cannot reject (the candidate is infeasible, as
 * the MPC's shifted warm start is: the first descent step is taken) keeps
 * the whole list and is not recorded. Without history the solver is
 * SolverBoxDDP.
 *
 * After a full step from an infeasible guess the iterate counts as
 * feasible at once, so that th_stop can end a solve after its first
 * iteration (in SolverBoxDDP it cannot: the flag follows one acceptance
 * late).
 *
 * With `early_rejection` on, a trial of a line search that can reject stops
 * its rollout at the first node where the cost summed so far already fails
 * Crocoddyl's acceptance test (cost - partial cost <= th_acceptstep times
 * the expected improvement): when every node's cost is nonnegative the full
 * sum can only be larger, so the trial would be rejected anyway, and the
 * iterates are the same as with the whole rollout, bit for bit (a rounded
 * sum of nonnegative terms does not decrease). The MPC's costs (weighted
 * squared residuals and forces) are. A stopped trial is reported to the
 * solve as a failed one (tryStep throws), so dV of a rejected last trial
 * is the previous trial's.
 */
class SolverBoxDDPRecentStep : public crocoddyl::SolverBoxDDP {
 public:
  explicit SolverBoxDDPRecentStep(
      std::shared_ptr<crocoddyl::ShootingProblem> problem,
      std::size_t window = 10);
  virtual ~SolverBoxDDPRecentStep() = default;

  /// Crocoddyl's solve; the line searches inside it may stop trials early.
  virtual bool solve(
      const std::vector<Eigen::VectorXd>& init_xs = crocoddyl::DEFAULT_VECTOR,
      const std::vector<Eigen::VectorXd>& init_us = crocoddyl::DEFAULT_VECTOR,
      const std::size_t maxiter = 100, const bool is_feasible = false,
      const double init_reg = NAN) override;
  /// Sets the iteration's step lengths, then Crocoddyl's search direction.
  virtual void computeDirection(const bool recalc = true) override;
  /// Records the iteration's accepted step length, then Crocoddyl's test.
  virtual double stoppingCriteria() override;
  /// SolverBoxDDP's forward pass, stopped where the trial is known to be
  /// rejected (with `early_rejection`, inside `solve`: the test needs the
  /// expected improvement of the running line search).
  virtual void forwardPass(const double steplength) override;

  /// The step length a line search at `iteration` starts at, from the
  /// solves so far (the first of `alphas` without history).
  double lineSearchStart(std::size_t iteration) const;
  /// The step lengths the last solve's line searches started at, one per
  /// iteration run.
  const std::vector<double>& get_starts() const { return starts_; }
  std::size_t get_window() const { return window_; }
  void set_window(std::size_t window);
  bool get_early_rejection() const { return early_rejection_; }
  /// Only valid for problems whose node costs are all nonnegative.
  void set_early_rejection(bool early_rejection) { early_rejection_ = early_rejection; }
  /// Running-node calcs the last solve's line searches skipped by stopping
  /// rejected trials early.
  std::size_t get_skipped_nodes() const { return skipped_nodes_; }
  /// Forgets the recorded step lengths.
  void reset();

 private:
  // Position in full_ of the start of a line search at this iteration.
  std::size_t startIndex(std::size_t iteration) const;
  // Whether alphas_ is still the tail of full_ this class set (not a list
  // the user assigned since).
  bool ownsAlphas() const;

  std::size_t window_;
  std::vector<double> full_;  //!< the solver's step lengths, longest first
  // Per iteration: positions in full_ of the accepted step lengths of the
  // recent solves (oldest first), and whether the last one was a first trial.
  std::vector<std::vector<std::size_t>> accepted_;
  std::vector<bool> first_trial_;
  std::vector<double> starts_;
  std::size_t offset_;  //!< position in full_ of the running search's first
  bool armijo_;         //!< the running search can reject (feasible start)
  std::size_t last_iter_;  //!< iteration whose list is set (retries reuse it)
  bool early_rejection_;
  bool in_solve_;  //!< forwardPass is a trial of solve's line search
  std::size_t skipped_nodes_;
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_SOLVER_BOX_DDP_RECENT_STEP_HPP_
