"""Sphere on a hinge (rotz_sphere): the library from the bottom up.

1. Load the system and build a Crocoddyl problem on `ActionModelCQDC` by hand.
2. Let the contact-implicit MPC plan (it finds the finger gaiting by itself).
3. Execute the plans in PyBullet with the paper's contact controller and a
   stable joint PD, optionally streaming to a Meshcat viewer in the browser.

    python demos/sphere.py [--duration 5] [--live]
"""

from __future__ import annotations

import argparse

import crocoddyl
import numpy as np

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import JointPD, make_controller
from crocoddyl_cqdc.loop import run_loop
from crocoddyl_cqdc.planning.references import YAW_RATE
from crocoddyl_cqdc.sim.bullet import PyBulletEnv


def hand_made_problem(system: cq.System) -> None:
    """Ten CQDC steps turning the sphere by 0.3 rad, solved by Crocoddyl's BoxDDP."""
    state = system.state  # x = q on the configuration manifold
    goal = system.q0.copy()
    goal[system.object_q] += 0.3
    weights = np.zeros(system.nv)
    weights[system.object_v] = 10.0
    costs = crocoddyl.CostModelSum(state, system.nu)
    costs.addCost("object", crocoddyl.CostModelResidual(
        state, crocoddyl.ActivationModelWeightedQuad(weights),
        cq.ResidualModelConfiguration(state, goal, system.nu)), 1.0)
    costs.addCost("control", crocoddyl.CostModelResidual(
        state, crocoddyl.ResidualModelControl(state, system.nu)), 0.04)
    model = cq.ActionModelCQDC(system, costs, h=0.1, kappa=100.0)
    model.u_lb, model.u_ub = -np.full(system.nu, system.u_bound), np.full(system.nu, system.u_bound)
    problem = crocoddyl.ShootingProblem(system.q0, [model] * 10, model)
    solver = crocoddyl.SolverBoxDDP(problem)
    solver.solve([system.q0] * 11, [np.zeros(system.nu)] * 10, 20)
    print(f"hand-made problem: cost {solver.cost:.3f} after {solver.iter} iterations, "
          f"planned yaw {solver.xs[-1][0]:.3f} rad")
    for contact in problem.runningDatas[0].contacts:
        print(f"  {contact.name:24s} phi {1e3 * contact.phi:6.2f} mm, force {contact.force.round(2)} N")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds")
    parser.add_argument("--live", action="store_true", help="stream to a Meshcat viewer")
    args = parser.parse_args()

    system = cq.load_system("rotz_sphere")
    hand_made_problem(system)

    mpc = cq.ContactImplicitMPC(system, cq.YawRate(system, YAW_RATE))  # N = 10, h = 0.1, kappa = 100
    plan = mpc.step(system.q0, 0.0)
    print(f"first MPC plan: {plan.iterations} BoxDDP iteration(s) in {1e3 * plan.solve_time:.1f} ms, "
          f"planned yaw after 1 s {plan.xs[-1][0]:.3f} rad")
    mpc.reset()

    viewer = None
    if args.live:
        from crocoddyl_cqdc.viz.live import Viewer
        viewer = Viewer(system)  # prints the URL to open
    controller = make_controller("contact", system)  # eqs. 10-23 at 100 Hz
    with PyBulletEnv(system) as env:  # torque control at 1 kHz
        outcome = run_loop(
            mpc, env, args.duration, controller=controller, pd=JointPD(),
            on_tick=None if viewer is None else
            lambda obs, plan, target: viewer.show(obs.q, forces=obs.tactile, plan=plan))
        yaw = env.observe().q[system.object_q][0]
    print(f"PyBullet, {outcome.simulated:.1f} s: status {outcome.status}, yaw {yaw:.2f} rad "
          f"({yaw / outcome.simulated:.2f} rad/s commanded {YAW_RATE}), "
          f"{outcome.simulated / outcome.timing.total:.2f}x real time")
    if viewer is not None:
        viewer.close()


if __name__ == "__main__":
    main()
