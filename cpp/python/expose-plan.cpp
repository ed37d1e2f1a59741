// BSD 3-Clause License.
// Bulk reads of a solved problem for the MPC: one call returns what a
// Python loop over nodes and contacts would fetch one attribute at a time
// (each access crosses the binding and copies).
#include <boost/python.hpp>
#include <crocoddyl/core/optctrl/shooting.hpp>
#include <crocoddyl/core/solver-base.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/action-cqdc.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

bp::tuple solverTrajectory(const crocoddyl::SolverAbstract& solver) {
  const std::vector<VectorXd>& xs = solver.get_xs();
  const std::vector<VectorXd>& us = solver.get_us();
  const Eigen::Index nx = xs.empty() ? 0 : xs.front().size();
  const Eigen::Index nu = us.empty() ? 0 : us.front().size();
  MatrixXd X(static_cast<Eigen::Index>(xs.size()), nx);
  MatrixXd U(static_cast<Eigen::Index>(us.size()), nu);
  for (std::size_t k = 0; k < xs.size(); ++k)
    X.row(static_cast<Eigen::Index>(k)) = xs[k].transpose();
  for (std::size_t k = 0; k < us.size(); ++k) {
    if (us[k].size() != nu)
      CQDC_THROW("Invalid argument: solver_trajectory needs inputs of one "
                 "size, node " << k << " has " << us[k].size());
    U.row(static_cast<Eigen::Index>(k)) = us[k].transpose();
  }
  return bp::make_tuple(X, U, solver.get_cost(), solver.get_iter());
}

bp::tuple problemContacts(const crocoddyl::ShootingProblem& problem,
                          const Eigen::Ref<const MatrixXd>& xs) {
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
  bool consistent = true;
  MatrixXd forces(static_cast<Eigen::Index>(n * pairs), 3);
  MatrixXd lambdas(static_cast<Eigen::Index>(n * pairs), 3);
  MatrixXd phi(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(pairs));
  bp::list errors;
  for (std::size_t k = 0; k < n; ++k) {
    const ActionDataCQDC& d = *cqdc[k];
    if (d.contacts.size() != pairs || d.xnext.size() != nx)
      CQDC_THROW("Invalid argument: running node " << k
                 << " has another system than node 0");
    const Eigen::Index row = static_cast<Eigen::Index>(k);
    // Exact equality: a rejected line search leaves its last trial's nodes.
    consistent = consistent && d.xnext == xs.row(row + 1).transpose();
    if (!d.error.empty()) errors.append(bp::make_tuple(k, d.error));
    for (std::size_t i = 0; i < pairs; ++i) {
      const Eigen::Index r = static_cast<Eigen::Index>(k * pairs + i);
      forces.row(r) = d.contacts[i].force.transpose();
      lambdas.row(r) = d.contacts[i].lambda.transpose();
      phi(row, static_cast<Eigen::Index>(i)) = d.contacts[i].phi;
    }
  }
  const auto* terminal =
      dynamic_cast<const ActionDataCQDC*>(problem.get_terminalData().get());
  const std::string terminal_error =
      terminal != nullptr ? terminal->error : std::string();
  return bp::make_tuple(consistent, errors, terminal_error, forces, lambdas,
                        phi);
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
}

}  // namespace python
}  // namespace cqdc
