// BSD 3-Clause License.
// Bulk writes for the contact controller's linear-quadratic problem: one
// call sets every node of a horizon (each setLQR from Python converts all
// its matrices again).
#include <boost/python.hpp>
#include <crocoddyl/core/actions/lqr.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/fwd.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

void setLqrNodes(const bp::list& nodes, const MatrixXd& A, const MatrixXd& B,
                 const MatrixXd& N, const MatrixXd& G, const MatrixXd& H,
                 const VectorXd& g, const VectorXd& h, const MatrixXd& Q,
                 const MatrixXd& R, const MatrixXd& Q_last,
                 const MatrixXd& R_last, const MatrixXd& f,
                 const MatrixXd& q, const MatrixXd& r) {
  const long n = bp::len(nodes);
  if (f.rows() != n || q.rows() != n || r.rows() != n)
    CQDC_THROW("Invalid argument: f, q and r need one row per node ("
               << n << "), got " << f.rows() << ", " << q.rows() << ", "
               << r.rows());
  for (long k = 0; k < n; ++k) {
    crocoddyl::ActionModelLQR& node =
        bp::extract<crocoddyl::ActionModelLQR&>(nodes[k]);
    const bool last = k + 1 == n;
    // set_LQR checks every size.
    node.set_LQR(A, B, last ? Q_last : Q, last ? R_last : R, N, G, H,
                 f.row(k).transpose(), q.row(k).transpose(),
                 r.row(k).transpose(), g, h);
  }
}

}  // namespace

void exposeControl() {
  bp::def("set_lqr_nodes", &setLqrNodes,
          bp::args("nodes", "A", "B", "N", "G", "H", "g", "h", "Q", "R",
                   "Q_last", "R_last", "f", "q", "r"),
          "Sets every crocoddyl.ActionModelLQR of nodes: the same A, B, N and "
          "constraints (G, H, g, h), Q and R (Q_last and R_last on the last "
          "node), and row k of f, q and r on node k: setLQR's values, in one "
          "call.");
}

}  // namespace python
}  // namespace cqdc
