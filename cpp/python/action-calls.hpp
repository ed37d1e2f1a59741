// BSD 3-Clause License.
// calc and calcDiff of an action model as plain functions, one per overload
// (running and terminal): Boost.Python binds functions, not overload sets.
#ifndef CROCODDYL_CQDC_PYTHON_ACTION_CALLS_HPP_
#define CROCODDYL_CQDC_PYTHON_ACTION_CALLS_HPP_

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

}  // namespace python
}  // namespace cqdc

#endif  // CROCODDYL_CQDC_PYTHON_ACTION_CALLS_HPP_
