// BSD 3-Clause License.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include "crocoddyl_cqdc/residual-configuration.hpp"
#include "expose.hpp"

namespace cqdc {
namespace python {

namespace bp = boost::python;

namespace {

typedef std::shared_ptr<crocoddyl::ResidualDataAbstract> DataPtr;

// The residual writes into the data's r and Rx, whose sizes the state's
// difference and Jacobians check; None would be dereferenced.
void checkData(const DataPtr& d) {
  if (!d)
    CQDC_THROW("Invalid argument: data is None (use "
               "residual.createData(shared))");
}

}  // namespace

void exposeResidual() {
  bp::class_<ResidualModelConfiguration, bp::bases<crocoddyl::ResidualModelAbstract>,
             std::shared_ptr<ResidualModelConfiguration>>(
      "ResidualModelConfiguration",
      "Configuration error r = q (-) q_ref on the state manifold, with the "
      "general Gauss-Newton terms (use it instead of "
      "crocoddyl.ResidualModelState for a free object).",
      bp::init<std::shared_ptr<crocoddyl::StateAbstract>, VectorXd,
               std::size_t>(bp::args("self", "state", "qref", "nu")))
      .def(
          "calc",
          +[](ResidualModelConfiguration& m, const DataPtr& d,
              const VectorXd& x, const VectorXd& u) {
            checkData(d);
            m.calc(d, x, u);
          },
          bp::args("self", "data", "x", "u"))
      .def(
          "calcDiff",
          +[](ResidualModelConfiguration& m, const DataPtr& d,
              const VectorXd& x, const VectorXd& u) {
            checkData(d);
            m.calcDiff(d, x, u);
          },
          bp::args("self", "data", "x", "u"))
      .def(
          "createData",
          +[](ResidualModelConfiguration& m,
              crocoddyl::DataCollectorAbstract* shared) {
            return m.createData(shared);
          },
          bp::with_custodian_and_ward_postcall<0, 2>(),
          bp::args("self", "data"))
      .add_property("reference",
                    bp::make_function(&ResidualModelConfiguration::get_reference,
                                      bp::return_value_policy<
                                          bp::copy_const_reference>()),
                    &ResidualModelConfiguration::set_reference,
                    "Reference configuration q_ref.");
}

}  // namespace python
}  // namespace cqdc
