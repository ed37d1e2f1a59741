"""The CQDC node beside MuJoCo on the same scene: one step and one linearization.

The scene is ``cq.load_system("free_sphere")`` rebuilt in MuJoCo: the
example-robot-data ``allegro_right_hand`` URDF through MuJoCo's URDF compiler
(a temporary copy with the ``package://`` mesh paths rewritten and a
``<mujoco><compiler .../></mujoco>`` element; visuals discarded), the hand
fixed at the world origin (the frame of ``palm_link``, as in the Pinocchio
scene), the sphere (r 0.06 m, 1 kg, inertia 1e-3) on a free joint at its
pose in ``system.q0``, the 0.5 x 0.5 m table box at its placement in
``system.scene.collision_model``, gravity ``system.model.gravity.linear`` and
one position actuator per hand joint (gain ``system.stiffness``, the CQDC
joint impedance, target = current joint position + commanded displacement).
Collisions are the CQDC's pairs (the sphere against the four fingertip spheres
and the table; ``--contacts all`` for every geometry) with the sphere's margin
at the CQDC's detection distance and its friction ``system.friction``, so that
the pairs the CQDC solves for are MuJoCo contacts too.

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

MuJoCo is an optional dependency (``pip install mujoco``); without it the
script says so and exits with status 2.

    python benchmarks/bench_mujoco.py [--states 30] [--repeat 20] [--out results/bench_mujoco.json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

try:
    import mujoco
except ImportError:  # optional dependency
    print("bench_mujoco.py needs MuJoCo, an optional dependency: pip install mujoco",
          file=sys.stderr)
    sys.exit(2)

import crocoddyl  # noqa: E402
import example_robot_data  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from example_robot_data import robots_loader  # noqa: E402

import crocoddyl_cqdc as cq  # noqa: E402
from crocoddyl_cqdc.planning import ContactImplicitMPC, YawRate  # noqa: E402
from crocoddyl_cqdc.sim import CQDCPlant  # noqa: E402

SYSTEM = "free_sphere"
RATE = 0.79
FD_EPS = 1e-6


def stats(seconds: list[float] | np.ndarray) -> dict[str, float]:
    us = 1e6 * np.asarray(seconds)
    return {"median_us": float(np.median(us)), "p95_us": float(np.percentile(us, 95)),
            "mean_us": float(np.mean(us)), "samples": int(us.size)}


def allegro_urdf() -> Path:
    loader = robots_loader.AllegroRightHandLoader
    return (Path(robots_loader.getModelPath(loader.path)) / loader.path / loader.urdf_subpath
            / loader.urdf_filename)


def wxyz(quaternion_xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = quaternion_xyzw
    return np.array([w, x, y, z])


def build_mujoco(system: cq.System, timestep: float, workdir: Path,
                 contacts: str = "pairs", margin: float = 0.0) -> mujoco.MjModel:
    """The free_sphere scene in MuJoCo (see the module's docstring)."""
    urdf = allegro_urdf()
    meshes = urdf.parent.parent / "meshes"
    text = urdf.read_text()
    # MuJoCo cannot resolve package:// URIs; with meshdir set, the file names suffice.
    text = text.replace("package://example-robot-data/robots/allegro_hand_description/meshes/", "")
    compiler = (f'<mujoco><compiler meshdir="{meshes}" discardvisual="true" '
                f'balanceinertia="true"/></mujoco>')
    start = text.index(">", text.index("<robot")) + 1
    text = text[:start] + compiler + text[start:]
    copy = workdir / "allegro_right_hand.urdf"
    copy.write_text(text)

    spec = mujoco.MjSpec.from_file(str(copy))
    spec.option.timestep = timestep
    spec.option.gravity = np.asarray(system.model.gravity.linear, dtype=float)
    # Collision filter (contype/conaffinity bits): with "pairs" the CQDC's pairs only,
    # the sphere against the four fingertip spheres (r 12 mm) and the table; with
    # "all" every hand geometry also touches the sphere and the others (MuJoCo's default).
    for geom in spec.geoms:
        fingertip = geom.type == mujoco.mjtGeom.mjGEOM_SPHERE and abs(geom.size[0] - 0.012) < 1e-9
        if contacts == "pairs":
            geom.contype, geom.conaffinity = (2, 0) if fingertip else (0, 0)
        else:
            geom.contype, geom.conaffinity = 3, 3

    # The sphere: free joint at its pose in q0 (Pinocchio xyzw -> MuJoCo wxyz).
    q_object = system.q0[system.object_q]
    sphere = spec.worldbody.add_body(name="sphere", pos=q_object[:3], quat=wxyz(q_object[3:]))
    sphere.add_freejoint(name="sphere_free")
    sphere.mass = 1.0
    sphere.inertia = [1e-3, 1e-3, 1e-3]
    sphere.explicitinertial = True
    sphere.add_geom(name="sphere", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.06, 0, 0],
                    contype=1, conaffinity=2 if contacts == "pairs" else 3,
                    margin=margin, friction=[system.friction, 0.005, 0.0001])

    # The table: its box at its placement in the Pinocchio scene.
    collision = system.scene.collision_model
    table = collision.geometryObjects[collision.getGeometryId("table_0")]
    quaternion = pin.Quaternion(table.placement.rotation).coeffs()
    spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX,
                            size=np.asarray(table.geometry.halfSide),
                            pos=table.placement.translation, quat=wxyz(quaternion),
                            contype=2, conaffinity=0 if contacts == "pairs" else 3)

    stiffness = np.broadcast_to(np.asarray(system.stiffness, dtype=float), (system.nu,))
    for name, kp in zip(system.scene.hand_joint_names, stiffness, strict=True):
        actuator = spec.add_actuator(name=f"act_{name}", target=name,
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=float(kp))
    return spec.compile()


class StateMap:
    """Pinocchio q (free_sphere) -> MuJoCo qpos, and hand targets -> ctrl."""

    def __init__(self, system: cq.System, model: mujoco.MjModel) -> None:
        self.system = system
        self.object_adr = model.joint("sphere_free").qposadr[0]
        self.hand_adr = np.array([model.joint(n).qposadr[0] for n in system.scene.hand_joint_names])
        self.actuators = np.array([model.actuator(f"act_{n}").id for n in system.scene.hand_joint_names])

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
    parser.add_argument("--contacts", choices=("pairs", "all"), default="pairs",
                        help="MuJoCo collisions: the CQDC's pairs (fingertips and table against "
                             "the sphere) or every geometry")
    parser.add_argument("--margin", type=float, default=None,
                        help="contact margin of the sphere [m] (default: the CQDC's detection "
                             "distance, so that the pairs the CQDC sees are MuJoCo contacts)")
    parser.add_argument("--out", type=Path, default=Path("results/bench_mujoco.json"))
    args = parser.parse_args()

    system = cq.load_system(SYSTEM)
    states = mpc_states(system, args.states)

    node = cqdc_node(system)
    node_data = node.createData()
    with tempfile.TemporaryDirectory() as workdir:
        margin = system.detection_distance if args.margin is None else args.margin
        model = build_mujoco(system, args.timestep, Path(workdir), args.contacts, margin)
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
        phi = np.sort([c.phi for c in node_data.contacts])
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
        "system": SYSTEM, "states": len(states), "repeat": args.repeat,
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
