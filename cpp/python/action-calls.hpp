// BSD 3-Clause License.
// What the bindings of the action models share: calc and calcDiff as plain
// functions, one per overload (running and terminal: Boost.Python binds
// functions, not overload sets), a visitor that adds them, and the Python
// side of copy.copy and copy.deepcopy.
#ifndef CROCODDYL_CQDC_PYTHON_ACTION_CALLS_HPP_
#define CROCODDYL_CQDC_PYTHON_ACTION_CALLS_HPP_

#include <boost/python.hpp>
#include <crocoddyl/core/action-base.hpp>
#include <memory>

#include "crocoddyl_cqdc/fwd.hpp"

namespace cqdc {
namespace python {

typedef std::shared_ptr<crocoddyl::ActionDataAbstract> DataPtr;

// The models cast their data statically: another model's data (or None)
// would be read as theirs. Crocoddyl's solvers pass each model its own; a
// Python caller is checked here.
template <typename Model>
void checkOwnData(Model& m, const DataPtr& d) {
  if (!d || !m.checkData(d))
    CQDC_THROW("Invalid argument: data was not created by this model (use "
               "model.createData())");
}

template <typename Model>
void calc(Model& m, const DataPtr& d, const VectorXd& x, const VectorXd& u) {
  checkOwnData(m, d);
  m.calc(d, x, u);
}

template <typename Model>
void calcTerminal(Model& m, const DataPtr& d, const VectorXd& x) {
  checkOwnData(m, d);
  m.calc(d, x);
}

template <typename Model>
void calcDiff(Model& m, const DataPtr& d, const VectorXd& x,
              const VectorXd& u) {
  checkOwnData(m, d);
  m.calcDiff(d, x, u);
}

template <typename Model>
void calcDiffTerminal(Model& m, const DataPtr& d, const VectorXd& x) {
  checkOwnData(m, d);
  m.calcDiff(d, x);
}

// Adds calc and calcDiff, running and terminal, checked as above; the
// docstrings of the running calls are the model's.
template <typename Model>
class ActionCallsVisitor
    : public boost::python::def_visitor<ActionCallsVisitor<Model>> {
 public:
  ActionCallsVisitor(const char* calc_doc, const char* calc_diff_doc)
      : calc_doc_(calc_doc), calc_diff_doc_(calc_diff_doc) {}

  template <class PyClass>
  void visit(PyClass& cl) const {
    namespace bp = boost::python;
    cl.def("calc", &calc<Model>, bp::args("self", "data", "x", "u"), calc_doc_)
        .def("calc", &calcTerminal<Model>, bp::args("self", "data", "x"),
             "Terminal cost (xnext = x).")
        .def("calcDiff", &calcDiff<Model>, bp::args("self", "data", "x", "u"),
             calc_diff_doc_)
        .def("calcDiff", &calcDiffTerminal<Model>,
             bp::args("self", "data", "x"), "Terminal cost derivatives.");
  }

 private:
  const char* calc_doc_;
  const char* calc_diff_doc_;
};

// copy.copy of a model held by shared_ptr: its copy constructor, and the
// instance __dict__ shared as Python's own shallow copy does.
template <typename Model>
boost::python::object copyModel(const boost::python::object& self) {
  const Model& m = boost::python::extract<const Model&>(self);
  boost::python::object result(
      std::allocate_shared<Model>(Eigen::aligned_allocator<Model>(), m));
  boost::python::extract<boost::python::dict>(result.attr("__dict__"))()
      .update(boost::python::object(self.attr("__dict__")));
  return result;
}

// The end of copy.deepcopy once the C++ copy is made: recorded in the memo,
// then the instance __dict__ deep-copied into it.
inline boost::python::object finishDeepcopy(const boost::python::object& self,
                                            boost::python::object result,
                                            boost::python::dict memo) {
  memo[reinterpret_cast<std::size_t>(self.ptr())] = result;
  boost::python::object deepcopy =
      boost::python::import("copy").attr("deepcopy");
  boost::python::extract<boost::python::dict>(result.attr("__dict__"))()
      .update(deepcopy(boost::python::object(self.attr("__dict__")), memo));
  return result;
}

}  // namespace python
}  // namespace cqdc

#endif  // CROCODDYL_CQDC_PYTHON_ACTION_CALLS_HPP_
