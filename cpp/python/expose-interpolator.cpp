// BSD 3-Clause License.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/plan-interpolator.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

typedef Eigen::Matrix<long, Eigen::Dynamic, 1> VectorXl;

PlanInterpolator::Method parseMethod(const std::string& method) {
  if (method == "linear") return PlanInterpolator::Method::Linear;
  if (method == "cubic") return PlanInterpolator::Method::Cubic;
  CQDC_THROW("Invalid argument: method must be 'linear' or 'cubic', got '"
             << method << "'");
}

std::shared_ptr<PlanInterpolator> makeInterpolator(
    const bp::object& model_object, const VectorXl& hand_q,
    const VectorXd& times, const MatrixXd& xs, const MatrixXd& forces,
    const std::string& method) {
  std::vector<int> hand(static_cast<std::size_t>(hand_q.size()));
  for (Eigen::Index k = 0; k < hand_q.size(); ++k)
    hand[static_cast<std::size_t>(k)] = static_cast<int>(hand_q(k));
  const pinocchio::Model& model =
      bp::extract<const pinocchio::Model&>(model_object);
  // A shared pointer to the Python model's C++ object that keeps the Python
  // object alive (interpolators are made and dropped with the GIL held).
  std::shared_ptr<const pinocchio::Model> shared(
      &model, [owner = model_object](const pinocchio::Model*) {});
  return std::make_shared<PlanInterpolator>(shared, hand, times, xs, forces,
                                            parseMethod(method));
}

bp::tuple segment(const PlanInterpolator& p, const double t) {
  const auto [i, s] = p.segment(t);
  return bp::make_tuple(static_cast<long>(i), s);
}

bp::tuple sample(const PlanInterpolator& p, const VectorXd& times) {
  MatrixXd positions, velocities, forces;
  p.sample(times, positions, velocities, forces);
  return bp::make_tuple(positions, velocities, forces);
}

bp::list handIndices(const PlanInterpolator& p) {
  bp::list out;
  for (const int k : p.get_hand_q()) out.append(k);
  return out;
}

std::string method(const PlanInterpolator& p) {
  return p.get_method() == PlanInterpolator::Method::Linear ? "linear"
                                                            : "cubic";
}

}  // namespace

void exposeInterpolator() {
  bp::class_<PlanInterpolator, std::shared_ptr<PlanInterpolator>>(
      "PlanInterpolator",
      "An MPC plan between its knots (knots xs (N + 1, nq) at increasing "
      "times, N steps of contact forces, one flattened row each): the "
      "configuration on Pinocchio's geodesic, the hand joints linear or "
      "cubic (C1 Hermite), the forces piecewise linear; times are clamped to "
      "the plan. It keeps the model alive.",
      bp::no_init)
      .def("__init__",
           bp::make_constructor(
               &makeInterpolator, bp::default_call_policies(),
               bp::args("model", "hand_q", "times", "xs", "forces",
                        "method")))
      .def("segment", &segment, bp::args("self", "t"),
           "(i, s): the segment holding t (clamped) and the fraction elapsed.")
      .def("q", &PlanInterpolator::configuration, bp::args("self", "t"),
           "The full configuration at t.")
      .def("configurations", &PlanInterpolator::configurations,
           bp::args("self", "times"), "q at each of times, stacked (T, nq).")
      .def("joint_positions", &PlanInterpolator::jointPositions,
           bp::args("self", "t"), "Hand joint positions at t.")
      .def("joint_velocities", &PlanInterpolator::jointVelocities,
           bp::args("self", "t"),
           "Hand joint velocities at t [rad/s]; with the linear method, at a "
           "knot, those of the step that starts there.")
      .def("flat_forces", &PlanInterpolator::forces, bp::args("self", "t"),
           "Contact forces at t, flattened as a row of the plan's forces.")
      .def("flat_sample", &sample, bp::args("self", "times"),
           "(positions (T, nh), velocities (T, nh), flattened forces) at "
           "each of times.")
      .def("replan", &PlanInterpolator::replan,
           bp::args("self", "times", "xs", "forces"),
           "The interpolator of another plan on the same model, hand joints "
           "and method.")
      .add_property("times",
                    bp::make_function(&PlanInterpolator::get_times,
                                      bp::return_value_policy<bp::copy_const_reference>()))
      .add_property("xs", &PlanInterpolator::get_xs, "The knots, one row each.")
      .add_property("step_forces", &PlanInterpolator::get_step_forces,
                    "The plan's forces, one flattened row per step.")
      .add_property("model",
                    bp::make_function(&PlanInterpolator::get_model,
                                      bp::return_internal_reference<>()))
      .add_property("hand_q", &handIndices, "The hand joints' columns of xs.")
      .add_property("method", &method);
}

}  // namespace python
}  // namespace cqdc
