// BSD 3-Clause License.
#include <boost/python.hpp>
#include <crocoddyl/core/optctrl/shooting.hpp>

#include "crocoddyl_cqdc/solver-box-ddp-recent-step.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

void exposeSolver() {
  bp::class_<SolverBoxDDPRecentStep, bp::bases<crocoddyl::SolverBoxDDP>,
             std::shared_ptr<SolverBoxDDPRecentStep>, boost::noncopyable>(
      "SolverBoxDDPRecentStep",
      "SolverBoxDDP whose line search, at each iteration of a solve, starts "
      "at the step length recent solves accepted at that iteration: the "
      "largest over the last `window` solves, one step of `alphas` longer if "
      "the last of them took its first trial. A search that cannot reject "
      "(an infeasible candidate, e.g. the MPC's shifted warm start) keeps the "
      "whole list and is not recorded; without history it is SolverBoxDDP. "
      "`alphas` holds the list of the running (or last) line search; "
      "assigning it sets the whole list and forgets the history.",
      bp::init<std::shared_ptr<crocoddyl::ShootingProblem>, bp::optional<std::size_t>>(
          bp::args("self", "problem", "window")))
      .def("line_search_start", &SolverBoxDDPRecentStep::lineSearchStart,
           bp::args("self", "iteration"),
           "The step length a line search at this iteration starts at, from "
           "the solves so far.")
      .add_property(
          "starts",
          +[](const SolverBoxDDPRecentStep& s) {
            bp::list out;
            for (const double a : s.get_starts()) out.append(a);
            return out;
          },
          "Step lengths the last solve's line searches started at, one per "
          "iteration.")
      .add_property("window", &SolverBoxDDPRecentStep::get_window,
                    &SolverBoxDDPRecentStep::set_window,
                    "Number of recent solves whose step lengths are kept.")
      .add_property("early_rejection", &SolverBoxDDPRecentStep::get_early_rejection,
                    &SolverBoxDDPRecentStep::set_early_rejection,
                    "Stop a line-search trial's rollout at the first node where "
                    "the cost summed so far already fails the acceptance test "
                    "(the same iterates as the whole rollout, bit for bit, when "
                    "every node's cost is nonnegative; off by default).")
      .add_property("skipped_nodes", &SolverBoxDDPRecentStep::get_skipped_nodes,
                    "Running-node calcs the last solve's line searches skipped "
                    "with early_rejection.")
      .def("reset", &SolverBoxDDPRecentStep::reset, bp::arg("self"),
           "Forget the recorded step lengths.");
}

}  // namespace python
}  // namespace cqdc
