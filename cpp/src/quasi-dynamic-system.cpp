// BSD 3-Clause License.
#include "crocoddyl_cqdc/quasi-dynamic-system.hpp"

#include <cmath>
#include <limits>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/multibody.hpp>

#include <algorithm>
#include <cmath>

#include "crocoddyl_cqdc/parameters.hpp"

namespace cqdc {

QuasiDynamicSystem::QuasiDynamicSystem(const pinocchio::Model& model,
                                       const pinocchio::GeometryModel& geometry,
                                       const std::string& object_joint,
                                       const PairNames& contact_pairs,
                                       const double stiffness)
    : model_(std::make_shared<pinocchio::Model>(model)),
      geometry_(std::make_shared<pinocchio::GeometryModel>(geometry)),
      state_(std::make_shared<StateConfiguration>(model_)),
      friction_(1.),
      detection_distance_(0.05),
      friction_distance_(std::numeric_limits<double>::infinity()),
      environment_friction_(true),
      revision_(0) {
  if (!model_->existJointName(object_joint)) {
    CQDC_THROW("Invalid argument: unknown object joint '" << object_joint
                                                          << "'");
  }
  object_joint_ = model_->getJointId(object_joint);
  if (model_->parents[object_joint_] != 0) {
    CQDC_THROW("Invalid argument: the object joint '"
               << object_joint << "' must be attached to the universe");
  }
  const auto& jo = model_->joints[object_joint_];
  object_idx_q_ = jo.idx_q();
  object_nq_ = jo.nq();
  object_idx_v_ = jo.idx_v();
  object_nv_ = jo.nv();
  for (pinocchio::JointIndex j = 1;
       j < static_cast<pinocchio::JointIndex>(model_->njoints); ++j) {
    if (j == object_joint_) continue;
    if (model_->supports[j].size() > 1 &&
        std::find(model_->supports[j].begin(), model_->supports[j].end(),
                  object_joint_) != model_->supports[j].end()) {
      CQDC_THROW("Invalid argument: joint '"
                 << model_->names[j]
                 << "' is carried by the object; the object must be a single "
                    "body");
    }
    const auto& jm = model_->joints[j];
    if (jm.nq() != 1 || jm.nv() != 1) {
      CQDC_THROW("Invalid argument: hand joint '"
                 << model_->names[j]
                 << "' must be one-dimensional (revolute or prismatic)");
    }
    hand_idx_q_.push_back(jm.idx_q());
    hand_idx_v_.push_back(jm.idx_v());
  }
  for (const auto& names : contact_pairs) {
    pairs_.push_back(makeContactPair(*geometry_, names.first, names.second));
    ContactPair& p = pairs_.back();
    // Only the joints supporting the two bodies move the contact.
    for (const pinocchio::JointIndex j : {p.joint_s, p.joint_x}) {
      for (const pinocchio::JointIndex s : model_->supports[j]) {
        if (s == 0) continue;
        for (int k = 0; k < model_->joints[s].nv(); ++k)
          p.dofs.push_back(model_->joints[s].idx_v() + k);
      }
    }
    std::sort(p.dofs.begin(), p.dofs.end());
    p.dofs.erase(std::unique(p.dofs.begin(), p.dofs.end()), p.dofs.end());
    // Where in dofs the coordinates of a body's supporting joints are.
    const auto positions = [&](const pinocchio::JointIndex j) {
      std::vector<int> local;
      for (const pinocchio::JointIndex s : model_->supports[j]) {
        if (s == 0) continue;
        for (int k = 0; k < model_->joints[s].nv(); ++k)
          local.push_back(static_cast<int>(
              std::lower_bound(p.dofs.begin(), p.dofs.end(),
                               model_->joints[s].idx_v() + k) -
              p.dofs.begin()));
      }
      std::sort(local.begin(), local.end());
      return local;
    };
    p.dofs_s = positions(p.joint_s);
    p.dofs_x = positions(p.joint_x);
    const auto& go = geometry_->geometryObjects[p.object_geometry];
    if (go.parentJoint != object_joint_) {
      CQDC_THROW("Invalid argument: the first geometry of contact pair '"
                 << p.name << "' must belong to the object joint '"
                 << object_joint << "'");
    }
  }
  for (const ContactPair& p : pairs_) {
    for (const pinocchio::JointIndex j : {p.joint_s, p.joint_x})
      if (j != 0) contact_joints_.push_back(j);
  }
  std::sort(contact_joints_.begin(), contact_joints_.end());
  contact_joints_.erase(
      std::unique(contact_joints_.begin(), contact_joints_.end()),
      contact_joints_.end());
  pinocchio::Data data(*model_);
  pinocchio::crba(*model_, data, pinocchio::neutral(*model_));
  data.M.triangularView<Eigen::StrictlyLower>() =
      data.M.transpose().triangularView<Eigen::StrictlyLower>();
  object_mass_ = data.M.block(object_idx_v_, object_idx_v_, object_nv_,
                              object_nv_);
  if (object_mass_.llt().info() != Eigen::Success ||
      object_mass_.diagonal().minCoeff() <= 0.) {
    CQDC_THROW("Invalid argument: the object mass matrix is not positive "
               "definite (check the object's inertia)");
  }
  std::vector<pinocchio::JointIndex> hand_joints;
  for (pinocchio::JointIndex j = 1;
       j < static_cast<pinocchio::JointIndex>(model_->njoints); ++j)
    if (j != object_joint_) hand_joints.push_back(j);
  object_model_ = pinocchio::buildReducedModel(*model_, hand_joints,
                                               pinocchio::neutral(*model_));
  object_model_.gravity = model_->gravity;
  stiffness_ = VectorXd::Constant(static_cast<Eigen::Index>(get_nu()), stiffness);
  checkStiffness(stiffness_, get_nu());
  actuator_limit_ = VectorXd::Constant(static_cast<Eigen::Index>(get_nu()),
                                       std::numeric_limits<double>::infinity());
}

void QuasiDynamicSystem::set_actuator_limit(const VectorXd& limit) {
  if (static_cast<std::size_t>(limit.size()) != get_nu()) {
    CQDC_THROW("Invalid argument: actuator_limit has wrong dimension (it is "
               << limit.size() << ", it should be " << get_nu() << ")");
  }
  for (Eigen::Index i = 0; i < limit.size(); ++i)
    if (!(limit(i) > 0.)) {  // NaN fails too; inf is no limit
      CQDC_THROW("Invalid argument: actuator_limit must be positive (inf: "
                 "no limit), got " << limit(i) << " at joint " << i);
    }
  actuator_limit_ = limit;
  ++revision_;
}

void QuasiDynamicSystem::set_stiffness(const VectorXd& stiffness) {
  checkStiffness(stiffness, get_nu());
  stiffness_ = stiffness;
  ++revision_;
}

void QuasiDynamicSystem::set_friction(const double mu) {
  checkFriction(mu);
  friction_ = mu;
  ++revision_;
}

void QuasiDynamicSystem::set_environment_friction(const bool friction) {
  environment_friction_ = friction;
  ++revision_;
}

bool QuasiDynamicSystem::hasFriction(const std::size_t i, const double phi,
                                     const bool within_distance) const {
  if (!environment_friction_ && isEnvironmentPair(pairs_[i])) return false;
  return !within_distance || phi <= friction_distance_;
}

void QuasiDynamicSystem::set_friction_distance(const double distance) {
  if (std::isnan(distance))
    CQDC_THROW("Invalid argument: friction_distance must be a number (inf: "
               "friction at every active pair), got " << distance);
  friction_distance_ = distance;
  ++revision_;
}

void QuasiDynamicSystem::set_detection_distance(const double distance) {
  checkDetectionDistance(distance);
  detection_distance_ = distance;
  ++revision_;
}

}  // namespace cqdc
