// BSD 3-Clause License.
// Python bindings of crocoddyl-cqdc. Import crocoddyl and pinocchio first:
// they register the base classes and converters used here.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include "expose.hpp"

BOOST_PYTHON_MODULE(_core) {
  eigenpy::enableEigenPy();
  cqdc::python::exposeState();
  cqdc::python::exposeSystem();
  cqdc::python::exposeContactData();
  // The class's former name, kept for existing code.
  boost::python::scope().attr("ContactPoint") =
      boost::python::scope().attr("ContactData");
  cqdc::python::exposeAction();
  cqdc::python::exposeResidual();
  cqdc::python::exposePlan();
  cqdc::python::exposeInterpolator();
  cqdc::python::exposeControl();
  cqdc::python::exposeSolver();
}
