// BSD 3-Clause License.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/contact-data.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {
// Relative velocity Jacobian of the object's witness point w.r.t. the other
// body's: J_n = normal' J, J_t = [t1 t2]' J.
MatrixXd objectJacobian(const ContactData& c) {
  return c.n.dot(c.normal) > 0. ? MatrixXd(c.W) : MatrixXd(-c.W);
}

// The feature of one side of a convex pair ("" for a sphere pair or an
// inactive one). The object is X in a convex pair.
std::string featureObject(const ContactData& c) { return c.feature_x.name; }
std::string featureOther(const ContactData& c) { return c.feature_s.name; }
}  // namespace

void exposeContactData() {
  bp::class_<ContactData>(
      "ContactData",
      "One contact pair at one step, seen from the object: the normal points "
      "from the other body into the object and the force acts on the "
      "object, force = lambda[0] normal + mu (lambda[1] t1 + lambda[2] t2).",
      bp::no_init)
      .def_readonly("name", &ContactData::name, "Name of the pair.")
      .def_readonly("active", &ContactData::active,
                    "Within the detection distance (in the model).")
      .def_readonly("frictional", &ContactData::frictional,
                    "The pair's cone has friction in this step: within the "
                    "system's friction distance, and for an environment pair "
                    "where the system's environment_friction is on.")
      .def_readonly("phi", &ContactData::phi,
                    "Signed distance [m] (negative: penetration).")
      .add_property("normal",
                    bp::make_getter(&ContactData::normal,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Unit normal (world), from the other body to the object.")
      .add_property("point_object",
                    bp::make_getter(&ContactData::point_object,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Witness point on the object (world).")
      .add_property("point_other",
                    bp::make_getter(&ContactData::point_other,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Witness point on the other body (world).")
      .add_property("t1",
                    bp::make_getter(&ContactData::t1,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "First tangent (world) of the basis of lambda_[1:].")
      .add_property("t2",
                    bp::make_getter(&ContactData::t2,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Second tangent (world): normal x t1.")
      .add_property("lambda_",
                    bp::make_getter(&ContactData::lambda,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Dual solution [normal, t1, t2] (eq. 4): force = lambda_[0] normal "
                    "+ mu (lambda_[1] t1 + lambda_[2] t2).")
      .add_property("force",
                    bp::make_getter(&ContactData::force,
                                    bp::return_value_policy<
                                        bp::return_by_value>()),
                    "Contact force on the object (world) [N].")
      .add_property("jacobian", &objectJacobian,
                    "3 x nv Jacobian of the object's witness point velocity "
                    "relative to the other body's.")
      .add_property("feature_object", &featureObject,
                    "Convex pairs (active): the object's feature at its witness "
                    "point: 'vertex', 'edge', 'face' (box, mesh, halfspace, "
                    "plane), 'sphere', 'cap', 'side' (capsule; a cylinder's "
                    "cap is its 'cap' face), 'rim' (cylinder). '' for sphere "
                    "pairs.")
      .add_property("feature_other", &featureOther,
                    "Convex pairs (active): the other body's feature at its "
                    "witness point (as feature_object).")
      .def_readonly("s", &ContactData::s,
                    "J_n v + gap / h at the step's solution (active pairs): h s "
                    "is the pair's distance at the step's end as the convex "
                    "relaxation gives it, at least mu h |v_t| where the pair "
                    "slides with force [m/s].")
      .def_readonly("offset", &ContactData::offset,
                    "What the step's solve added to phi in the barrier's gap: "
                    "mu h |v_t| of the solve before under "
                    "ActionModelCQDC.coulomb_iterations, else 0 [m]. The "
                    "pair's distance at the step's end is h s - offset.")
      .def_readonly("refined", &ContactData::refined,
                    "Convex pairs (active): whether phi, normal and witness "
                    "points are the closed-form solution at the features (else "
                    "coal's values, the features being ambiguous: near a change "
                    "of feature).");
}

}  // namespace python
}  // namespace cqdc
