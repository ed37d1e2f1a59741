// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_QUASI_DYNAMIC_SYSTEM_HPP_
#define CROCODDYL_CQDC_QUASI_DYNAMIC_SYSTEM_HPP_

#include <pinocchio/geometry.hpp>
#include <pinocchio/multibody.hpp>
#include <utility>
#include <vector>

#include "crocoddyl_cqdc/contact-pair.hpp"
#include "crocoddyl_cqdc/fwd.hpp"
#include "crocoddyl_cqdc/state-configuration.hpp"

namespace cqdc {

/**
 * @brief An object manipulated by an actuated multi-link hand.
 *
 * The object is one rigid body on one joint whose parent is the universe
 * (revolute hinge or free-flyer), so its mass matrix does not depend on q.
 * Every other joint belongs to the hand, is one-dimensional (nq = nv) and is
 * actuated: u holds one commanded displacement per hand joint, in the order
 * of the tangent vector.
 */
class QuasiDynamicSystem {
 public:
  typedef std::vector<std::pair<std::string, std::string>> PairNames;

  QuasiDynamicSystem(const pinocchio::Model& model,
                     const pinocchio::GeometryModel& geometry,
                     const std::string& object_joint,
                     const PairNames& contact_pairs, double stiffness);

  const std::shared_ptr<pinocchio::Model>& get_model() const { return model_; }
  const std::shared_ptr<pinocchio::GeometryModel>& get_geometry() const {
    return geometry_;
  }
  const std::shared_ptr<StateConfiguration>& get_state() const {
    return state_;
  }
  const std::vector<ContactPair>& get_pairs() const { return pairs_; }
  /// The joints (not the universe) that carry a side of a contact pair.
  const std::vector<pinocchio::JointIndex>& get_contact_joints() const {
    return contact_joints_;
  }
  pinocchio::JointIndex get_object_joint() const { return object_joint_; }
  int get_object_idx_q() const { return object_idx_q_; }
  int get_object_nq() const { return object_nq_; }
  int get_object_idx_v() const { return object_idx_v_; }
  int get_object_nv() const { return object_nv_; }
  const std::vector<int>& get_hand_idx_q() const { return hand_idx_q_; }
  const std::vector<int>& get_hand_idx_v() const { return hand_idx_v_; }
  std::size_t get_nu() const { return hand_idx_v_.size(); }
  /// Mass matrix of the object in its own joint coordinates.
  const MatrixXd& get_object_mass() const { return object_mass_; }
  /// The object alone (hand joints locked): its gravity needs nothing else.
  const pinocchio::Model& get_object_model() const { return object_model_; }

  /// Contact parameters. The system owns them: every action model built on
  /// it reads them at each calc, so a change applies to all its models.
  const VectorXd& get_stiffness() const { return stiffness_; }
  void set_stiffness(const VectorXd& stiffness);
  double get_friction() const { return friction_; }
  void set_friction(double mu);
  double get_detection_distance() const { return detection_distance_; }
  void set_detection_distance(double distance);
  /// A pair further apart than this at the step's start has no friction in
  /// the step (its cone is the half-space s >= 0) [m]; infinity (default):
  /// every active pair's. The convex relaxation lets a pair at a gap phi
  /// transmit friction when it slides faster than mu phi / h: a force no
  /// rigid contact gives, which this removes.
  double get_friction_distance() const { return friction_distance_; }
  void set_friction_distance(double distance);
  /// Whether the pairs with fixed environment geometry (the table) have
  /// friction (true, default). False: their cones are the half-space s >= 0,
  /// so that no plan leans on a friction the hand neither controls nor senses.
  bool get_environment_friction() const { return environment_friction_; }
  void set_environment_friction(bool friction);
  /// Whether pair i's cone has friction in a step whose start puts it at
  /// the gap phi: within the friction distance (if `within_distance`) and,
  /// for an environment pair, where the environment has friction.
  bool hasFriction(std::size_t i, double phi, bool within_distance = true) const;
  /// The largest torque each hand joint's actuator gives [N m] (inf,
  /// default: none). A finite limit saturates the joint spring: its energy
  /// K r^2 / 2 in the stretch r = q + u - q+ becomes the pseudo-Huber
  /// (tau^2/K)(sqrt(1 + (K r / tau)^2) - 1), whose torque K r / sqrt(1 +
  /// (K r / tau)^2) stays below tau. The step's contact forces then balance
  /// torques the hand can give: the spring's equals J'lambda at the optimum.
  const VectorXd& get_actuator_limit() const { return actuator_limit_; }
  void set_actuator_limit(const VectorXd& limit);
  /// Incremented by every parameter setter, so that models can refresh what
  /// they derive from the parameters (Q depends on the stiffness).
  std::size_t get_revision() const { return revision_; }

 private:
  std::shared_ptr<pinocchio::Model> model_;
  std::shared_ptr<pinocchio::GeometryModel> geometry_;
  std::shared_ptr<StateConfiguration> state_;
  std::vector<ContactPair> pairs_;
  std::vector<pinocchio::JointIndex> contact_joints_;
  pinocchio::JointIndex object_joint_;
  int object_idx_q_, object_nq_, object_idx_v_, object_nv_;
  std::vector<int> hand_idx_q_, hand_idx_v_;
  MatrixXd object_mass_;
  pinocchio::Model object_model_;
  VectorXd stiffness_;
  double friction_;
  double detection_distance_;
  double friction_distance_;
  bool environment_friction_;
  VectorXd actuator_limit_;
  std::size_t revision_;
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_QUASI_DYNAMIC_SYSTEM_HPP_
