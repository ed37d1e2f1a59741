// BSD 3-Clause License.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/quasi-dynamic-system.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

std::shared_ptr<QuasiDynamicSystem> makeSystem(
    const pinocchio::Model& model, const pinocchio::GeometryModel& geometry,
    const std::string& object_joint, const bp::object& pairs,
    const double stiffness) {
  QuasiDynamicSystem::PairNames names;
  const bp::ssize_t n = bp::len(pairs);
  for (bp::ssize_t i = 0; i < n; ++i) {
    const bp::object pair = pairs[i];
    if (bp::len(pair) != 2) {
      CQDC_THROW("Invalid argument: contact pair " << i
                                                   << " must be (object "
                                                      "geometry, other "
                                                      "geometry)");
    }
    names.emplace_back(bp::extract<std::string>(pair[0])(),
                       bp::extract<std::string>(pair[1])());
  }
  return std::make_shared<QuasiDynamicSystem>(model, geometry, object_joint,
                                              names, stiffness);
}

bp::list toList(const std::vector<int>& v) {
  bp::list out;
  for (const int i : v) out.append(i);
  return out;
}

bp::list pairNames(const QuasiDynamicSystem& s) {
  bp::list out;
  for (const ContactPair& p : s.get_pairs()) out.append(p.name);
  return out;
}

bp::list pairKinds(const QuasiDynamicSystem& s) {
  bp::list out;
  for (const ContactPair& p : s.get_pairs())
    out.append(p.kind == PairKind::Sphere ? "sphere" : "convex");
  return out;
}

bp::list pairGeometries(const QuasiDynamicSystem& s) {
  bp::list out;
  for (const ContactPair& p : s.get_pairs())
    out.append(bp::make_tuple(p.object_geometry, p.other_geometry));
  return out;
}

}  // namespace

void exposeSystem() {
  bp::class_<QuasiDynamicSystem, std::shared_ptr<QuasiDynamicSystem>,
             boost::noncopyable>(
      "QuasiDynamicSystem",
      "An object on one joint (hinge or free-flyer, parent: the universe) "
      "and an actuated hand of one-dimensional joints, with the contact "
      "pairs between them.\n\n"
      ":param model: Pinocchio model (object joint and hand joints)\n"
      ":param geometry_model: collision geometries\n"
      ":param object_joint: name of the object's joint\n"
      ":param contact_pairs: list of (object geometry, other geometry) names: "
      "a sphere against a sphere, box, capsule, halfspace or plane (sphere "
      "pair, closed-form distance field), or any two convex shapes among "
      "sphere, box, capsule, cylinder, convex mesh (coal.Convex), halfspace "
      "and plane (convex pair)\n"
      ":param stiffness: joint impedance K_r of every hand joint [N m/rad]",
      bp::no_init)
      .def("__init__",
           bp::make_constructor(&makeSystem, bp::default_call_policies(),
                                bp::args("model", "geometry_model",
                                         "object_joint", "contact_pairs",
                                         "stiffness")))
      .add_property("model",
                    bp::make_function(
                        +[](const QuasiDynamicSystem& s) -> pinocchio::Model& {
                          return *s.get_model();
                        },
                        bp::return_internal_reference<>()),
                    "Pinocchio model.")
      .add_property(
          "geometry_model",
          bp::make_function(
              +[](const QuasiDynamicSystem& s) -> pinocchio::GeometryModel& {
                return *s.get_geometry();
              },
              bp::return_internal_reference<>()),
          "Collision geometries.")
      .add_property("state",
                    bp::make_function(&QuasiDynamicSystem::get_state,
                                      bp::return_value_policy<
                                          bp::return_by_value>()),
                    "Configuration state (StateConfiguration).")
      .add_property("nu", &QuasiDynamicSystem::get_nu, "Number of controls.")
      .add_property("object_joint_id", &QuasiDynamicSystem::get_object_joint)
      .add_property("object_idx_q", &QuasiDynamicSystem::get_object_idx_q)
      .add_property("object_nq", &QuasiDynamicSystem::get_object_nq)
      .add_property("object_idx_v", &QuasiDynamicSystem::get_object_idx_v)
      .add_property("object_nv", &QuasiDynamicSystem::get_object_nv)
      .add_property("hand_idx_q",
                    +[](const QuasiDynamicSystem& s) {
                      return toList(s.get_hand_idx_q());
                    },
                    "Indices of the hand coordinates in q, in the order of u.")
      .add_property("hand_idx_v",
                    +[](const QuasiDynamicSystem& s) {
                      return toList(s.get_hand_idx_v());
                    },
                    "Indices of the hand coordinates in v, in the order of u.")
      .add_property("pair_names", &pairNames, "Names of the contact pairs.")
      .add_property("pair_kinds", &pairKinds,
                    "Kind of each contact pair: 'sphere' (a sphere against a "
                    "shape with a closed-form distance field) or 'convex' (two "
                    "convex shapes, through coal and the features at the "
                    "witness points).")
      .add_property("pair_geometries", &pairGeometries,
                    "Geometry indices (object, other) of each pair.")
      .add_property("object_mass",
                    bp::make_function(&QuasiDynamicSystem::get_object_mass,
                                      bp::return_value_policy<
                                          bp::copy_const_reference>()),
                    "Mass matrix of the object in its joint coordinates.")
      .add_property("stiffness",
                    bp::make_function(&QuasiDynamicSystem::get_stiffness,
                                      bp::return_value_policy<
                                          bp::copy_const_reference>()),
                    &QuasiDynamicSystem::set_stiffness,
                    "Joint impedance K_r (one per control), read by every model on "
                    "this system at each calc.")
      .add_property("friction", &QuasiDynamicSystem::get_friction,
                    &QuasiDynamicSystem::set_friction,
                    "Friction coefficient mu, read by every model on this system.")
      .add_property("detection_distance",
                    &QuasiDynamicSystem::get_detection_distance,
                    &QuasiDynamicSystem::set_detection_distance,
                    "Distance beyond which a pair is left out [m], read by every "
                    "model on this system.")
      .add_property("friction_distance",
                    &QuasiDynamicSystem::get_friction_distance,
                    &QuasiDynamicSystem::set_friction_distance,
                    "A pair further apart than this at a step's start has no "
                    "friction in the step [m] (inf, default: every active "
                    "pair's): the convex relaxation otherwise transmits "
                    "friction across a gap phi to a pair sliding faster than "
                    "mu phi / h.")
      .add_property("environment_friction",
                    &QuasiDynamicSystem::get_environment_friction,
                    &QuasiDynamicSystem::set_environment_friction,
                    "Whether the pairs with fixed environment geometry (the "
                    "table) have friction in the model (True, default); False: "
                    "their cones are s >= 0, so that no plan leans on the "
                    "table's friction.")
      .add_property("actuator_limit",
                    bp::make_function(&QuasiDynamicSystem::get_actuator_limit,
                                      bp::return_value_policy<
                                          bp::copy_const_reference>()),
                    &QuasiDynamicSystem::set_actuator_limit,
                    "Largest torque of each hand joint's actuator [N m] (one "
                    "per control; inf, default: none), read by every model on "
                    "this system. A finite limit saturates the joint spring "
                    "(pseudo-Huber energy): the step's joint torques, and so "
                    "the contact forces they balance, stay below it.");
}

}  // namespace python
}  // namespace cqdc
