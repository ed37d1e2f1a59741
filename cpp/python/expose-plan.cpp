// BSD 3-Clause License.
// The MPC's step in C++ and bulk reads of a solved problem: one call does
// what a Python loop over nodes and contacts would do one attribute at a
// time (each access crosses the binding and copies).
#include <algorithm>
#include <boost/python.hpp>
#include <cmath>
#include <crocoddyl/core/optctrl/shooting.hpp>
#include <crocoddyl/core/solver-base.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/action-cqdc.hpp"
#include "crocoddyl_cqdc/plan-interpolator.hpp"
#include "crocoddyl_cqdc/residual-configuration.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

MatrixXd stackRows(const std::vector<VectorXd>& rows, const char* what) {
  const Eigen::Index cols = rows.empty() ? 0 : rows.front().size();
  MatrixXd out(static_cast<Eigen::Index>(rows.size()), cols);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if (rows[k].size() != cols)
      CQDC_THROW("Invalid argument: solver_trajectory needs " << what
                 << " of one size, node " << k << " has " << rows[k].size());
    out.row(static_cast<Eigen::Index>(k)) = rows[k].transpose();
  }
  return out;
}

bp::tuple solverTrajectory(const crocoddyl::SolverAbstract& solver) {
  return bp::make_tuple(stackRows(solver.get_xs(), "states"),
                        stackRows(solver.get_us(), "inputs"), solver.get_cost(),
                        solver.get_iter());
}

// What the running nodes hold after the problem's last calc.
struct NodeContacts {
  bool consistent;  //!< every node's xnext is the next row of xs
  bp::list errors;  //!< (node, error) of the nodes that failed
  std::string terminal_error;
  MatrixXd forces;   //!< (N * P, 3), node-major
  MatrixXd lambdas;  //!< (N * P, 3)
  MatrixXd phi;      //!< (N, P)
};

NodeContacts readContacts(const crocoddyl::ShootingProblem& problem,
                          const MatrixXd& xs) {
  const auto& datas = problem.get_runningDatas();
  const std::size_t n = datas.size();
  std::vector<const ActionDataCQDC*> cqdc(n);
  for (std::size_t k = 0; k < n; ++k) {
    cqdc[k] = dynamic_cast<const ActionDataCQDC*>(datas[k].get());
    if (cqdc[k] == nullptr)
      CQDC_THROW("Invalid argument: running node " << k
                 << " is not an ActionModelCQDC");
  }
  const std::size_t pairs = n == 0 ? 0 : cqdc.front()->contacts.size();
  const Eigen::Index nx = n == 0 ? 0 : cqdc.front()->xnext.size();
  if (xs.rows() != static_cast<Eigen::Index>(n + 1) || xs.cols() != nx)
    CQDC_THROW("Invalid argument: xs is " << xs.rows() << " x " << xs.cols()
               << ", the problem needs " << n + 1 << " x " << nx);
  NodeContacts out;
  out.consistent = true;
  out.forces.resize(static_cast<Eigen::Index>(n * pairs), 3);
  out.lambdas.resize(static_cast<Eigen::Index>(n * pairs), 3);
  out.phi.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(pairs));
  for (std::size_t k = 0; k < n; ++k) {
    const ActionDataCQDC& d = *cqdc[k];
    if (d.contacts.size() != pairs || d.xnext.size() != nx)
      CQDC_THROW("Invalid argument: running node " << k
                 << " has another system than node 0");
    const Eigen::Index row = static_cast<Eigen::Index>(k);
    // Exact equality: a rejected line search leaves its last trial's nodes.
    out.consistent = out.consistent && d.xnext == xs.row(row + 1).transpose();
    if (!d.error.empty()) out.errors.append(bp::make_tuple(k, d.error));
    for (std::size_t i = 0; i < pairs; ++i) {
      const Eigen::Index r = static_cast<Eigen::Index>(k * pairs + i);
      out.forces.row(r) = d.contacts[i].force.transpose();
      out.lambdas.row(r) = d.contacts[i].lambda.transpose();
      out.phi(row, static_cast<Eigen::Index>(i)) = d.contacts[i].phi;
    }
  }
  const auto* terminal =
      dynamic_cast<const ActionDataCQDC*>(problem.get_terminalData().get());
  out.terminal_error = terminal != nullptr ? terminal->error : std::string();
  return out;
}

bp::tuple problemContacts(const crocoddyl::ShootingProblem& problem,
                          const MatrixXd& xs) {
  const NodeContacts c = readContacts(problem, xs);
  return bp::make_tuple(c.consistent, c.errors, c.terminal_error, c.forces,
                        c.lambdas, c.phi);
}

void setReferences(const bp::list& residuals,
                   const MatrixXd& references) {
  const long n = bp::len(residuals);
  if (references.rows() != n)
    CQDC_THROW("Invalid argument: " << references.rows()
               << " rows of references for " << n << " residuals");
  for (long k = 0; k < n; ++k) {
    ResidualModelConfiguration& residual =
        bp::extract<ResidualModelConfiguration&>(residuals[k]);
    // set_reference checks the size and the configuration.
    residual.set_reference(references.row(k).transpose());
  }
}

MatrixXd shiftRows(const MatrixXd& rows, const double shift) {
  // Row i of the result is rows at position i + shift, linear between rows,
  // zero past the last one (as if followed by a zero row).
  if (!(shift >= 0.) || !std::isfinite(shift))
    CQDC_THROW("Invalid argument: the shift must be finite and non-negative, got "
               << shift);
  const Eigen::Index n = rows.rows();
  MatrixXd out(n, rows.cols());
  for (Eigen::Index i = 0; i < n; ++i) {
    const double position = static_cast<double>(i) + shift;
    const double floor = std::floor(position);
    const double fraction = position - floor;
    const Eigen::Index first =
        floor >= static_cast<double>(n) ? n : static_cast<Eigen::Index>(floor);
    const Eigen::Index second = std::min(first + 1, n);
    out.row(i).setZero();
    if (first < n) out.row(i) = (1. - fraction) * rows.row(first);
    if (second < n) out.row(i) += fraction * rows.row(second);
  }
  return out;
}

bp::tuple solveStep(crocoddyl::SolverAbstract& solver, const bp::list& residuals,
                    const MatrixXd& references, const VectorXd& x0,
                    const bp::object& previous_us, const double shift,
                    const bp::object& previous_plan, const int iterations,
                    const double regularization, const VectorXd& times,
                    const PlanInterpolator& interpolation) {
  crocoddyl::ShootingProblem& problem = *solver.get_problem();
  const Eigen::Index n = static_cast<Eigen::Index>(problem.get_T());
  const Eigen::Index nx = static_cast<Eigen::Index>(problem.get_nx());
  if (iterations < 1)
    CQDC_THROW("Invalid argument: iterations must be at least 1, got " << iterations);
  if (n == 0)
    CQDC_THROW("Invalid argument: the problem has no running node (horizon 0)");
  const Eigen::Index nu =
      static_cast<Eigen::Index>(problem.get_runningModels()[0]->get_nu());
  if (times.size() != n + 1)
    CQDC_THROW("Invalid argument: " << times.size() << " times for "
               << n + 1 << " knots");
  // The warm start: the previous inputs shifted by the elapsed steps (zeros
  // at a cold start), and the previous plan's configurations at the knots
  // (multiple shooting) or, without a plan, the rollout of the inputs.
  const MatrixXd us = previous_us.is_none()
                          ? MatrixXd::Zero(n, nu)
                          : shiftRows(bp::extract<MatrixXd>(previous_us)(), shift);
  if (us.rows() != n || us.cols() != nu)
    CQDC_THROW("Invalid argument: us is " << us.rows() << " x " << us.cols()
               << ", the problem needs " << n << " x " << nu);
  setReferences(residuals, references);
  problem.set_x0(x0);  // checks the size
  std::vector<VectorXd> init_us(static_cast<std::size_t>(n));
  std::vector<VectorXd> init_xs(static_cast<std::size_t>(n + 1));
  for (Eigen::Index k = 0; k < n; ++k)
    init_us[static_cast<std::size_t>(k)] = us.row(k).transpose();
  bool feasible = previous_plan.is_none();
  if (feasible) {
    problem.rollout(init_us, init_xs);
  } else {
    const PlanInterpolator& plan = bp::extract<const PlanInterpolator&>(previous_plan);
    const MatrixXd rows = plan.configurations(times.tail(n));
    if (rows.cols() != nx)
      CQDC_THROW("Invalid argument: the guess is " << rows.rows() << " x "
                 << rows.cols() << ", the problem needs " << n << " x " << nx
                 << " (nodes 1 .. N)");
    init_xs[0] = x0;
    for (Eigen::Index k = 0; k < n; ++k)
      init_xs[static_cast<std::size_t>(k + 1)] = rows.row(k).transpose();
  }
  // A solve that stops on th_stop returns true with iter the index of its
  // last iteration; one that runs out returns false with iter = maxiter.
  const bool stopped = solver.solve(init_xs, init_us,
                                    static_cast<std::size_t>(iterations),
                                    feasible, regularization);
  const std::size_t done = solver.get_iter() + (stopped ? 1 : 0);
  MatrixXd X = stackRows(solver.get_xs(), "states");
  MatrixXd U = stackRows(solver.get_us(), "inputs");
  double cost = solver.get_cost();
  NodeContacts c = readContacts(problem, X);
  // A rejected line search leaves the datas of its last trial (and a
  // multiple-shooting guess, gaps in xs): the plan is then the rollout of us.
  if (!c.consistent) {
    problem.rollout(solver.get_us(), init_xs);
    cost = problem.calc(init_xs, solver.get_us());
    X = stackRows(init_xs, "states");
    c = readContacts(problem, X);
  }
  // The interpolator takes one row of forces per step (P x 3 flattened).
  const Eigen::Index pairs = c.forces.rows() / n;
  MatrixXd steps(n, 3 * pairs);
  for (Eigen::Index k = 0; k < n; ++k)
    for (Eigen::Index i = 0; i < pairs; ++i)
      steps.block<1, 3>(k, 3 * i) = c.forces.row(k * pairs + i);
  return bp::make_tuple(X, U, cost, done, c.errors, c.terminal_error,
                        c.forces, c.lambdas, c.phi,
                        interpolation.replan(times, X, steps));
}

}  // namespace

void exposePlan() {
  bp::def("solver_trajectory", &solverTrajectory, bp::arg("solver"),
          "(xs, us, cost, iter) of a solver, xs and us stacked as arrays "
          "(N + 1, nx) and (N, nu): one copy instead of a list of arrays.");
  bp::def("problem_contacts", &problemContacts, bp::args("problem", "xs"),
          "What the running nodes of a problem of ActionModelCQDC hold after "
          "its last calc, in one call: (consistent, [(node, error)], "
          "terminal error, forces (N * P, 3), lambdas (N * P, 3), phi (N, P)) "
          "for P contact pairs, rows node-major; consistent: every node's "
          "xnext is the next row of xs ((N + 1, nx), the trajectory they "
          "were evaluated along).");
  bp::def("solve_step", &solveStep,
          bp::args("solver", "residuals", "references", "x0", "previous_us",
                   "shift", "previous_plan", "iterations", "regularization",
                   "times", "interpolation"),
          "One MPC step in C++: writes references (N + 1 rows, one per "
          "residual) and x0 into the solver's problem, solves from the inputs "
          "shift_rows(previous_us, shift) (zeros if previous_us is None) and "
          "the states [x0, previous_plan.configurations(times[1:])] (a "
          "multiple-shooting start from the previous plan's interpolator) or, "
          "if previous_plan is None, their rollout, "
          "and reads the plan: (xs, us, cost, iterations, [(node, error)], "
          "terminal error, forces, lambdas, phi) as problem_contacts, and the "
          "plan's interpolator at times (N + 1), interpolation.replan's. If "
          "the nodes hold a rejected trial, the plan is the rollout of us, "
          "evaluated again.");
  bp::def("shift_rows", &shiftRows, bp::args("rows", "shift"),
          "Rows (N, m) read at positions i + shift (shift >= 0): linear "
          "between rows, zero past the last one (a horizon's inputs shifted "
          "by the elapsed steps).");
}

}  // namespace python
}  // namespace cqdc
