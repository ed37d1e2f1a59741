"""Probes of the free object's plan-plant gap: PyBullet made like the model, one thing at a time.

Two changes to PyBullet, each bringing it closer to the CQDC model:

- ``--collide fingertips``: only the model's bodies (the four fingertip links) collide
  with the object; the palm and the other links pass through it.
- ``--quasi-static K``: the object's mass and inertia divided by K and its damping
  multiplied by K (the same viscous resistance ``m d``, the model's ``M_o / h``, with a
  time constant K times shorter), the weight it lost applied as a force at its centre
  (the same weight on the table).

``closed-loop`` runs designs (`experiments.designs.DESIGNS`) and controllers under them,
one JSON line per run as it ends; ``one-step`` steps the states and inputs of default
closed-loop runs on the changed plant from rest (as calibration does, the joint PD with
its free or contact prediction) and compares each step's object motion with the MPC's
model's (convex, and under Coulomb's law), by world axis: rotation (the rotation vector
of ``R+ R'``) and translation.

    python scripts/plant_probes.py closed-loop OUT.jsonl --collide fingertips
        --quasi-static 10 --designs default saturated+tactile_pd --seeds 0-3
    python scripts/plant_probes.py one-step OUT.jsonl --seeds 0-1
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from crocoddyl_cqdc.cli.options import seed_range  # noqa: E402
from crocoddyl_cqdc.control import JointTarget  # noqa: E402
from crocoddyl_cqdc.control.pd import JointPD, JointPDParams  # noqa: E402
from crocoddyl_cqdc.experiments import calibration  # noqa: E402
from crocoddyl_cqdc.experiments.designs import DESIGNS, compare  # noqa: E402
from crocoddyl_cqdc.experiments.run import RunConfig  # noqa: E402
from crocoddyl_cqdc.planning import configure_model  # noqa: E402
from crocoddyl_cqdc.sim import bullet  # noqa: E402
from crocoddyl_cqdc.sim._pybullet import pybullet as pb  # noqa: E402
from crocoddyl_cqdc.systems import load_system  # noqa: E402

SYSTEM = "free_sphere"


@contextlib.contextmanager
def changed_pybullet(collide: str, quasi_static: float) -> Iterator[None]:
    """`bullet.PyBulletEnv` with the probe's changes while inside."""
    env = bullet.PyBulletEnv
    build, init, step = env._build_table, env.__init__, env.step

    def build_table(self: Any) -> None:
        build(self)
        if collide == "fingertips":
            keep = set(self._fingertips)
            for link in range(-1, pb.getNumJoints(self.hand, physicsClientId=self._client)):
                if link not in keep:
                    pb.setCollisionFilterPair(self.hand, self.object, link, -1, 0,
                                              physicsClientId=self._client)

    def new_init(self: Any, system: Any, settings: Any = bullet.PyBulletSettings(),
                 *args: Any, **kwargs: Any) -> None:
        lighter = quasi_static != 1.0 and system.free_object
        if lighter:
            settings = replace(settings,
                               object_mass_scale=settings.object_mass_scale / quasi_static,
                               free_object_damping=settings.free_object_damping * quasi_static)
        init(self, system, settings, *args, **kwargs)
        self._lost_weight = None
        if lighter:
            mass = pb.getDynamicsInfo(self.object, -1, physicsClientId=self._client)[0]
            self._lost_weight = mass * (quasi_static - 1.0) * np.asarray(system.model.gravity.linear)

    def new_step(self: Any, tau: np.ndarray) -> Any:
        if self._lost_weight is not None:
            self.apply_force("object", self._lost_weight)
        return step(self, tau)

    env._build_table, env.__init__, env.step = build_table, new_init, new_step
    try:
        yield
    finally:
        env._build_table, env.__init__, env.step = build, init, step


def transitions(config: RunConfig, states: np.ndarray, inputs: np.ndarray, h: float,
                prediction: str) -> np.ndarray:
    """Each ``(q, u)`` stepped from rest over ``h`` (`calibration.plant_transitions`, with the
    joint PD's ``prediction``: ``"contact"`` keeps touching fingertips on the object, so a
    blocked finger gets the spring torque the model assumes)."""
    system = load_system(config.system)
    hand_q, hand_v = system.hand_q, system.hand_v
    pd = JointPD(JointPDParams(prediction=prediction))
    zero = np.zeros(system.nu)
    rows = []
    with bullet.PyBulletEnv(system, config.plant_settings(), seed=config.seed) as env:
        steps = int(round(h / env.dt))
        for q, u in zip(states, inputs):
            obs = env.reset(q)
            target = JointTarget(0.0, q[hand_q].copy(), u / h, zero)
            for k in range(steps):
                if k % 10 == 0:
                    mass, gravity = env.hand_mass_matrix(), env.hand_gravity()
                blocked = env.blocked_directions(obs.q) if pd.needs_contacts else None
                obs = env.step(pd.torque(obs.q[hand_q], obs.v[hand_v], target, k * env.dt,
                                         mass, gravity, blocked))
            rows.append(env.state()[0])
    return np.array(rows)


def object_motion(system: Any, q: np.ndarray, q_next: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Per step: the object's rotation vector (world frame) [rad] and translation [m]."""
    oq = system.object_q
    rotation = np.empty((len(q), 3))
    for i, (a, b) in enumerate(zip(q[:, oq[3:]], q_next[:, oq[3:]])):
        Ra = pin.Quaternion(*a[[3, 0, 1, 2]]).normalized().matrix()
        Rb = pin.Quaternion(*b[[3, 0, 1, 2]]).normalized().matrix()
        rotation[i] = pin.log3(Rb @ Ra.T)
    return rotation, q_next[:, oq[:3]] - q[:, oq[:3]]


def compared(system: Any, q: np.ndarray, truth: np.ndarray, predicted: np.ndarray
             ) -> dict[str, Any]:
    """RMS per world axis of the true and predicted motion and of their difference; the
    median ratio of the rotations' sizes and angle between their axes (steps where both
    turn more than 1 mrad); the mean yaw of each."""
    wt, pt = object_motion(system, q, truth)
    wp, pp = object_motion(system, q, predicted)
    rms = lambda a: np.sqrt(np.mean(a ** 2, axis=0)).round(5).tolist()  # noqa: E731
    nt, npr = np.linalg.norm(wt, axis=1), np.linalg.norm(wp, axis=1)
    both = (nt > 1e-3) & (npr > 1e-3)
    cosine = np.sum(wt[both] * wp[both], axis=1) / (nt[both] * npr[both])
    return {"steps": len(q), "rotation_rms": {"plant": rms(wt), "model": rms(wp),
                                              "error": rms(wp - wt)},
            "translation_rms_m": {"plant": rms(pt), "model": rms(pp), "error": rms(pp - pt)},
            "rotation_size_ratio_median": float(np.median(npr[both] / nt[both])),
            "rotation_axis_angle_median_rad": float(np.median(np.arccos(np.clip(cosine, -1, 1)))),
            "yaw_mean_rad": {"plant": float(wt[:, 2].mean()), "model": float(wp[:, 2].mean())}}


def one_step(args: argparse.Namespace) -> None:
    seeds = seed_range(args.seeds)
    states, inputs = [], []
    for seed in seeds:  # the states and inputs of default runs, on the unchanged plant
        s, u, _ = calibration.plan_inputs(RunConfig(system=SYSTEM, task="yaw", seed=seed,
                                                    duration=args.duration))
        states += s
        inputs += u
    q, u = np.array(states), np.array(inputs)
    config = RunConfig(system=SYSTEM, task="yaw", seed=seeds[0], duration=args.duration)
    mpc_config = config.mpc_config()
    system = load_system(SYSTEM)
    configure_model(system, mpc_config)
    parameters = calibration.ModelParameters.of(system, mpc_config.kappa)
    data = calibration.Transitions(q, u, q.copy(), np.zeros(len(q)))
    model = {n: calibration.predict(system, parameters, data, mpc_config.h, n)[0] for n in (0, 3)}
    rows = [{"plant": "model, coulomb_iterations 3", "model": "coulomb_iterations 0",
             **compared(system, q, model[3], model[0])}]
    for collide, quasi_static, prediction in (("all", 1.0, "free"), ("all", 1.0, "contact"),
                                              ("fingertips", 10.0, "free"),
                                              ("fingertips", 10.0, "contact")):
        with changed_pybullet(collide, quasi_static):
            truth = transitions(config, q, u, mpc_config.h, prediction)
        for n in (0, 3):
            rows.append({"plant": f"pybullet, collide {collide}, quasi_static {quasi_static:g}, "
                                  f"pd prediction {prediction}",
                         "model": f"coulomb_iterations {n}", **compared(system, q, truth, model[n])})
    with args.out.open("w") as stream:
        for row in rows:
            stream.write(json.dumps(row) + "\n")
            print(f"{row['plant']} | {row['model']}: rotation rms plant "
                  f"{row['rotation_rms']['plant']} model {row['rotation_rms']['model']} error "
                  f"{row['rotation_rms']['error']}; axis angle "
                  f"{row['rotation_axis_angle_median_rad']:.2f} rad, size ratio "
                  f"{row['rotation_size_ratio_median']:.2f}")


def closed_loop(args: argparse.Namespace) -> None:
    configs = [RunConfig(system=SYSTEM, task=task, seed=seed, duration=args.duration,
                         controller=args.controller, pd=replace(RunConfig().pd,
                                                                prediction=args.pd_prediction))
               for task in args.tasks for seed in seed_range(args.seeds)]
    with changed_pybullet(args.collide, args.quasi_static):
        compare(args.designs, configs, args.out)
    print(f"wrote {args.out}", file=sys.stderr)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    loop = commands.add_parser("closed-loop")
    loop.add_argument("out", type=Path)
    loop.add_argument("--collide", choices=("all", "fingertips"), default="all")
    loop.add_argument("--quasi-static", type=float, default=1.0)
    loop.add_argument("--designs", nargs="+", default=["default"], choices=list(DESIGNS))
    loop.add_argument("--controller", default="contact")
    loop.add_argument("--pd-prediction", choices=("free", "contact", "tactile"), default="free")
    loop.add_argument("--tasks", nargs="+", default=["yaw"])
    loop.add_argument("--seeds", default="0-3")
    loop.add_argument("--duration", type=float, default=20.0)
    step = commands.add_parser("one-step")
    step.add_argument("out", type=Path)
    step.add_argument("--seeds", default="0-1")
    step.add_argument("--duration", type=float, default=5.0)
    args = parser.parse_args()
    (one_step if args.command == "one-step" else closed_loop)(args)


if __name__ == "__main__":
    main()
