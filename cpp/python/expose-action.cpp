// BSD 3-Clause License.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/action-cqdc.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

typedef std::shared_ptr<crocoddyl::ActionDataAbstract> DataPtr;

void calc(ActionModelCQDC& m, const DataPtr& d, const VectorXd& x,
          const VectorXd& u) {
  m.calc(d, x, u);
}
void calcTerminal(ActionModelCQDC& m, const DataPtr& d, const VectorXd& x) {
  m.calc(d, x);
}
void calcDiff(ActionModelCQDC& m, const DataPtr& d, const VectorXd& x,
              const VectorXd& u) {
  m.calcDiff(d, x, u);
}
void calcDiffTerminal(ActionModelCQDC& m, const DataPtr& d,
                      const VectorXd& x) {
  m.calcDiff(d, x);
}

bp::list contacts(const ActionDataCQDC& d) {
  bp::list out;
  for (const ContactPoint& c : d.contacts) out.append(c);
  return out;
}

template <typename T>
bp::object copyOf(const T& value) {
  return bp::object(value);
}

}  // namespace

void exposeAction() {
  bp::class_<ActionModelCQDC, bp::bases<crocoddyl::ActionModelAbstract>,
             std::shared_ptr<ActionModelCQDC>>(
      "ActionModelCQDC",
      "One step of the convex quasi-dynamic differentiable contact model "
      "(CQDC), smoothed by a log barrier of weight 1/kappa.\n\n"
      "x = q, u = commanded displacement of the hand joints over one step. "
      "calc() solves the barrier problem by Newton's method and integrates "
      "q+ = q (+) h v*; calcDiff() gives Fx, Fu by the implicit function "
      "theorem and the Gauss-Newton derivatives of the costs.\n\n"
      ":param system: QuasiDynamicSystem\n"
      ":param costs: crocoddyl.CostModelSum over system.state, nu = "
      "system.nu\n"
      ":param h: time step [s]\n"
      ":param kappa: barrier parameter (larger: closer to hard contact)",
      bp::init<std::shared_ptr<QuasiDynamicSystem>,
               std::shared_ptr<crocoddyl::CostModelSum>, double, double>(
          (bp::arg("self"), bp::arg("system"), bp::arg("costs"),
           bp::arg("h") = 0.1, bp::arg("kappa") = 100.)))
      .def("calc", &calc, bp::args("self", "data", "x", "u"),
           "Next configuration, contact forces and cost.")
      .def("calc", &calcTerminal, bp::args("self", "data", "x"),
           "Terminal cost (xnext = x).")
      .def("calcDiff", &calcDiff, bp::args("self", "data", "x", "u"),
           "Fx, Fu and cost derivatives at the point of the last calc.")
      .def("calcDiff", &calcDiffTerminal, bp::args("self", "data", "x"),
           "Terminal cost derivatives.")
      .def("createData", &ActionModelCQDC::createData, bp::arg("self"),
           "Create the data of this model.")
      .add_property("system",
                    bp::make_function(&ActionModelCQDC::get_system,
                                      bp::return_value_policy<
                                          bp::return_by_value>()))
      .add_property("costs",
                    bp::make_function(&ActionModelCQDC::get_costs,
                                      bp::return_value_policy<
                                          bp::return_by_value>()),
                    "Cost model sum.")
      .add_property("h", &ActionModelCQDC::get_h, &ActionModelCQDC::set_h,
                    "Time step [s].")
      .add_property("kappa", &ActionModelCQDC::get_kappa,
                    &ActionModelCQDC::set_kappa, "Barrier parameter.")
      .add_property("stiffness",
                    bp::make_function(&ActionModelCQDC::get_stiffness,
                                      bp::return_value_policy<
                                          bp::copy_const_reference>()),
                    &ActionModelCQDC::set_stiffness,
                    "Joint impedance K_r, one per control.")
      .add_property("friction", &ActionModelCQDC::get_friction,
                    &ActionModelCQDC::set_friction, "Friction coefficient.")
      .add_property("detection_distance",
                    &ActionModelCQDC::get_detection_distance,
                    &ActionModelCQDC::set_detection_distance,
                    "Pairs further apart are left out [m].")
      .add_property(
          "barrier_tolerance",
          +[](const ActionModelCQDC& m) {
            return m.get_solver().get_tolerance();
          },
          +[](ActionModelCQDC& m, double t) { m.get_solver().set_tolerance(t); },
          "Tolerance on the squared Newton decrement.")
      .add_property(
          "barrier_max_iterations",
          +[](const ActionModelCQDC& m) {
            return m.get_solver().get_max_iterations();
          },
          +[](ActionModelCQDC& m, int n) {
            m.get_solver().set_max_iterations(n);
          },
          "Newton iterations allowed per step.")
      .add_property(
          "barrier_direct_iterations",
          +[](const ActionModelCQDC& m) {
            return m.get_solver().get_direct_iterations();
          },
          +[](ActionModelCQDC& m, int n) {
            m.get_solver().set_direct_iterations(n);
          },
          "Newton iterations tried at kappa itself before path following "
          "(default 0: path following only).")
      .add_property(
          "barrier_path",
          +[](const ActionModelCQDC& m) {
            return bp::make_tuple(m.get_solver().get_path_start(),
                                  m.get_solver().get_path_growth());
          },
          +[](ActionModelCQDC& m, const bp::tuple& p) {
            m.get_solver().set_path(bp::extract<double>(p[0]),
                                    bp::extract<double>(p[1]));
          },
          "(kappa_start, growth): path following starts at min(kappa, "
          "kappa_start) and reaches kappa in equal ratios of at most growth.")
      .add_property("Q",
                    bp::make_function(&ActionModelCQDC::get_Q,
                                      bp::return_value_policy<
                                          bp::copy_const_reference>()),
                    "Quadratic term blkdiag(M_o/h, h K_r).")
      .def(bp::self_ns::str(bp::self_ns::self));

  bp::class_<ActionDataCQDC, bp::bases<crocoddyl::ActionDataAbstract>,
             std::shared_ptr<ActionDataCQDC>>(
      "ActionDataCQDC", "Data of ActionModelCQDC (all mutable state).",
      bp::init<ActionModelCQDC*>(
          bp::args("self", "model"))[bp::with_custodian_and_ward<1, 2>()])
      .add_property("contacts", &contacts,
                    "List of ContactPoint, one per contact pair (a copy).")
      .add_property(
          "v", +[](const ActionDataCQDC& d) { return copyOf(d.solver.v); },
          "Solution v* = dq / h.")
      .add_property(
          "dq", +[](const ActionDataCQDC& d) { return copyOf(d.dq); },
          "Displacement h v* (tangent).")
      .add_property(
          "b", +[](const ActionDataCQDC& d) { return copyOf(d.b); },
          "Linear term b = -[tau_o; K_r u].")
      .add_property(
          "H", +[](const ActionDataCQDC& d) { return copyOf(d.solver.H); },
          "Hessian of the barrier objective at v*.")
      .add_property(
          "dv_dq", +[](const ActionDataCQDC& d) { return copyOf(d.dv_dq); },
          "dv*/dq (after calcDiff).")
      .add_property(
          "dv_du", +[](const ActionDataCQDC& d) { return copyOf(d.dv_du); },
          "dv*/du (after calcDiff).")
      .add_property(
          "iterations",
          +[](const ActionDataCQDC& d) { return d.solver.iterations; },
          "Newton iterations of the last calc.")
      .add_property(
          "decrement",
          +[](const ActionDataCQDC& d) { return d.solver.decrement; },
          "Squared Newton decrement at exit.")
      .add_property(
          "barrier_status",
          +[](const ActionDataCQDC& d) {
            return std::string(toString(d.solver.status));
          },
          "converged, max_iterations, line_search_failed or infeasible.")
      .add_property(
          "error", +[](const ActionDataCQDC& d) { return d.error; },
          "Why the last calc failed inside a parallel region (empty if it "
          "did not).")
      .add_property("pinocchio",
                    bp::make_getter(&ActionDataCQDC::pinocchio,
                                    bp::return_internal_reference<>()),
                    "Pinocchio data at x.")
      .add_property("costs",
                    bp::make_getter(&ActionDataCQDC::costs,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Cost data sum.");
}

}  // namespace python
}  // namespace cqdc
