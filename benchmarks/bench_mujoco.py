"""The CQDC node beside MuJoCo on the same scene: one step and one linearization.

The scene is ``cq.load_system("free_sphere", contacts)`` in MuJoCo as the
MuJoCo plant builds it (`crocoddyl_cqdc.sim.mujoco_scene`: the
example-robot-data URDF, the sphere, the table, gravity, `MuJoCoSettings`
with ``--timestep``), with two changes for this comparison: one position
actuator per hand joint (gain ``system.stiffness``, the CQDC joint
impedance, target = current joint position + commanded displacement), and
collisions restricted to the CQDC model's pairs: the sphere against the
table and, with ``--contacts fingertips`` (the paper's model), the four
fingertip spheres, with ``--contacts whole_hand`` every body of the hand
(what MuJoCo handles: issue 28 compares that model). The sphere's margin is
the CQDC's detection distance, so that the pairs the CQDC solves for are
MuJoCo contacts too.

At the states of a short closed-loop MPC run on the CQDC plant (yaw rate
0.79 rad/s; the hand is in contact with the sphere, the sphere with the
table), the same process times, on one thread:

- MuJoCo: one ``mj_step`` (``--timestep``, 2 ms by default) and one
  finite-difference linearization ``mjd_transitionFD`` with centred
  differences (A: (2 nv + na)^2, B: (2 nv + na) x nu);
- CQDC: one ``ActionModelCQDC.calc`` and one ``calcDiff`` (h = 0.1 s,
  kappa = 100, a small configuration + control cost), the node the MPC solves.

Medians, 95th percentiles, versions and the ratio go to a JSON file. Note that
one CQDC step spans h = 0.1 s, i.e. ``h / timestep`` MuJoCo steps.

MuJoCo is an optional dependency (``pip install ".[mujoco]"``); without it the
script says so and exits with status 2.

    python benchmarks/bench_mujoco.py [--contacts whole_hand] [--states 30] [--repeat 20] [--out results/bench_mujoco.json]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

try:
    import mujoco
except ImportError:  # optional dependency
    print('bench_mujoco.py needs MuJoCo, an optional extra: pip install ".[mujoco]"',
          file=sys.stderr)
    sys.exit(2)

import crocoddyl  # noqa: E402
import example_robot_data  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

import crocoddyl_cqdc as cq  # noqa: E402
from crocoddyl_cqdc.planning import ContactImplicitMPC, YawRate  # noqa: E402
from crocoddyl_cqdc.sim import CQDCPlant  # noqa: E402
from crocoddyl_cqdc.sim.mujoco_scene import OBJECT, compile_spec, scene_spec, wxyz  # noqa: E402
from crocoddyl_cqdc.sim.settings import MuJoCoSettings  # noqa: E402
from crocoddyl_cqdc.systems import CONTACTS  # noqa: E402

SYSTEM = "free_sphere"
RATE = 0.79
FD_EPS = 1e-6


def stats(seconds: list[float] | np.ndarray) -> dict[str, float]:
    us = 1e6 * np.asarray(seconds)
    return {"median_us": float(np.median(us)), "p95_us": float(np.percentile(us, 95)),
            "mean_us": float(np.mean(us)), "samples": int(us.size)}


def build_mujoco(system: cq.System, timestep: float, margin: float) -> mujoco.MjModel:
    """The plant's scene of `system` with position actuators and the model's pairs only."""
    spec = scene_spec(system, MuJoCoSettings(time_step=timestep))
    stiffness = np.broadcast_to(np.asarray(system.stiffness, dtype=float), (system.nu,))
    for actuator, kp in zip(spec.actuators, stiffness, strict=True):
        actuator.set_to_position(kp=float(kp))
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE  # ctrl is a joint target
    # Collision bits: the hand's paired bodies (1) touch the sphere only, the sphere (2)
    # touches them and the table, the table touches the sphere only.
    paired = {pair.split("/")[-1] for pair in system.pair_names}
    for body in spec.bodies:
        for k, geom in enumerate(body.geoms):
            if body.name == "world":
                geom.contype, geom.conaffinity = 0, 2  # the table
            elif body.name == OBJECT:
                geom.contype, geom.conaffinity, geom.margin = 2, 1, margin
            else:
                hand = f"{body.name}_{k}" in paired
                geom.contype, geom.conaffinity = (1, 0) if hand else (0, 0)
    return compile_spec(spec, system)


class StateMap:
    """Pinocchio q (free_sphere) -> MuJoCo qpos, and hand targets -> ctrl."""

    def __init__(self, system: cq.System, model: mujoco.MjModel) -> None:
        self.system = system
        self.object_adr = model.joint(system.scene.object_joint).qposadr[0]
        self.hand_adr = np.array([model.joint(n).qposadr[0] for n in system.scene.hand_joint_names])
        self.actuators = np.array([model.actuator(n).id for n in system.scene.hand_joint_names])

    def set(self, model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray, u: np.ndarray) -> None:
        mujoco.mj_resetData(model, data)
        q_object = q[self.system.object_q]
        data.qpos[self.object_adr:self.object_adr + 3] = q_object[:3]
        data.qpos[self.object_adr + 3:self.object_adr + 7] = wxyz(q_object[3:])
        hand = q[self.system.hand_q]
        data.qpos[self.hand_adr] = hand
        data.ctrl[self.actuators] = hand + u
        mujoco.mj_forward(model, data)


def mpc_states(system: cq.System, steps: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(q, u0) of a short closed-loop MPC run on the CQDC plant (one thread)."""
    from crocoddyl_cqdc.planning import default_config

    mpc = ContactImplicitMPC(system, YawRate(system, RATE),
                             config=default_config(system, nthreads=1))
    plant = CQDCPlant(system)
    step = plant.transition
    q, out = system.q0.copy(), []
    for k in range(steps):
        u = mpc.step(q, 0.1 * k).u0
        out.append((q.copy(), u.copy()))
        q = step(q, u)
    return out


def cqdc_node(system: cq.System) -> cq.ActionModelCQDC:
    """The MPC's node with a small cost: configuration (object + hand) and control."""
    costs = crocoddyl.CostModelSum(system.state, system.nu)
    residual = cq.ResidualModelConfiguration(system.state, system.q0, system.nu)
    costs.addCost("state", crocoddyl.CostModelResidual(system.state, residual), 1.0)
    control = crocoddyl.ResidualModelControl(system.state, system.nu)
    costs.addCost("control", crocoddyl.CostModelResidual(system.state, control), 0.04)
    return cq.ActionModelCQDC(system, costs, 0.1, 100.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--states", type=int, default=30, help="closed-loop MPC steps")
    parser.add_argument("--repeat", type=int, default=20, help="timed calls per state")
    parser.add_argument("--timestep", type=float, default=0.002, help="MuJoCo time step [s]")
    parser.add_argument("--contacts", choices=CONTACTS, default="fingertips",
                        help="the CQDC model's pairs, also MuJoCo's collisions: the sphere "
                             "against the fingertips (the paper's model) or every hand body, "
                             "and the table")
    parser.add_argument("--margin", type=float, default=None,
                        help="contact margin of the sphere [m] (default: the CQDC's detection "
                             "distance, so that the pairs the CQDC sees are MuJoCo contacts)")
    parser.add_argument("--out", type=Path, default=Path("results/bench_mujoco.json"))
    args = parser.parse_args()

    system = cq.load_system(SYSTEM, contacts=args.contacts)
    states = mpc_states(system, args.states)

    node = cqdc_node(system)
    node_data = node.createData()
    margin = system.detection_distance if args.margin is None else args.margin
    model = build_mujoco(system, args.timestep, margin)
    data = mujoco.MjData(model)
    mapping = StateMap(system, model)
    nx, nu = 2 * model.nv + model.na, model.nu
    A, B = np.zeros((nx, nx)), np.zeros((nx, nu))
    calc, calc_diff, both, steps, linearizations = [], [], [], [], []
    contacts, distance_errors = [], []
    clock = time.perf_counter
    for q, u in states:
        mapping.set(model, data, q, u)
        contacts.append(int(data.ncon))
        # Same scene: MuJoCo's contact distances are the CQDC's signed distances.
        node.calc(node_data, q, u)
        phi = np.sort([c.phi for c in node_data.contacts if c.phi < margin])
        dist = np.sort(data.contact.dist[:data.ncon])
        if dist.size == phi.size:
            distance_errors.append(float(np.max(np.abs(dist - phi))))
        # Interleaved, so that both see the same machine load.
        for _ in range(args.repeat):
            start = clock()
            node.calc(node_data, q, u)
            middle = clock()
            node.calcDiff(node_data, q, u)
            end = clock()
            calc.append(middle - start)
            calc_diff.append(end - middle)
            both.append(end - start)
            mapping.set(model, data, q, u)
            start = clock()
            mujoco.mj_step(model, data)
            steps.append(clock() - start)
            mapping.set(model, data, q, u)
            start = clock()
            mujoco.mjd_transitionFD(model, data, FD_EPS, True, A, B, None, None)
            linearizations.append(clock() - start)

    cqdc = {"calc": stats(calc), "calcDiff": stats(calc_diff), "calc_plus_calcDiff": stats(both),
            "h_s": node.h, "kappa": node.kappa, "nx": system.nq, "ndx": system.nv,
            "nu": system.nu, "pairs": len(system.pair_names)}
    mj = {"mj_step": stats(steps), "mjd_transitionFD_centred": stats(linearizations),
          "timestep_s": model.opt.timestep, "nq": model.nq, "nv": model.nv, "nu": nu,
          "ngeom": model.ngeom, "A_shape": list(A.shape), "B_shape": list(B.shape),
          "max_abs_contact_distance_minus_cqdc_phi_m": (
              float(np.max(distance_errors)) if distance_errors else None),
          "states_with_the_cqdc_pairs_as_contacts": len(distance_errors),
          "fd_eps": FD_EPS, "collisions": args.contacts, "margin_m": margin, "contacts_at_states": {"median": float(np.median(contacts)),
                                                   "max": int(np.max(contacts))}}
    lin_ratio = (mj["mjd_transitionFD_centred"]["median_us"]
                 / cqdc["calc_plus_calcDiff"]["median_us"])
    report: dict[str, Any] = {
        "system": SYSTEM, "contacts": args.contacts, "states": len(states),
        "repeat": args.repeat,
        "threads": 1, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        "cqdc": cqdc, "mujoco": mj,
        "ratio": {
            "mujoco_linearization_over_cqdc_calc_calcDiff": lin_ratio,
            "mujoco_step_over_cqdc_calc": mj["mj_step"]["median_us"] / cqdc["calc"]["median_us"],
            "mujoco_steps_per_cqdc_step": node.h / model.opt.timestep,
        },
        "versions": {"mujoco": mujoco.__version__, "crocoddyl": crocoddyl.__version__,
                     "pinocchio": pin.__version__, "numpy": np.__version__,
                     "example_robot_data": getattr(example_robot_data, "__version__", "")},
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "cpus": os.cpu_count(), "load_average": os.getloadavg()},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    print(f"CQDC calc {cqdc['calc']['median_us']:.0f} us, calc+calcDiff "
          f"{cqdc['calc_plus_calcDiff']['median_us']:.0f} us "
          f"(p95 {cqdc['calc_plus_calcDiff']['p95_us']:.0f} us)")
    print(f"MuJoCo {mujoco.__version__}: mj_step {mj['mj_step']['median_us']:.1f} us, "
          f"mjd_transitionFD (centred) {mj['mjd_transitionFD_centred']['median_us']:.0f} us "
          f"(p95 {mj['mjd_transitionFD_centred']['p95_us']:.0f} us); "
          f"{mj['contacts_at_states']['median']:.0f} contacts, max |dist - phi| "
          f"{mj['max_abs_contact_distance_minus_cqdc_phi_m']} m")
    print(f"linearization ratio MuJoCo / CQDC: {lin_ratio:.1f}; written to {args.out}")


if __name__ == "__main__":
    main()
