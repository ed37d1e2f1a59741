// BSD 3-Clause License.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/action-cqdc.hpp"
#include "action-calls.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

bp::list contacts(const ActionDataCQDC& d) {
  bp::list out;
  for (const ContactData& c : d.contacts) out.append(c);
  return out;
}

template <typename T>
bp::object copyOf(const T& value) {
  return bp::object(value);
}

// The contact parameters belong to the system: a model's own copy could
// silently disagree with it.
template <typename T>
void refuseParameter(ActionModelCQDC&, const T&, const char* name) {
  CQDC_THROW("Invalid argument: "
             << name << " is a parameter of the system, shared by every model "
             << "built on it: set model.system." << name << " instead");
}
void setStiffness(ActionModelCQDC& m, const VectorXd& v) {
  refuseParameter(m, v, "stiffness");
}
void setFriction(ActionModelCQDC& m, double v) {
  refuseParameter(m, v, "friction");
}
void setDetectionDistance(ActionModelCQDC& m, double v) {
  refuseParameter(m, v, "detection_distance");
}

// A Vector6d through VectorXd: eigenpy need not register the fixed size, and
// a wrong length gets a message naming the parameter.
VectorXd getObjectWrench(const ActionModelCQDC& m) { return m.get_object_wrench(); }
void setObjectWrench(ActionModelCQDC& m, const VectorXd& wrench) {
  if (wrench.size() != 6)
    CQDC_THROW("Invalid argument: object_wrench has wrong dimension (it is "
               << wrench.size() << ", it should be 6: [f; m] in world axes)");
  m.set_object_wrench(wrench);
}

// copy.deepcopy: also the cost sum is the copy's own (its cost items are
// shared, as in crocoddyl.CostModelSum's deepcopy); the system stays shared,
// being the one owner of the contact parameters.
bp::object deepcopyModel(const bp::object& self, bp::dict memo) {
  const ActionModelCQDC& m = bp::extract<const ActionModelCQDC&>(self);
  std::shared_ptr<ActionModelCQDC> copy = std::allocate_shared<ActionModelCQDC>(
      Eigen::aligned_allocator<ActionModelCQDC>(), m.get_system(),
      std::make_shared<crocoddyl::CostModelSum>(*m.get_costs()), m.get_h(),
      m.get_kappa());
  copy->get_solver() = m.get_solver();
  copy->set_force_weight(m.get_force_weight());
  copy->set_torque_weight(m.get_torque_weight());
  copy->set_torque_limit(m.get_torque_limit());
  copy->set_derivative_kappa(m.get_derivative_kappa());
  copy->set_coulomb_iterations(m.get_coulomb_iterations());
  copy->set_object_wrench(m.get_object_wrench());
  return finishDeepcopy(self, bp::object(copy), memo);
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
      .def(ActionCallsVisitor<ActionModelCQDC>(
          "Next configuration, contact forces and cost.",
          "Fx, Fu and cost derivatives at the point of the last calc."))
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
      .add_property("force_weight", &ActionModelCQDC::get_force_weight,
                    &ActionModelCQDC::set_force_weight,
                    "Weight w of the contact-force regularization 1/2 w "
                    "sum_i |f_i|^2 over the hand's pairs (the table's reaction "
                    "left out) in the running cost (default 0). Its "
                    "gradient is exact, its Hessian Gauss-Newton.")
      .add_property("torque_weight", &ActionModelCQDC::get_torque_weight,
                    &ActionModelCQDC::set_torque_weight,
                    "Weight w of the joint-torque penalty 1/2 w sum_j "
                    "(|tau_j| - torque_limit)_+^2 in the running cost, "
                    "tau = K_r (u - h v_r*) the planned joint torques "
                    "(default 0: none). Gauss-Newton Hessian.")
      .add_property("torque_limit", &ActionModelCQDC::get_torque_limit,
                    &ActionModelCQDC::set_torque_limit,
                    "Joint torque the penalty starts at [N m] (default inf).")
      .add_property("derivative_kappa", &ActionModelCQDC::get_derivative_kappa,
                    &ActionModelCQDC::set_derivative_kappa,
                    "Smoothing only where it helps: > 0, calcDiff "
                    "differentiates the step at this kappa with friction at "
                    "every active pair, while calc steps the model at kappa "
                    "and the system's friction distance; 0 (default): calc's "
                    "own step.")
      .add_property("coulomb_iterations",
                    &ActionModelCQDC::get_coulomb_iterations,
                    &ActionModelCQDC::set_coulomb_iterations,
                    "Coulomb's law where the convex relaxation has a boundary "
                    "layer: n > 0 re-solves the step n times with each "
                    "frictional pair's gap shifted by mu h |v_t| of the solve "
                    "before, so that at the fixed point a sliding pair "
                    "carries force only where it ends the step touching (a "
                    "local solution of the exact contact problem). calcDiff "
                    "then takes the velocity's derivatives from the convex "
                    "step (at derivative_kappa if set, else kappa), integrated "
                    "at calc's own step. 0 (default): the convex step.")
      .add_property("object_wrench", &getObjectWrench, &setObjectWrench,
                    "A constant wrench [f; m] on the object in world axes at "
                    "its joint's origin [N, N m] (default zero): a disturbance "
                    "the plant exerts and the model's contacts do not (offset-"
                    "free MPC). Its generalized force S' [R'f; R'm] enters the "
                    "step, with its derivative in the object's orientation.")
      .add_property("stiffness",
                    bp::make_function(&ActionModelCQDC::get_stiffness,
                                      bp::return_value_policy<
                                          bp::copy_const_reference>()),
                    &setStiffness,
                    "Joint impedance K_r, one per control: the system's "
                    "(read-only here, set system.stiffness).")
      .add_property("friction", &ActionModelCQDC::get_friction, &setFriction,
                    "Friction coefficient: the system's (read-only here, set "
                    "system.friction).")
      .add_property("detection_distance",
                    &ActionModelCQDC::get_detection_distance,
                    &setDetectionDistance,
                    "Pairs further apart are left out [m]: the system's "
                    "(read-only here, set system.detection_distance).")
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
          "barrier_predictor",
          +[](const ActionModelCQDC& m) { return m.get_solver().get_predictor(); },
          +[](ActionModelCQDC& m, bool p) { m.get_solver().set_predictor(p); },
          "A tangent step along the central path between the stages of the "
          "path following (default True): fewer Newton iterations, the same "
          "solution to the tolerance.")
      .add_property(
          "barrier_secant_springs",
          +[](const ActionModelCQDC& m) {
            return m.get_solver().get_secant_springs();
          },
          +[](ActionModelCQDC& m, bool s) { m.get_solver().set_secant_springs(s); },
          "Saturated joint springs take their secant curvature K / s in the "
          "path's stages before the last, Newton's K / s^3 in the last "
          "(default True: fewer Newton iterations than Newton's everywhere, "
          "docs/performance.md); the same solution to the tolerance.")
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
      .add_property("Q", &ActionModelCQDC::get_Q,
                    "Quadratic term blkdiag(M_o/h, h K_r), at the system's "
                    "current stiffness.")
      .def("__copy__", &copyModel<ActionModelCQDC>, bp::arg("self"),
           "A copy sharing the system and the costs (h, kappa and the solver "
           "settings are its own).")
      .def("__deepcopy__", &deepcopyModel, bp::args("self", "memo"),
           "A copy with its own cost sum, sharing the system (the owner of "
           "the contact parameters).")
      .def("copy", &copyModel<ActionModelCQDC>, bp::arg("self"),
           "Returns a copy of *this.")
      .def(bp::self_ns::str(bp::self_ns::self));

  bp::class_<ActionDataCQDC, bp::bases<crocoddyl::ActionDataAbstract>,
             std::shared_ptr<ActionDataCQDC>>(
      "ActionDataCQDC", "Data of ActionModelCQDC (all mutable state).",
      bp::init<ActionModelCQDC*>(
          bp::args("self", "model"))[bp::with_custodian_and_ward<1, 2>()])
      .add_property("contacts", &contacts,
                    "List of ContactData, one per contact pair (a copy).")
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
          "H", +[](const ActionDataCQDC& d) { return copyOf(d.solver.symmetricHessian()); },
          "Hessian of the barrier objective at v*.")
      .add_property(
          "joint_torque",
          +[](const ActionDataCQDC& d) { return copyOf(d.joint_torque); },
          "Planned joint torques K_r (u - h v_r*) of the last calc [N m]: "
          "the springs' torques, which the contact forces balance.")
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
          "relaxation",
          +[](const ActionDataCQDC& d) { return d.solver.relaxation; },
          "Depth [m] that the touching and penetrating contacts were allowed "
          "to keep beyond the step's non-penetration in the last calc: 0 "
          "unless no velocity separated them in one step (then the smallest "
          "of 0.1 mm 2^k that gives the step a strictly feasible velocity).")
      .add_property(
          "phase_iterations",
          +[](const ActionDataCQDC& d) { return d.solver.phase_iterations; },
          "Newton iterations of the last calc's phase-I start (0: the cheap "
          "starts sufficed).")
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
          "Why the last calc or calcDiff failed (empty if it succeeded). "
          "Recorded whether the call raised (outside a parallel region) or "
          "not (inside Crocoddyl's parallel loop, where an exception cannot "
          "cross OpenMP and the MPC reads this instead); a calcDiff after a "
          "failed calc keeps the calc's message.")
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
