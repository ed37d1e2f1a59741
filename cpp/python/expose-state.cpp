// BSD 3-Clause License.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>

#include "crocoddyl_cqdc/state-configuration.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

crocoddyl::Jcomponent toComponent(const std::string& which) {
  if (which == "both") return crocoddyl::both;
  if (which == "first") return crocoddyl::first;
  if (which == "second") return crocoddyl::second;
  CQDC_THROW("Invalid argument: firstsecond must be 'both', 'first' or "
             "'second', got '"
             << which << "'");
}

// The values a Python caller gives are checked here, not in the state (the
// solver's states come from integrate): NaN, or a quaternion off the unit
// sphere, came out as NaN or as another rotation, silently. Sizes are
// checked first (isNormalized reads the quaternions where the model has
// them); the state's own check names a wrong size.
void checkConfiguration(const StateConfiguration& s, const VectorXd& x,
                        const char* name) {
  if (static_cast<std::size_t>(x.size()) != s.get_nx()) return;
  if (!x.allFinite())
    CQDC_THROW("Invalid argument: " << name
                                    << " contains NaN or infinite values");
  if (!pinocchio::isNormalized(*s.get_pinocchio(), x, 1e-6))
    CQDC_THROW("Invalid argument: " << name
                                    << " is not a valid configuration (a "
                                       "quaternion is not of unit norm)");
}

void checkTangent(const VectorXd& dx, const char* name) {
  if (!dx.allFinite())
    CQDC_THROW("Invalid argument: " << name
                                    << " contains NaN or infinite values");
}

VectorXd diff(const StateConfiguration& s, const VectorXd& x0,
              const VectorXd& x1) {
  checkConfiguration(s, x0, "x0");
  checkConfiguration(s, x1, "x1");
  VectorXd dx(s.get_ndx());
  s.diff(x0, x1, dx);
  return dx;
}

VectorXd integrate(const StateConfiguration& s, const VectorXd& x,
                   const VectorXd& dx) {
  checkConfiguration(s, x, "x");
  checkTangent(dx, "dx");
  VectorXd xout(s.get_nx());
  s.integrate(x, dx, xout);
  return xout;
}

// Jacobians w.r.t. the first and/or second argument of diff or integrate.
template <typename Compute>
bp::list jacobians(const StateConfiguration& s, const std::string& which,
                   Compute compute) {
  const Eigen::Index n = static_cast<Eigen::Index>(s.get_ndx());
  MatrixXd J0 = MatrixXd::Zero(n, n), J1 = MatrixXd::Zero(n, n);
  const crocoddyl::Jcomponent c = toComponent(which);
  compute(J0, J1, c);
  bp::list out;
  if (c != crocoddyl::second) out.append(J0);
  if (c != crocoddyl::first) out.append(J1);
  return out;
}

bp::list Jdiff(const StateConfiguration& s, const VectorXd& x0,
               const VectorXd& x1, const std::string& which) {
  checkConfiguration(s, x0, "x0");
  checkConfiguration(s, x1, "x1");
  return jacobians(s, which, [&](MatrixXd& J0, MatrixXd& J1,
                                 crocoddyl::Jcomponent c) {
    s.Jdiff(x0, x1, J0, J1, c);
  });
}

bp::list Jintegrate(const StateConfiguration& s, const VectorXd& x,
                    const VectorXd& dx, const std::string& which) {
  checkConfiguration(s, x, "x");
  checkTangent(dx, "dx");
  return jacobians(s, which, [&](MatrixXd& J0, MatrixXd& J1,
                                 crocoddyl::Jcomponent c) {
    s.Jintegrate(x, dx, J0, J1, c);
  });
}

}  // namespace

void exposeState() {
  bp::class_<StateConfiguration, bp::bases<crocoddyl::StateAbstract>,
             std::shared_ptr<StateConfiguration>>(
      "StateConfiguration",
      "Configuration-only state of a Pinocchio model (nx = nq, ndx = nv).\n\n"
      "diff, integrate and their Jacobians are Pinocchio's Lie-group "
      "operations, so a free body's quaternion stays on SO(3).",
      bp::init<std::shared_ptr<pinocchio::Model>>(bp::args("self", "model")))
      .def("zero", &StateConfiguration::zero, bp::arg("self"),
           "Neutral configuration.")
      .def("rand", &StateConfiguration::rand, bp::arg("self"),
           "Random configuration within the joint limits.")
      .def("diff", &diff, bp::args("self", "x0", "x1"),
           "Tangent vector dx such that x1 = integrate(x0, dx).")
      .def("integrate", &integrate, bp::args("self", "x", "dx"),
           "Configuration reached from x along dx.")
      .def("Jdiff", &Jdiff,
           (bp::arg("self"), bp::arg("x0"), bp::arg("x1"),
            bp::arg("firstsecond") = "both"),
           "Jacobians of diff w.r.t. x0 and/or x1, as a list.")
      .def("Jintegrate", &Jintegrate,
           (bp::arg("self"), bp::arg("x"), bp::arg("dx"),
            bp::arg("firstsecond") = "both"),
           "Jacobians of integrate w.r.t. x and/or dx, as a list.")
      .add_property("pinocchio",
                    bp::make_function(
                        +[](const StateConfiguration& s) -> pinocchio::Model& {
                          return *s.get_pinocchio();
                        },
                        bp::return_internal_reference<>()),
                    "Pinocchio model of the configuration space.");
}

}  // namespace python
}  // namespace cqdc
