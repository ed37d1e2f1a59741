// BSD 3-Clause License.
#ifndef CROCODDYL_CQDC_PYTHON_EXPOSE_HPP_
#define CROCODDYL_CQDC_PYTHON_EXPOSE_HPP_

namespace cqdc {
namespace python {

void exposeState();
void exposeSystem();
void exposeContactData();
void exposeAction();
void exposeResidual();
void exposePlan();
void exposeInterpolator();
void exposeControl();
void exposeSolver();

}  // namespace python
}  // namespace cqdc

#endif  // CROCODDYL_CQDC_PYTHON_EXPOSE_HPP_
