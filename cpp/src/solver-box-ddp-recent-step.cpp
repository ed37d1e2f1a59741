// BSD 3-Clause License.
#include "crocoddyl_cqdc/solver-box-ddp-recent-step.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cqdc {

SolverBoxDDPRecentStep::SolverBoxDDPRecentStep(
    std::shared_ptr<crocoddyl::ShootingProblem> problem, const std::size_t window)
    : crocoddyl::SolverBoxDDP(problem),
      window_(1),
      full_(alphas_),
      offset_(0),
      armijo_(false),
      last_iter_(std::numeric_limits<std::size_t>::max()),
      early_rejection_(false),
      in_solve_(false),
      skipped_nodes_(0) {
  set_window(window);
}

void SolverBoxDDPRecentStep::set_window(const std::size_t window) {
  if (window < 1)
    CQDC_THROW("Invalid argument: the window must hold at least one solve, got "
               << window);
  window_ = window;
  for (std::vector<std::size_t>& recent : accepted_)
    if (recent.size() > window_)
      recent.erase(recent.begin(), recent.end() - static_cast<long>(window_));
}

void SolverBoxDDPRecentStep::reset() {
  accepted_.clear();
  first_trial_.clear();
}

std::size_t SolverBoxDDPRecentStep::startIndex(const std::size_t iteration) const {
  if (iteration >= accepted_.size() || accepted_[iteration].empty()) return 0;
  const std::vector<std::size_t>& recent = accepted_[iteration];
  const std::size_t longest = *std::min_element(recent.begin(), recent.end());
  // A first trial accepted last time may pass longer: one step back up.
  if (first_trial_[iteration]) {
    const std::size_t last = recent.back();
    return std::min(longest, last > 0 ? last - 1 : 0);
  }
  return longest;
}

bool SolverBoxDDPRecentStep::ownsAlphas() const {
  return alphas_.size() + offset_ == full_.size() &&
         std::equal(alphas_.begin(), alphas_.end(),
                    full_.begin() + static_cast<long>(offset_));
}

double SolverBoxDDPRecentStep::lineSearchStart(const std::size_t iteration) const {
  // A list set by the user since the last search replaces the history.
  if (!ownsAlphas()) return alphas_.empty() ? 1. : alphas_.front();
  return full_[std::min(startIndex(iteration), full_.size() - 1)];
}

bool SolverBoxDDPRecentStep::solve(const std::vector<Eigen::VectorXd>& init_xs,
                                   const std::vector<Eigen::VectorXd>& init_us,
                                   const std::size_t maxiter, const bool is_feasible,
                                   const double init_reg) {
  // Outside solve (a user's forwardPass or tryStep) d_ and cost_ may be stale.
  struct Flag {
    bool& on;
    explicit Flag(bool& flag) : on(flag) { on = true; }
    ~Flag() { on = false; }
  } flag(in_solve_);
  skipped_nodes_ = 0;
  return crocoddyl::SolverBoxDDP::solve(init_xs, init_us, maxiter, is_feasible, init_reg);
}

void SolverBoxDDPRecentStep::computeDirection(const bool recalc) {
  // Once per iteration: a retry after a failed direction (recalc false, the
  // same iteration) keeps the list; a new solve starts with recalc true.
  if (iter_ != last_iter_ || (iter_ == 0 && recalc)) {
    // The user's set_alphas since the last search: a new list, no history.
    if (!ownsAlphas()) {
      full_ = alphas_;
      offset_ = 0;
      reset();
    }
    if (iter_ == 0) starts_.clear();
    armijo_ = is_feasible_;
    offset_ = armijo_ ? std::min(startIndex(iter_), full_.size() - 1) : 0;
    alphas_.assign(full_.begin() + static_cast<long>(offset_), full_.end());
    if (starts_.size() == iter_) starts_.push_back(alphas_.front());
    last_iter_ = iter_;
  }
  crocoddyl::SolverBoxDDP::computeDirection(recalc);
}

double SolverBoxDDPRecentStep::stoppingCriteria() {
  if (armijo_ && last_iter_ == iter_) {
    // steplength_ is the accepted trial, or the last one if none passed.
    const std::size_t position = static_cast<std::size_t>(
        std::find(alphas_.begin(), alphas_.end(), steplength_) - alphas_.begin());
    if (position < alphas_.size()) {
      if (accepted_.size() <= iter_) {
        accepted_.resize(iter_ + 1);
        first_trial_.resize(iter_ + 1, false);
      }
      std::vector<std::size_t>& recent = accepted_[iter_];
      recent.push_back(offset_ + position);
      if (recent.size() > window_) recent.erase(recent.begin());
      first_trial_[iter_] = position == 0;
    }
  }
  // The next iteration (or the next solve) sets its own list.
  last_iter_ = std::numeric_limits<std::size_t>::max();
  // A full step from an infeasible guess closes its gaps (the nonlinear
  // rollout): the iterate is feasible now, so th_stop may end the solve
  // here. Crocoddyl updates was_feasible_ only at the next acceptance, which
  // kept th_stop from acting after the MPC's first iteration.
  was_feasible_ = is_feasible_;
  return crocoddyl::SolverBoxDDP::stoppingCriteria();
}

void SolverBoxDDPRecentStep::forwardPass(const double steplength) {
  // Crocoddyl's acceptance test (SolverDDP::solve) rejects a trial iff
  // dVexp < 0, or the search can reject (a feasible candidate, a gradient
  // above th_grad) and dV <= th_acceptstep dVexp.
  const bool can_reject = is_feasible_ && std::abs(d_[0]) >= th_grad_;
  if (!early_rejection_ || !in_solve_ || !can_reject || steplength > 1. ||
      steplength < 0.) {
    crocoddyl::SolverBoxDDP::forwardPass(steplength);  // also checks steplength
    return;
  }
  const std::size_t T = problem_->get_T();
  // The same expression as the solve's, so that the test agrees bit for bit.
  const double dVexp = steplength * (d_[0] + 0.5 * steplength * d_[1]);
  if (dVexp < 0.) {
    skipped_nodes_ += T;
    CQDC_THROW("line search: the trial's expected improvement is negative");
  }
  const double threshold = th_acceptstep_ * dVexp;
  // SolverBoxDDP::forwardPass (a feasible candidate), with the test per node.
  cost_try_ = 0.;
  xnext_ = problem_->get_x0();
  const auto& models = problem_->get_runningModels();
  const auto& datas = problem_->get_runningDatas();
  for (std::size_t t = 0; t < T; ++t) {
    const std::shared_ptr<crocoddyl::ActionModelAbstract>& m = models[t];
    const std::shared_ptr<crocoddyl::ActionDataAbstract>& d = datas[t];
    xs_try_[t] = xnext_;
    m->get_state()->diff(xs_[t], xs_try_[t], dx_[t]);
    if (m->get_nu() != 0) {
      us_try_[t].noalias() = us_[t] - k_[t] * steplength - K_[t] * dx_[t];
      if (m->get_has_control_limits())
        us_try_[t] = us_try_[t].cwiseMax(m->get_u_lb()).cwiseMin(m->get_u_ub());
      m->calc(d, xs_try_[t], us_try_[t]);
    } else {
      m->calc(d, xs_try_[t]);
    }
    xnext_ = d->xnext;
    cost_try_ += d->cost;
    if (crocoddyl::raiseIfNaN(cost_try_) ||
        crocoddyl::raiseIfNaN(xnext_.lpNorm<Eigen::Infinity>()))
      CQDC_THROW("forward_error");
    if (cost_ - cost_try_ <= threshold) {
      skipped_nodes_ += T - 1 - t;
      CQDC_THROW("line search: the trial is rejected at node " << t);
    }
  }
  const std::shared_ptr<crocoddyl::ActionModelAbstract>& m = problem_->get_terminalModel();
  const std::shared_ptr<crocoddyl::ActionDataAbstract>& d = problem_->get_terminalData();
  xs_try_.back() = xnext_;
  m->calc(d, xs_try_.back());
  cost_try_ += d->cost;
  if (crocoddyl::raiseIfNaN(cost_try_)) CQDC_THROW("forward_error");
}

}  // namespace cqdc
