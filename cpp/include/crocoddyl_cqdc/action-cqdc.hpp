// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_ACTION_CQDC_HPP_
#define CROCODDYL_CQDC_ACTION_CQDC_HPP_

#include <crocoddyl/core/action-base.hpp>
#include <crocoddyl/core/costs/cost-sum.hpp>
#include <crocoddyl/core/data-collector-base.hpp>
#include <pinocchio/multibody.hpp>
#include <vector>

#include "crocoddyl_cqdc/barrier-solver.hpp"
#include "crocoddyl_cqdc/contact-data.hpp"
#include "crocoddyl_cqdc/contact-kinematics.hpp"
#include "crocoddyl_cqdc/fwd.hpp"
#include "crocoddyl_cqdc/quasi-dynamic-system.hpp"

namespace cqdc {

/**
 * @brief One step of the convex quasi-dynamic differentiable contact model
 * (CQDC), smoothed by a log barrier, as a Crocoddyl action model.
 *
 * x = q, u = commanded displacement of the hand joints. calc() solves
 *
 *   min_v 1/2 v'Qv + b'v + 1/kappa zeta(v),   Q = blkdiag(M_o/h, h K_r),
 *   b = -[tau_o; K_r u],
 *
 * and integrates q+ = q (+) h v* on the configuration manifold. Where the
 * system's actuator_limit is finite, a joint's spring saturates at it
 * (SpringSaturation): the planned joint torques, and the contact forces they
 * balance, stay within what the actuators give. calcDiff()
 * differentiates v* by the implicit function theorem, including how signed
 * distances, contact frames and Jacobians move with q. Costs are a
 * Crocoddyl CostModelSum over the configuration state.
 */
class ActionModelCQDC : public crocoddyl::ActionModelAbstract {
 public:
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  typedef crocoddyl::ActionModelAbstract Base;
  typedef crocoddyl::ActionDataAbstract ActionDataAbstract;
  typedef ActionDataCQDC Data;

  ActionModelCQDC(std::shared_ptr<QuasiDynamicSystem> system,
                  std::shared_ptr<crocoddyl::CostModelSum> costs,
                  double h = 0.1, double kappa = 100.);
  virtual ~ActionModelCQDC() = default;

  void calc(const std::shared_ptr<ActionDataAbstract>& data,
            const Eigen::Ref<const VectorXd>& x,
            const Eigen::Ref<const VectorXd>& u) override;
  void calc(const std::shared_ptr<ActionDataAbstract>& data,
            const Eigen::Ref<const VectorXd>& x) override;
  void calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                const Eigen::Ref<const VectorXd>& x,
                const Eigen::Ref<const VectorXd>& u) override;
  void calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                const Eigen::Ref<const VectorXd>& x) override;
  std::shared_ptr<ActionDataAbstract> createData() override;
  bool checkData(const std::shared_ptr<ActionDataAbstract>& data) override;

  std::shared_ptr<crocoddyl::ActionModelBase> cloneAsDouble() const override;
  // Throws: coal distance queries are double precision only.
  std::shared_ptr<crocoddyl::ActionModelBase> cloneAsFloat() const override;

  const std::shared_ptr<QuasiDynamicSystem>& get_system() const;
  const std::shared_ptr<crocoddyl::CostModelSum>& get_costs() const;
  double get_h() const;
  void set_h(double h);
  double get_kappa() const;
  void set_kappa(double kappa);
  /// Weight w of the contact-force regularization 1/2 w sum_i |f_i|^2 over
  /// the hand's pairs (not the table's reaction), added to the running cost
  /// (default 0: none). Its Hessian is Gauss-Newton.
  double get_force_weight() const;
  void set_force_weight(double weight);
  /// The planned joint torques tau = K_r (u - h v_r*) (the joint springs,
  /// which balance the contact forces on the hand) beyond +-torque_limit
  /// cost 1/2 w sum_j (|tau_j| - limit)_+^2 in the running cost (default
  /// w = 0: none): plans then ask of the hand only what its actuators give.
  /// Its gradient is exact, its Hessian Gauss-Newton.
  double get_torque_weight() const;
  void set_torque_weight(double weight);
  double get_torque_limit() const;
  void set_torque_limit(double limit);
  /// Smoothing only where it helps: with a derivative kappa k_d > 0, calc
  /// steps the model at kappa and the system's friction distance (the sharp
  /// step the plan commits to), and calcDiff differentiates the smoothed one,
  /// the step at k_d with friction at every active pair (whose forces at a
  /// distance give the planner its gradients). 0 (default): calcDiff
  /// differentiates calc's own step.
  double get_derivative_kappa() const;
  void set_derivative_kappa(double kappa);
  /// Coulomb's law where the relaxation has a boundary layer: the convex
  /// (Anitescu) cone lets a pair sliding at v_t end its step mu h |v_t| apart
  /// and still carry force. With n > 0 iterations calc re-solves n times with
  /// each frictional pair's gap shifted by mu h |v_t| of the solve before, so
  /// that at the fixed point a sliding pair carries force only where it ends
  /// the step touching (phi + h J_n v = 0): a local solution of the exact,
  /// non-convex contact problem, from the convex one. calcDiff then takes
  /// the velocity's derivatives dv*/dx, dv*/du from the convex step (at
  /// derivative_kappa if set, else kappa), integrated at calc's own step.
  /// 0 (default): the convex step.
  int get_coulomb_iterations() const;
  void set_coulomb_iterations(int iterations);
  /// A constant wrench [f; m] on the object, in world axes at its joint's
  /// origin (default zero): a disturbance the plant exerts and the model's
  /// contacts do not, estimated from measured motion (offset-free MPC). It
  /// enters the step as the generalized force S' [R'f; R'm] on the object's
  /// joint, with its derivative in the object's orientation.
  const Vector6d& get_object_wrench() const;
  void set_object_wrench(const Vector6d& wrench);
  /// The contact parameters are the system's (set them there): read at each
  /// calc, so a change on the system applies to every model built on it.
  const VectorXd& get_stiffness() const;
  double get_friction() const;
  double get_detection_distance() const;
  const BarrierSolver& get_solver() const;
  BarrierSolver& get_solver();
  /// Q = blkdiag(M_o / h, h K_r) in the ordering of v, at the current
  /// parameters of the system.
  MatrixXd get_Q() const;

  void print(std::ostream& os) const override;

 private:
  void computeQ(MatrixXd& Q) const;
  // Refreshes the data's Q when h or the system's parameters changed since.
  void updateQ(Data* d) const;
  // Throws, or records the error when called from a parallel region (an
  // exception cannot cross OpenMP), and returns false on bad input.
  bool validate(Data* d, const Eigen::Ref<const VectorXd>& x,
                const Eigen::Ref<const VectorXd>* u) const;
  // calcDiff's check: validate, then refuse to differentiate a failed calc
  // (keeping its message).
  bool validateDiff(Data* d, const Eigen::Ref<const VectorXd>& x,
                    const Eigen::Ref<const VectorXd>* u) const;
  void fail(Data* d, const Eigen::Ref<const VectorXd>& x,
            const std::string& message) const;

  // Adds the force regularization's derivatives (after the costs').
  void addForceCostDerivatives(Data* d) const;
  // The springs' stiffness E''(r) at the solution into data.spring_slope.
  void springSlopes(Data* d) const;
  // The object's wrench as a generalized force, subtracted from data.b
  // (calc), and its derivative subtracted from data.dG_dq (calcDiff).
  void addObjectWrench(Data* d) const;
  void addObjectWrenchDerivative(Data* d) const;
  // The joint torques' excess over the limit (calc) and its derivatives.
  double torqueCost(Data* d, const Eigen::Ref<const VectorXd>& u) const;
  void addTorqueCostDerivatives(Data* d) const;

  std::shared_ptr<QuasiDynamicSystem> system_;
  std::shared_ptr<crocoddyl::CostModelSum> costs_;
  double h_;
  double kappa_;
  double force_weight_;
  double torque_weight_;
  double torque_limit_;
  double derivative_kappa_;
  int coulomb_iterations_;
  Vector6d object_wrench_;
  BarrierSolver solver_;
};

struct ActionDataCQDC : public crocoddyl::ActionDataAbstract {
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  typedef crocoddyl::ActionDataAbstract Base;

  explicit ActionDataCQDC(ActionModelCQDC* const model);
  virtual ~ActionDataCQDC() = default;

  pinocchio::Data pinocchio;               //!< kinematics at x
  pinocchio::Data object;                  //!< the object alone (gravity)
  crocoddyl::DataCollectorAbstract shared;  //!< shared with the costs
  std::shared_ptr<crocoddyl::CostDataSum> costs;
  ContactDistanceVector distances;    //!< one distance query per pair
  std::vector<ContactData> contacts;  //!< one per contact pair
  std::vector<double> coulomb_offsets;  //!< calc's ContactData::offset, kept
                                        //!< while calcDiff re-solves
  BarrierSolverData solver;            //!< v*, Hessian, iterations
  MatrixXd Q;                          //!< blkdiag(M_o / h, h K_r)
  Eigen::LLT<MatrixXd> Q_llt;          //!< factorization of Q
  std::size_t Q_revision;  //!< system revision Q was computed at
  double Q_h;              //!< time step Q was computed at
  VectorXd b;                          //!< linear term of the step problem
  VectorXd dq;                         //!< h v*
  MatrixXd dv_dq;                      //!< dv*/dq (nv x nv)
  MatrixXd dv_du;                      //!< dv*/du (nv x nu)
  MatrixXd dG_dq;  //!< partial of the optimality condition in q
  MatrixXd gravity_dq;  //!< partial of the object's gravity in its q
  Matrix6Xd object_jacobian;  //!< LOCAL Jacobian of the object's joint
  MatrixXd Jq;          //!< d integrate / dq
  MatrixXd Jv;          //!< d integrate / d(h v)
  std::vector<Matrix6Xd> joint_jacobians;  //!< WORLD Jacobians (contact joints)
  std::vector<Tensor3x> joint_hessians;    //!< WORLD kinematic Hessians
  std::vector<ContactDerivativeData> contact_derivatives;  //!< per pair
  MatrixXd force_dx;  //!< d f_i / dx of one pair (3 x nv), scratch
  MatrixXd force_du;  //!< d f_i / du of one pair (3 x nu), scratch
  VectorXd joint_torque;  //!< K_r (u - h v_r*), saturated where the
                          //!< system's actuator_limit is finite: the
                          //!< planned joint torques
  VectorXd spring_slope;  //!< d joint_torque / d(u - h v_r*) (K_r unsaturated)
  VectorXd torque_excess;  //!< sign(tau) (|tau| - limit)_+ per joint
  MatrixXd torque_dx;      //!< d tau / dx (nu x nv)
  MatrixXd torque_du;      //!< d tau / du (nu x nu)
  std::string error;  //!< why the last calc or calcDiff failed (empty if
                      //!< it did not)
};

}  // namespace cqdc

#endif  // CROCODDYL_CQDC_ACTION_CQDC_HPP_
