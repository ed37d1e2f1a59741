// BSD 3-Clause License.
// The contact controller's linear-quadratic nodes, and a bulk write of a
// horizon of them in one call (the controller rewrites its horizon at 100 Hz).
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/action-lq.hpp"
#include "action-calls.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

void setLqNodes(const bp::list& nodes, const MatrixXd& A, const MatrixXd& B,
                const MatrixXd& N, const MatrixXd& Q, const MatrixXd& R,
                const MatrixXd& Q_last, const MatrixXd& R_last,
                const MatrixXd& f, const MatrixXd& q, const MatrixXd& r) {
  const long n = bp::len(nodes);
  if (f.rows() != n || q.rows() != n || r.rows() != n)
    CQDC_THROW("Invalid argument: f, q and r need one row per node ("
               << n << "), got " << f.rows() << ", " << q.rows() << ", "
               << r.rows());
  for (long k = 0; k < n; ++k) {
    ActionModelLQ& node = bp::extract<ActionModelLQ&>(nodes[k]);
    const bool last = k + 1 == n;
    node.set(A, B, last ? Q_last : Q, last ? R_last : R, N,
             f.row(k).transpose(), q.row(k).transpose(), r.row(k).transpose());
  }
}

void set(ActionModelLQ& self, const MatrixXd& A, const MatrixXd& B,
         const MatrixXd& Q, const MatrixXd& R, const MatrixXd& N,
         const VectorXd& f, const VectorXd& q, const VectorXd& r) {
  self.set(A, B, Q, R, N, f, q, r);
}

// copy.deepcopy: the matrices are values, so the copy constructor already
// gives a node of its own (the Euclidean state, which does not change, is
// shared, as copy.copy shares it).
bp::object deepcopyNode(const bp::object& self, bp::dict memo) {
  const ActionModelLQ& m = bp::extract<const ActionModelLQ&>(self);
  return finishDeepcopy(
      self,
      bp::object(std::allocate_shared<ActionModelLQ>(
          Eigen::aligned_allocator<ActionModelLQ>(), m)),
      memo);
}

template <const MatrixXd& (ActionModelLQ::*get)() const>
MatrixXd matrix(const ActionModelLQ& self) {
  return (self.*get)();
}

template <const VectorXd& (ActionModelLQ::*get)() const>
VectorXd vector(const ActionModelLQ& self) {
  return (self.*get)();
}

}  // namespace

void exposeControl() {
  bp::class_<ActionModelLQ, bp::bases<crocoddyl::ActionModelAbstract>,
             std::shared_ptr<ActionModelLQ>>(
      "ActionModelLQ",
      "A linear-quadratic node rewritten in place: x+ = A x + B u + f, "
      "l = 1/2 x'Qx + 1/2 u'Ru + x'Nu + q'x + r'u.\n\n"
      "calc and calcDiff are crocoddyl.ActionModelLQR's (no constraints), "
      "the same numbers; set() checks sizes and finiteness but not that "
      "[Q N; N' R] is positive semi-definite (ActionModelLQR.setLQR's "
      "eigendecomposition, about 40 us at nx + nu = 60): the caller keeps "
      "the cost convex.\n\n"
      ":param nx: state size\n:param nu: input size",
      bp::init<std::size_t, std::size_t>(
          (bp::arg("self"), bp::arg("nx"), bp::arg("nu"))))
      .def("set", &set,
           bp::args("self", "A", "B", "Q", "R", "N", "f", "q", "r"),
           "Writes every matrix and vector (a ValueError names a wrong shape "
           "or a value that is not finite).")
      .def(ActionCallsVisitor<ActionModelLQ>(
          "Next state and cost.",
          "Derivatives of the next state and the cost."))
      .def("createData", &ActionModelLQ::createData, bp::arg("self"),
           "Create the data of this node.")
      .def("__copy__", &copyModel<ActionModelLQ>, bp::arg("self"),
           "A node of its own.")
      .def("__deepcopy__", &deepcopyNode, bp::args("self", "memo"),
           "A node of its own.")
      .def("copy", &copyModel<ActionModelLQ>, bp::arg("self"),
           "Returns a copy of *this.")
      .add_property("A", &matrix<&ActionModelLQ::get_A>, "State matrix.")
      .add_property("B", &matrix<&ActionModelLQ::get_B>, "Input matrix.")
      .add_property("Q", &matrix<&ActionModelLQ::get_Q>, "State weight.")
      .add_property("R", &matrix<&ActionModelLQ::get_R>, "Input weight.")
      .add_property("N", &matrix<&ActionModelLQ::get_N>, "Cross weight.")
      .add_property("f", &vector<&ActionModelLQ::get_f>, "Drift.")
      .add_property("q", &vector<&ActionModelLQ::get_q>, "State gradient.")
      .add_property("r", &vector<&ActionModelLQ::get_r>, "Input gradient.");

  bp::def("set_lq_nodes", &setLqNodes,
          bp::args("nodes", "A", "B", "N", "Q", "R", "Q_last", "R_last", "f",
                   "q", "r"),
          "Sets every ActionModelLQ of nodes: the same A, B and N, Q and R "
          "(Q_last and R_last on the last node), and row k of f, q and r on "
          "node k, in one call.");
}

}  // namespace python
}  // namespace cqdc
