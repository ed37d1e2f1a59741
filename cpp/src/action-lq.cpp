// BSD 3-Clause License.
#include "crocoddyl_cqdc/action-lq.hpp"

#include <atomic>
#include <crocoddyl/core/states/euclidean.hpp>

namespace cqdc {

namespace {

// Versions are unique over all nodes: a data used with a copy of its model
// (equal sizes pass checkData) never takes another node's matrices for its own.
std::uint64_t nextVersion() {
  static std::atomic<std::uint64_t> counter{0};
  return ++counter;
}

}  // namespace

ActionModelLQ::ActionModelLQ(const std::size_t nx, const std::size_t nu)
    : Base(std::make_shared<crocoddyl::StateVector>(nx), nu, 0),
      A_(MatrixXd::Zero(nx, nx)),
      B_(MatrixXd::Zero(nx, nu)),
      Q_(MatrixXd::Zero(nx, nx)),
      R_(MatrixXd::Zero(nu, nu)),
      N_(MatrixXd::Zero(nx, nu)),
      f_(VectorXd::Zero(nx)),
      q_(VectorXd::Zero(nx)),
      r_(VectorXd::Zero(nu)),
      version_(nextVersion()) {}

void ActionModelLQ::set(const MatrixXd& A, const MatrixXd& B,
                        const MatrixXd& Q, const MatrixXd& R,
                        const MatrixXd& N, const Eigen::Ref<const VectorXd>& f,
                        const Eigen::Ref<const VectorXd>& q,
                        const Eigen::Ref<const VectorXd>& r) {
  const Eigen::Index nx = A_.rows();
  const Eigen::Index nu = B_.cols();
  const auto check = [](const char* name, const Eigen::Index rows,
                        const Eigen::Index cols, const Eigen::Index want_rows,
                        const Eigen::Index want_cols) {
    if (rows != want_rows || cols != want_cols)
      CQDC_THROW("Invalid argument: " << name << " has wrong dimension (it is "
                                      << rows << " x " << cols
                                      << ", it should be " << want_rows
                                      << " x " << want_cols << ")");
  };
  check("A", A.rows(), A.cols(), nx, nx);
  check("B", B.rows(), B.cols(), nx, nu);
  check("Q", Q.rows(), Q.cols(), nx, nx);
  check("R", R.rows(), R.cols(), nu, nu);
  check("N", N.rows(), N.cols(), nx, nu);
  check("f", f.size(), 1, nx, 1);
  check("q", q.size(), 1, nx, 1);
  check("r", r.size(), 1, nu, 1);
  if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite() ||
      !N.allFinite() || !f.allFinite() || !q.allFinite() || !r.allFinite())
    CQDC_THROW("Invalid argument: the LQ node's matrices and vectors must be "
               "finite (NaN or inf given)");
  A_ = A;
  B_ = B;
  Q_ = Q;
  R_ = R;
  N_ = N;
  f_ = f;
  q_ = q;
  r_ = r;
  version_ = nextVersion();
}

void ActionModelLQ::checkSizes(const Eigen::Ref<const VectorXd>& x,
                               const Eigen::Ref<const VectorXd>* u) const {
  if (static_cast<std::size_t>(x.size()) != state_->get_nx())
    CQDC_THROW("Invalid argument: x has wrong dimension (it is "
               << x.size() << ", it should be " << state_->get_nx() << ")");
  if (u != nullptr && static_cast<std::size_t>(u->size()) != nu_)
    CQDC_THROW("Invalid argument: u has wrong dimension (it is "
               << u->size() << ", it should be " << nu_ << ")");
}

void ActionModelLQ::calc(const std::shared_ptr<ActionDataAbstract>& data,
                         const Eigen::Ref<const VectorXd>& x,
                         const Eigen::Ref<const VectorXd>& u) {
  checkSizes(x, &u);
  Data* d = static_cast<Data*>(data.get());
  data->xnext.noalias() = A_ * x;
  data->xnext.noalias() += B_ * u;
  data->xnext += f_;
  d->Q_x_tmp.noalias() = Q_ * x;
  data->cost = 0.5 * x.dot(d->Q_x_tmp);
  d->R_u_tmp.noalias() = R_ * u;
  data->cost += 0.5 * u.dot(d->R_u_tmp);
  d->Q_x_tmp.noalias() = N_ * u;
  data->cost += x.dot(d->Q_x_tmp);
  data->cost += q_.dot(x);
  data->cost += r_.dot(u);
}

void ActionModelLQ::calc(const std::shared_ptr<ActionDataAbstract>& data,
                         const Eigen::Ref<const VectorXd>& x) {
  checkSizes(x, nullptr);
  Data* d = static_cast<Data*>(data.get());
  d->xnext = x;
  d->Q_x_tmp.noalias() = Q_ * x;
  data->cost = 0.5 * x.dot(d->Q_x_tmp);
  data->cost += q_.dot(x);
}

void ActionModelLQ::calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                             const Eigen::Ref<const VectorXd>& x,
                             const Eigen::Ref<const VectorXd>& u) {
  checkSizes(x, &u);
  Data* d = static_cast<Data*>(data.get());
  if (d->version != version_) {
    data->Fx = A_;
    data->Fu = B_;
    data->Lxx = Q_;
    data->Luu = R_;
    data->Lxu = N_;
    d->version = version_;
  }
  data->Lx = q_;
  data->Lx.noalias() += Q_ * x;
  data->Lx.noalias() += N_ * u;
  data->Lu = r_;
  data->Lu.noalias() += N_.transpose() * x;
  data->Lu.noalias() += R_ * u;
}

void ActionModelLQ::calcDiff(const std::shared_ptr<ActionDataAbstract>& data,
                             const Eigen::Ref<const VectorXd>& x) {
  checkSizes(x, nullptr);
  Data* d = static_cast<Data*>(data.get());
  if (d->terminal_version != version_) {
    data->Lxx = Q_;
    d->terminal_version = version_;
  }
  data->Lx = q_;
  data->Lx.noalias() += Q_ * x;
}

std::shared_ptr<crocoddyl::ActionDataAbstract> ActionModelLQ::createData() {
  return std::allocate_shared<Data>(Eigen::aligned_allocator<Data>(), this);
}

bool ActionModelLQ::checkData(const std::shared_ptr<ActionDataAbstract>& data) {
  const std::shared_ptr<Data> d = std::dynamic_pointer_cast<Data>(data);
  return d && d->Q_x_tmp.size() == A_.rows() && d->R_u_tmp.size() == B_.cols();
}

std::shared_ptr<crocoddyl::ActionModelBase> ActionModelLQ::cloneAsDouble()
    const {
  return std::allocate_shared<ActionModelLQ>(
      Eigen::aligned_allocator<ActionModelLQ>(), *this);
}

std::shared_ptr<crocoddyl::ActionModelBase> ActionModelLQ::cloneAsFloat()
    const {
  throw std::runtime_error("ActionModelLQ supports double precision only");
}

void ActionModelLQ::print(std::ostream& os) const {
  os << "ActionModelLQ {nx=" << state_->get_nx() << ", nu=" << nu_ << "}";
}

ActionDataLQ::ActionDataLQ(ActionModelLQ* const model)
    : Base(model),
      Q_x_tmp(VectorXd::Zero(
          static_cast<Eigen::Index>(model->get_state()->get_nx()))),
      R_u_tmp(VectorXd::Zero(static_cast<Eigen::Index>(model->get_nu()))),
      version(0),
      terminal_version(0) {}

}  // namespace cqdc
