// BSD 3-Clause License.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/contact-point.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {
// Relative velocity Jacobian of the object's witness point w.r.t. the other
// body's: J_n = normal' J, J_t = [t1 t2]' J.
MatrixXd objectJacobian(const ContactPoint& c) {
  return c.n.dot(c.normal) > 0. ? MatrixXd(c.W) : MatrixXd(-c.W);
}
}  // namespace

void exposeContactPoint() {
  bp::class_<ContactPoint>(
      "ContactPoint",
      "One contact pair at one step, seen from the object: the normal points "
      "from the other body into the object and the force acts on the "
      "object, force = lambda[0] normal + mu (lambda[1] t1 + lambda[2] t2).",
      bp::no_init)
      .def_readonly("name", &ContactPoint::name, "Name of the pair.")
      .def_readonly("active", &ContactPoint::active,
                    "Within the detection distance (in the model).")
      .def_readonly("phi", &ContactPoint::phi,
                    "Signed distance [m] (negative: penetration).")
      .add_property("normal",
                    bp::make_getter(&ContactPoint::normal,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Unit normal (world), from the other body to the object.")
      .add_property("point_object",
                    bp::make_getter(&ContactPoint::point_object,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Witness point on the object (world).")
      .add_property("point_other",
                    bp::make_getter(&ContactPoint::point_other,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Witness point on the other body (world).")
      .add_property("t1",
                    bp::make_getter(&ContactPoint::t1,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "First tangent (world) of the basis of lambda_[1:].")
      .add_property("t2",
                    bp::make_getter(&ContactPoint::t2,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Second tangent (world): normal x t1.")
      .add_property("lambda_",
                    bp::make_getter(&ContactPoint::lambda,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Dual solution [normal, t1, t2] (eq. 4): force = lambda_[0] normal "
                    "+ mu (lambda_[1] t1 + lambda_[2] t2).")
      .add_property("force",
                    bp::make_getter(&ContactPoint::force,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Contact force on the object (world) [N].")
      .add_property("jacobian", &objectJacobian,
                    "3 x nv Jacobian of the object's witness point velocity "
                    "relative to the other body's.");
}

}  // namespace python
}  // namespace cqdc
