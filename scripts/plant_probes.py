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
model's (convex, and under Coulomb's law): the rotation (the rotation vector of
``R+ R'``) about the vertical (yaw) and the horizontal (tilt), and the translation.

    python scripts/plant_probes.py closed-loop OUT.jsonl --collide fingertips
        --quasi-static 10 --designs default saturated+tactile_pd --seeds 0-3
    python scripts/plant_probes.py one-step OUT.jsonl --seeds 0-1
    python scripts/plant_probes.py squeeze OUT.jsonl --seeds 0-1
    python scripts/plant_probes.py resistance OUT.jsonl
    python scripts/plant_probes.py reach OUT.jsonl RUN_DIR [RUN_DIR ...]
    python scripts/plant_probes.py prediction OUT.jsonl RUN_DIR [RUN_DIR ...]
    python scripts/plant_probes.py table-friction OUT.jsonl RUN_DIR [RUN_DIR ...]
    python scripts/plant_probes.py drift OUT.jsonl --seeds 0-1 [--design NAME --mpc ...]
    python scripts/plant_probes.py moments OUT.jsonl --systems rotz_cuboid --seeds 0-3
        [--design NAME --mpc ...]
    python scripts/plant_probes.py moments-table MOMENTS.jsonl [...]

``squeeze`` measures, on the model's steps for the MPC's own inputs, how much of the
contacts' torque about the vertical is net (turns the object) and how much cancels;
``resistance`` the free object's own resistance to a torque against the model's ``M_o / h``;
``reach`` reads recorded free-object runs (``cqdc run ... --out RUN_DIR``) and asks how many
of their plans move the object at all in their first step, and whether the fingertips
were within reach of it when they do not; ``prediction`` reads them for how far the object
ends from where the plan before put it, as a bias and a spread; ``table-friction`` reads them
for how much of the hand's planned net horizontal force the table's friction balances at
the plans' first knot, against what the fingertips measure; ``drift`` steps a
design's MPC inputs from rest and gives the object's mean translation per step and each
body's mean force on it, PyBullet against the model; ``moments`` runs the yaw task in
closed loop and gives each body's mean moment on the object about the task's axis in
PyBullet, beside the plans' first step per pair in the model, and on a hinge the
balance of those moments with its damping and inertia.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from crocoddyl_cqdc.cli.assignments import mpc_assignments  # noqa: E402
from crocoddyl_cqdc.cli.options import seed_range  # noqa: E402
from crocoddyl_cqdc.control.pd import JointPDParams  # noqa: E402
from crocoddyl_cqdc.experiments import calibration  # noqa: E402
from crocoddyl_cqdc.experiments.designs import DESIGNS, compare, configure  # noqa: E402
from crocoddyl_cqdc.experiments.run import RunConfig, config_from_dict, execute  # noqa: E402
from crocoddyl_cqdc.metrics import compare_moments, object_yaw  # noqa: E402
from crocoddyl_cqdc.planning import MPCConfig, configure_model  # noqa: E402
from crocoddyl_cqdc.planning.plan import knot_interval  # noqa: E402
from crocoddyl_cqdc.sim import CQDCPlant, bullet  # noqa: E402
from crocoddyl_cqdc.sim._pybullet import pybullet as pb  # noqa: E402
from crocoddyl_cqdc.sim.bullet import FINGERTIP_LINKS  # noqa: E402
from crocoddyl_cqdc.sim.plant import axial_moments  # noqa: E402
from crocoddyl_cqdc.systems import load_system  # noqa: E402
from crocoddyl_cqdc.systems.allegro import BODIES, FINGERS  # noqa: E402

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
            gravity = np.asarray(system.model.gravity.linear)
            self._lost_weight = mass * (quasi_static - 1.0) * gravity

    def new_step(self: Any, tau: np.ndarray) -> Any:
        if self._lost_weight is not None:
            self.apply_force("object", self._lost_weight)
        return step(self, tau)

    env._build_table, env.__init__, env.step = build_table, new_init, new_step
    try:
        yield
    finally:
        env._build_table, env.__init__, env.step = build, init, step


EARLY = 0.02
"""The start of a step [s] whose forces and motion `stepped` gives apart."""


@dataclass
class Stepped:
    """`stepped`'s record: per body touching the object (a hand link or ``"table"``), its
    force on it [N] and that force's moment about the object's task axis (`contact_moments`)
    [N m], each averaged over every step, shape (steps, 3) and (steps,); the force over a
    step's first `EARLY` seconds too, and the object's position then."""

    q_next: np.ndarray
    force: dict[str, np.ndarray]
    yaw_torque: dict[str, np.ndarray]
    early_force: dict[str, np.ndarray]
    early_position: np.ndarray


def stepped(config: RunConfig, states: np.ndarray, inputs: np.ndarray, h: float,
            prediction: str = "free") -> Stepped:
    """Each ``(q, u)`` stepped from rest over ``h`` (`calibration.plant_transitions`, with the
    joint PD's ``prediction``: ``"contact"`` keeps touching fingertips on the object, so a
    blocked finger gets the spring torque the model assumes), each body's contact recorded."""
    system = load_system(config.system, config.contacts)
    n = len(states)
    dt = config.plant_settings().time_step
    steps, early_steps = int(round(h / dt)), int(round(EARLY / dt))
    record = Stepped(np.empty(0), {}, {}, {}, np.zeros((n, 3)))
    tick = np.zeros(n, dtype=int)

    def add(i: int, env: Any, obs: Any) -> None:
        contacts = env.contacts()
        for contact, moment in zip(contacts, contact_moments(system, obs.q, contacts)):
            name = "table" if contact.other == "table" else contact.link
            record.force.setdefault(name, np.zeros((n, 3)))[i] += contact.force / steps
            record.yaw_torque.setdefault(name, np.zeros(n))[i] += moment / steps
            if tick[i] < early_steps:
                record.early_force.setdefault(name, np.zeros((n, 3)))[i] += (contact.force
                                                                             / early_steps)
        tick[i] += 1
        if tick[i] == early_steps:
            record.early_position[i] = obs.q[system.object_q[:3]]

    data = calibration.plant_transitions(config, list(states), list(inputs), h,
                                         JointPDParams(prediction=prediction), add)
    record.q_next = data.q_next
    return record


def model_contacts(system: Any, states: np.ndarray, inputs: np.ndarray,
                   mpc_config: MPCConfig) -> tuple[np.ndarray, np.ndarray]:
    """Per step of the MPC's model (its kappa, h and Coulomb iterations), each pair's force on
    the object [N] (world frame) and its moment about the object's task axis
    (`System.object_axis`) [N m], in ``system.pair_names``' order (the fingertips, then the
    table)."""
    plant = CQDCPlant(system, kappa=mpc_config.kappa, h=mpc_config.h)
    plant.model.coulomb_iterations = mpc_config.coulomb_iterations
    pairs = list(range(len(system.pair_names)))
    forces, torques = [], []
    for q, u in zip(states, inputs):
        plant.transition(q, u)
        forces.append(np.array(plant.forces))
        torques.append(axial_moments(system, q, pairs, plant.points, plant.forces, len(pairs)))
    return np.array(forces), np.array(torques)


def contact_moments(system: Any, q: np.ndarray, contacts: list[Any]) -> np.ndarray:
    """Each PyBullet contact's moment on the object about its task axis at ``q`` [N m]
    (`sim.plant.axial_moments`, one slot a contact)."""
    return axial_moments(system, q, list(range(len(contacts))),
                         [c.position_on_object for c in contacts], [c.force for c in contacts],
                         len(contacts))


def drift(args: argparse.Namespace) -> None:
    """Where the free object goes on average: per MPC input along closed-loop runs of a
    design (its MPC, controller and hand bodies), the object's mean translation per step in
    PyBullet (the joint PD alone tracking each input, as `transitions`) and in the MPC's
    model (world frame), and each body's mean force on it, so that a bias shows which body
    makes it."""
    config = configure(DESIGNS[args.design], RunConfig(system=SYSTEM, task="yaw",
                                                       duration=args.duration))
    changes = mpc_assignments(args.mpc)
    config = replace(config, mpc=replace(config.mpc_config(), **changes))
    states, inputs = [], []
    for seed in seed_range(args.seeds):
        s, u, _ = calibration.plan_inputs(replace(config, seed=seed))
        states += s
        inputs += u
    q, u = np.array(states), np.array(inputs)
    mpc_config = config.mpc_config()
    system = load_system(SYSTEM, config.contacts)
    configure_model(system, mpc_config)
    plant = stepped(config, q, u, mpc_config.h, args.pd_prediction)
    truth, early_position = plant.q_next, plant.early_position
    model_force = model_contacts(system, q, u, mpc_config)[0]
    names = [pair.split("/")[1] for pair in system.pair_names]
    moved = {"plant": (truth - q)[:, system.object_q[:3]]}
    # How much of each step's translation PyBullet makes in its first EARLY seconds.
    first = early_position - q[:, system.object_q[:3]]
    whole = moved["plant"]
    size = np.linalg.norm(whole, axis=1)
    early_share = float(np.median(np.sum(first * whole, axis=1)[size > 1e-4]
                                  / size[size > 1e-4] ** 2))
    parameters = calibration.ModelParameters.of(system, mpc_config.kappa)
    data = calibration.Transitions(q, u, q.copy(), np.zeros(len(q)))
    predicted = calibration.predict(system, parameters, data, mpc_config.h,
                                    mpc_config.coulomb_iterations)[0]
    moved["model"] = (predicted - q)[:, system.object_q[:3]]
    row = {"seeds": args.seeds, "design": args.design, "mpc_changes": changes,
           "pd_prediction": args.pd_prediction, "steps": len(q), "up": list(system.up),
           "translation_mean_mm": {k: (1e3 * v.mean(0)).tolist() for k, v in moved.items()},
           "early_s": EARLY, "plant_translation_early_share_median": early_share,
           "force_mean_n": {
               "plant": {name: f.mean(0).tolist() for name, f in sorted(plant.force.items())},
               "plant_early": {name: f.mean(0).tolist()
                               for name, f in sorted(plant.early_force.items())},
               "model": dict(zip(names, model_force.mean(0).tolist()))}}
    with args.out.open("w") as stream:
        stream.write(json.dumps(row) + "\n")
    for k, v in row["translation_mean_mm"].items():
        print(f"mean translation per step, {k}: " + " ".join(f"{x:+.3f}" for x in v) + " mm")
    print(f"PyBullet's translation in a step's first {EARLY * 1e3:g} ms: {early_share:.0%} of "
          "the step's (median, along it)")
    for k, forces in row["force_mean_n"].items():
        print(f"mean force on the object, {k}: " + "; ".join(
            f"{name} " + " ".join(f"{x:+.2f}" for x in f) for name, f in forces.items()
            if np.abs(f).max() >= 0.05))


@dataclass
class MomentRecord:
    """`recorded_moments`' sums over PyBullet's steps: each body's moment on the object about
    its task axis [N m] (by `allegro.BODIES` label, or ``"table"``), and on a hinge its rate
    [rad/s], summed and after the first and the last step."""

    moments: dict[str, float] = field(default_factory=dict)
    steps: int = 0
    rate_sum: float = 0.0
    first_rate: float = 0.0
    last_rate: float = 0.0


@contextlib.contextmanager
def recorded_moments(system: Any) -> Iterator[MomentRecord]:
    """While inside, every `bullet.PyBulletEnv` step adds to the yielded `MomentRecord`."""
    env, step = bullet.PyBulletEnv, bullet.PyBulletEnv.step
    record = MomentRecord()
    label = {link: body for body, link in BODIES.items()}

    def new_step(self: Any, tau: np.ndarray) -> Any:
        obs = step(self, tau)
        contacts = self.contacts()
        for contact, moment in zip(contacts, contact_moments(system, obs.q, contacts)):
            name = "table" if contact.other == "table" else label[contact.link]
            record.moments[name] = record.moments.get(name, 0.0) + float(moment)
        record.steps += 1
        if not system.free_object:
            record.last_rate = float(obs.v[system.object_v][0])
            record.rate_sum += record.last_rate
            if record.steps == 1:
                record.first_rate = record.last_rate
        return obs

    env.step = new_step
    try:
        yield record
    finally:
        env.step = step


def shown_number(value: float | None) -> str:
    """A figure of `compare_moments` for the console."""
    return "-" if value is None else f"{value:.2f}"


def moments(args: argparse.Namespace) -> None:
    """Which body turns the object and which resists it: per closed-loop run of the yaw
    task, each body's moment on the object about its task axis, averaged over every
    PyBullet step (the run's own `agreement` samples it once a controller tick), beside
    the plans' first steps' (`metrics.plan_moments`). On a hinge the plant's moments
    and its damping ``-d`` times the mean rate balance its inertia times the mean
    acceleration (``balance_residual_nm``, the check that no moment is missed)."""
    with args.out.open("w") as stream:
        for name in args.systems:
            for seed in seed_range(args.seeds):
                config = configure(DESIGNS[args.design], RunConfig(
                    system=name, task="yaw", seed=seed, duration=args.duration))
                config = replace(config, mpc=replace(config.mpc_config(),
                                                     **mpc_assignments(args.mpc)))
                system = load_system(name, config.contacts)
                with recorded_moments(system) as record:
                    metrics = execute(config)
                steps = record.steps
                plant = {body: total / steps for body, total in record.moments.items()}
                planned = metrics["agreement"]["moments"]["plan_nm"]
                model = {body: m for body, m in planned.items() if m is not None}
                row = {"system": name, "seed": seed, "duration": args.duration,
                       "design": args.design, "mpc_changes": mpc_assignments(args.mpc),
                       "status": metrics["status"],
                       "rotation_speed_rad_s": metrics["rotation_speed_rad_s"],
                       "plant_moment_nm": plant, "plant_net_nm": float(sum(plant.values())),
                       "model_moment_nm": model, "model_net_nm": float(sum(model.values())),
                       **compare_moments({b: m for b, m in plant.items() if b != "table"},
                                         model)}
                if not system.free_object:
                    inertia = float(np.asarray(system.object_mass)[0, 0])  # about the hinge
                    change = record.last_rate - record.first_rate
                    row["hinge_damping_moment_nm"] = -system.hinge_damping * record.rate_sum / steps
                    row["inertial_moment_nm"] = inertia * change / (
                        steps * config.plant_settings().time_step)
                    row["balance_residual_nm"] = (row["plant_net_nm"]
                                                  + row["hinge_damping_moment_nm"]
                                                  - row["inertial_moment_nm"])
                stream.write(json.dumps(row) + "\n")
                stream.flush()
                shown = sorted(set(plant) | set(model), key=lambda b: -abs(plant.get(b, 0.0)))
                damping = row.get("hinge_damping_moment_nm")
                print(f"{name} seed {seed}: {row['rotation_speed_rad_s']:.3f} rad/s; net moment "
                      f"plant {row['plant_net_nm']:+.4f}, plans {row['model_net_nm']:+.4f} N m"
                      f" (cosine by body {shown_number(row['body_cosine'])}, the model's "
                      f"bodies' share of the plant's {shown_number(row['modelled_share'])})"
                      + (f", hinge damping {damping:+.4f}" if damping is not None else "")
                      + "; per body (plant / plans): "
                      + ", ".join(f"{b} {plant.get(b, 0.0):+.4f} / {model.get(b, 0.0):+.4f}"
                                  for b in shown))


def moments_table(args: argparse.Namespace) -> None:
    """`moments` rows as a Markdown table: per system, design and seed group (tuning below
    100, held out from 100), the means over the runs that ended ok of the rotation speed,
    the plant's and the plans' net moments, `compare_moments`' figures, and the bodies
    the model lacks that gave the plant's largest moment."""
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for path in args.files:
        for line in path.read_text().splitlines():
            row = json.loads(line)
            seeds = "100-" if row["seed"] >= 100 else "0-99"
            key = (row["system"], row["design"], seeds)
            groups.setdefault(key, []).append(row)
    print("| system | design | seeds | runs ok | rad/s | net plant / plans [mN m] | cosine by body "
          "| net ratio | model's bodies' share | largest unmodelled [mN m] |")
    print("|---|---|---|---|---|---|---|---|---|---|")

    def mean(rows: list[dict[str, Any]], name: str) -> float:
        values = [r[name] for r in rows if r[name] is not None]
        return float(np.mean(values)) if values else float("nan")

    for (system, design, seeds), rows in groups.items():
        ok = [r for r in rows if r["status"] == "ok"]
        if not ok:
            print(f"| {system} | {design} | {seeds} | 0/{len(rows)} | - | - | - | - | - | - |")
            continue
        unmodelled: dict[str, float] = {}
        for r in ok:
            for body, m in r["plant_moment_nm"].items():
                if body not in r["model_moment_nm"] and body != "table":
                    unmodelled[body] = unmodelled.get(body, 0.0) + m / len(ok)
        top = sorted(unmodelled.items(), key=lambda item: -abs(item[1]))[:2]
        print(f"| {system} | {design} | {seeds} | {len(ok)}/{len(rows)} "
              f"| {mean(ok, 'rotation_speed_rad_s'):.3f} "
              f"| {1e3 * mean(ok, 'plant_net_nm'):+.2f} / {1e3 * mean(ok, 'model_net_nm'):+.2f} "
              f"| {mean(ok, 'body_cosine'):.2f} | {mean(ok, 'net_ratio'):.2f} "
              f"| {mean(ok, 'modelled_share'):.2f} "
              f"| {', '.join(f'{b} {1e3 * m:+.2f}' for b, m in top) or '-'} |")


def mpc_inputs(name: str, seeds: str, duration: float, mpc_config: MPCConfig | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """The configurations the MPC planned from and its inputs there, along closed-loop runs
    of ``name``'s yaw task on today's plant (`calibration.plan_inputs`)."""
    states, inputs = [], []
    for seed in seed_range(seeds):
        s, u, _ = calibration.plan_inputs(RunConfig(system=name, task="yaw", seed=seed,
                                                    duration=duration, mpc=mpc_config))
        states += s
        inputs += u
    return np.array(states), np.array(inputs)


def fingertip_end_distance(system: Any, truth: np.ndarray, predicted: np.ndarray
                           ) -> dict[str, float]:
    """Per fingertip, the median distance [mm] between where the plant and the model end it."""
    data = system.model.createData()
    frames = [system.model.getFrameId(name) for name in FINGERTIP_LINKS]

    def tips(qs: np.ndarray) -> np.ndarray:
        out = np.empty((len(qs), len(frames), 3))
        for i, q in enumerate(qs):
            pin.framesForwardKinematics(system.model, data, q)
            out[i] = [data.oMf[f].translation for f in frames]
        return out

    distance = np.linalg.norm(tips(truth) - tips(predicted), axis=2)
    return {name: float(1e3 * np.median(distance[:, k])) for k, name in enumerate(FINGERTIP_LINKS)}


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
    """RMS of the true and predicted motion and of their difference, split into the
    rotation about the vertical (yaw) and about the horizontal (tilt), and the translation
    along the vertical and the horizontal; the median ratio of the rotations' sizes and
    angle between their axes (steps where both turn more than 1 mrad); the mean yaw."""
    up = np.asarray(system.up, dtype=float)
    wt, pt = object_motion(system, q, truth)
    wp, pp = object_motion(system, q, predicted)

    def split(a: np.ndarray) -> dict[str, np.ndarray]:
        vertical = a @ up
        return {"vertical": vertical, "horizontal": a - vertical[:, None] * up}

    def rms(a: np.ndarray) -> float:  # of each step's size (a row's norm)
        return float(np.sqrt(np.mean(np.sum(a.reshape(len(a), -1) ** 2, axis=1))))

    def table(true: np.ndarray, model: np.ndarray, names: tuple[str, str]) -> dict[str, Any]:
        t, m, e = split(true), split(model), split(model - true)
        return {name: {"plant": rms(t[part]), "model": rms(m[part]), "error": rms(e[part])}
                for name, part in zip(names, ("vertical", "horizontal"))}

    nt, npr = np.linalg.norm(wt, axis=1), np.linalg.norm(wp, axis=1)
    both = (nt > 1e-3) & (npr > 1e-3)
    cosine = np.sum(wt[both] * wp[both], axis=1) / (nt[both] * npr[both])
    return {"steps": len(q), "rotation_rms_rad": table(wt, wp, ("yaw", "tilt")),
            "translation_rms_m": table(pt, pp, ("vertical", "horizontal")),
            "rotation_size_ratio_median": float(np.median(npr[both] / nt[both])),
            "rotation_axis_angle_median_rad": float(np.median(np.arccos(np.clip(cosine, -1, 1)))),
            "yaw_mean_rad": {"plant": float(np.mean(wt @ up)), "model": float(np.mean(wp @ up))}}


def one_step(args: argparse.Namespace) -> None:
    q, u = mpc_inputs(SYSTEM, args.seeds, args.duration)  # default runs, today's plant
    config = RunConfig(system=SYSTEM, task="yaw", seed=seed_range(args.seeds)[0],
                       duration=args.duration)
    mpc_config = config.mpc_config()
    system = load_system(SYSTEM)
    configure_model(system, mpc_config)
    parameters = calibration.ModelParameters.of(system, mpc_config.kappa)
    data = calibration.Transitions(q, u, q.copy(), np.zeros(len(q)))
    model = {n: calibration.predict(system, parameters, data, mpc_config.h, n)[0] for n in (0, 3)}
    torque = model_contacts(system, q, u, mpc_config)[1]
    mean_abs = {"model": dict(zip(system.pair_names, np.abs(torque).mean(0).tolist()))}
    rows = [{"plant": "model, coulomb_iterations 3", "model": "coulomb_iterations 0",
             **compared(system, q, model[3], model[0])}]
    # How much the model's own prediction moves under small changes: inputs +- 5 mrad, kappa.
    noisy = replace(data, u=u + np.random.default_rng(0).normal(0.0, 5e-3, u.shape))
    sharp = replace(parameters, kappa=1e4)
    for name, moved in (("model, inputs with 5 mrad noise",
                         calibration.predict(system, parameters, noisy, mpc_config.h)[0]),
                        ("model, kappa 1e4",
                         calibration.predict(system, sharp, data, mpc_config.h)[0])):
        rows.append({"plant": name, "model": "coulomb_iterations 0",
                     **compared(system, q, moved, model[0])})
    for collide, quasi_static, prediction in (("all", 1.0, "free"), ("all", 1.0, "contact"),
                                              ("fingertips", 10.0, "free"),
                                              ("fingertips", 10.0, "contact")):
        with changed_pybullet(collide, quasi_static):
            plant = stepped(config, q, u, mpc_config.h, prediction)
        truth = plant.q_next
        plant_torque = {name: float(np.abs(plant.yaw_torque[name]).mean())
                        if name in plant.yaw_torque else 0.0
                        for name in [*FINGERTIP_LINKS, "table"]}
        for n in (0, 3):
            rows.append({"plant": f"pybullet, collide {collide}, quasi_static {quasi_static:g}, "
                                  f"pd prediction {prediction}",
                         "model": f"coulomb_iterations {n}", **compared(system, q, truth, model[n]),
                         "fingertip_end_distance_median_mm":
                             fingertip_end_distance(system, truth, model[n]),
                         "yaw_torque_mean_abs_nm": {
                             **mean_abs,
                             "plant": plant_torque}})
    with args.out.open("w") as stream:
        for row in rows:
            stream.write(json.dumps(row) + "\n")
            r, y = row["rotation_rms_rad"], row["yaw_mean_rad"]
            print(f"{row['plant']} | {row['model']}: RMS yaw plant {r['yaw']['plant']:.4f} model "
                  f"{r['yaw']['model']:.4f} error {r['yaw']['error']:.4f}; tilt plant "
                  f"{r['tilt']['plant']:.4f} model {r['tilt']['model']:.4f} error "
                  f"{r['tilt']['error']:.4f}; mean yaw plant {y['plant']:.4f} model "
                  f"{y['model']:.4f}; axis angle {row['rotation_axis_angle_median_rad']:.2f} rad, "
                  f"size ratio {row['rotation_size_ratio_median']:.2f}")
            if "fingertip_end_distance_median_mm" in row:
                print("    fingertips' end, plant to model [mm]: " + " ".join(
                    f"{v:.2f}" for v in row["fingertip_end_distance_median_mm"].values()))
            if "yaw_torque_mean_abs_nm" in row:
                t = row["yaw_torque_mean_abs_nm"]
                print("    mean |torque| about the vertical [N m], plant "
                      + " ".join(f"{v:.4f}" for v in t["plant"].values()) + "; model "
                      + " ".join(f"{v:.4f}" for v in t["model"].values()))


def squeeze(args: argparse.Namespace) -> None:
    """How much of the planned contact torque about the vertical turns the object: per
    MPC input of default runs, the model's step (the MPC's kappa), each pair's torque
    ``((p - c) x f) . up`` about the object's centre ``c``; the net |sum| against the
    gross sum of sizes. A small ratio is a motion made of cancelling torques, which a
    plant follows only if it gives every contact's force to that fraction."""
    with args.out.open("w") as stream:
        for name in args.systems:
            mpc_config = replace(RunConfig(system=name).mpc_config(),
                                 **mpc_assignments(args.mpc))
            states, inputs = mpc_inputs(name, args.seeds, args.duration, mpc_config)
            system = load_system(name)
            configure_model(system, mpc_config)
            torque = model_contacts(system, states, inputs, mpc_config)[1]
            touching = np.abs(torque).sum(axis=1) > 1e-4
            net, gross = torque[touching].sum(axis=1), np.abs(torque[touching]).sum(axis=1)
            per_pair = torque[touching]
            row = {"system": name, "mpc": args.mpc, "steps": len(net),
                   "net_over_gross_median": float(np.median(np.abs(net) / gross)),
                   "net_mean_nm": float(net.mean()), "gross_mean_nm": float(gross.mean()),
                   "pair_torque_mean_nm": dict(zip(system.pair_names, per_pair.mean(0).tolist()))}
            stream.write(json.dumps(row) + "\n")
            print(f"{name}: |net| / gross torque about the vertical, median "
                  f"{row['net_over_gross_median']:.3f} (mean net {row['net_mean_nm']:+.4f} N m, "
                  f"gross {row['gross_mean_nm']:.4f} N m, {len(net)} steps)")


def resistance(args: argparse.Namespace) -> None:
    """The free object's own resistance in PyBullet against the model's ``M_o / h``: the
    fingers straight and only the fingertips colliding (nothing touches the object but
    the table), a constant torque about the vertical for 1 s, the yaw rate over its last
    half against ``tau h / I``."""
    system = load_system(SYSTEM)
    h = RunConfig(system=SYSTEM).mpc_config().h
    q = system.q0.copy()
    q[system.hand_q] = 0.0
    up = np.asarray(system.up, dtype=float)
    inertia = float(up @ system.model.inertias[system.object_joint_id].inertia @ up)
    with args.out.open("w") as stream, changed_pybullet("fingertips", 1.0):
        for torque in args.torques:
            with bullet.PyBulletEnv(system) as env:
                env.reset(q)
                steps = int(round(1.0 / env.dt))
                orientation = []
                for k in range(steps):
                    env.apply_force("object", np.zeros(3), torque * up)
                    obs = env.step(np.zeros(system.nu))
                    if k in (steps // 2, steps - 1):
                        orientation.append(obs.q[system.object_q[3:]])
                hand = [c.link for c in env.contacts() if c.other == "hand"]
            start, end = (pin.Quaternion(*o[[3, 0, 1, 2]]).normalized().matrix()
                          for o in orientation)
            rate = float(pin.log3(end @ start.T) @ up) / ((steps - 1 - steps // 2) * env.dt)
            row = {"torque_nm": torque, "yaw_rate_rad_s": rate,
                   "model_yaw_rate_rad_s": torque * h / inertia, "hand_contacts": hand}
            stream.write(json.dumps(row) + "\n")
            print(f"torque {torque:g} N m about the vertical: PyBullet {rate:.3f} rad/s, the "
                  f"model's M_o / h {row['model_yaw_rate_rad_s']:.3f} rad/s"
                  + (f" (hand contacts: {hand})" if hand else ""))


IDLE_RATE = 0.01
"""A plan is idle when its first step turns the object slower than this [rad/s]."""


def reach(args: argparse.Namespace) -> None:
    """Per recorded run: the share of idle plans (`IDLE_RATE`), the fingertips' distance to
    the object at the plans' first knot (median per fingertip, idle and moving plans
    apart), and the object's offset from its start there."""
    with args.out.open("w") as stream:
        for run in args.runs:
            plans = np.load(run / "plans.npy")
            metrics = json.loads((run / "metrics.json").read_text())
            config = config_from_dict(metrics["config"])
            system = load_system(SYSTEM, config.contacts)
            start = system.q0[system.object_q[:3]]
            h = config.mpc_config().h
            first = np.array([np.diff(object_yaw(system, xs[:2]))[0] / h for xs in plans["xs"]])
            idle = np.abs(first) < IDLE_RATE
            tips = plans["phi0"][:, system.fingertip_pairs] * 1e3
            offset = np.linalg.norm(plans["xs"][:, 0, system.object_q[:3]] - start, axis=1) * 1e2
            row = {"run": str(run), "plans": int(idle.size), "idle_share": float(idle.mean()),
                   "rotation_rad": metrics.get("rotation_rad")}
            for name, rows in (("idle", idle), ("moving", ~idle)):
                if rows.any():
                    row[f"{name}_fingertip_distance_median_mm"] = np.median(tips[rows], 0).tolist()
                    row[f"{name}_nearest_fingertip_median_mm"] = float(np.median(tips[rows].min(1)))
                    row[f"{name}_object_offset_median_cm"] = float(np.median(offset[rows]))
            stream.write(json.dumps(row) + "\n")
            print(f"{run}: {idle.mean():.0%} of {idle.size} plans idle (first step under "
                  f"{IDLE_RATE} rad/s); nearest fingertip, median: idle "
                  f"{row.get('idle_nearest_fingertip_median_mm', float('nan')):.1f} mm at "
                  f"{row.get('idle_object_offset_median_cm', float('nan')):.1f} cm from the start, "
                  f"moving {row.get('moving_nearest_fingertip_median_mm', float('nan')):.1f} mm at "
                  f"{row.get('moving_object_offset_median_cm', float('nan')):.1f} cm")


def table_friction(args: argparse.Namespace) -> None:
    """Per recorded free-object run: at the plans' first knot, the horizontal part (across
    gravity) of the hand pairs' net force on the object, the table's friction, what is left
    of the two, and the table's friction over its normal force; beside them the measured
    fingertips' net horizontal force at every tick, and the largest measured fingertip
    force with the plan's at that tick."""
    with args.out.open("w") as stream:
        for run in args.runs:
            plans = np.load(run / "plans.npy")
            series = np.load(run / "timeseries.npy")
            config = config_from_dict(json.loads((run / "metrics.json").read_text())["config"])
            system = load_system(config.system, config.contacts)
            table = [i for i, name in enumerate(system.pair_names) if "table" in name]
            if len(table) != 1:
                raise SystemExit(f"{run}: {config.system} has no table pair")
            down = np.asarray(system.model.gravity.linear, dtype=float)
            down /= np.linalg.norm(down)
            across = np.eye(3) - np.outer(down, down)
            first = plans["forces"][:, 0]  # (plans, pairs, 3), on the object
            hand = np.delete(first, table[0], axis=1).sum(axis=1) @ across
            friction = first[:, table[0]] @ across
            normal = np.abs(first[:, table[0]] @ down)
            pressed = normal > 1e-3
            measured = np.linalg.norm(series["tactile"].sum(axis=1) @ across, axis=1)
            size = np.linalg.norm(series["tactile"], axis=2)
            tick, tip = np.unravel_index(np.argmax(size), size.shape)
            row = {"run": str(run), "plans": int(first.shape[0]),
                   "hand_horizontal_median_n": float(np.median(np.linalg.norm(hand, axis=1))),
                   "table_friction_median_n": float(np.median(np.linalg.norm(friction, axis=1))),
                   "left_median_n": float(np.median(np.linalg.norm(hand + friction, axis=1))),
                   "table_friction_ratio_median": float(np.median(
                       np.linalg.norm(friction[pressed], axis=1) / normal[pressed])),
                   "table_friction_ratio_p90": float(np.percentile(
                       np.linalg.norm(friction[pressed], axis=1) / normal[pressed], 90)),
                   "measured_horizontal_median_n": float(np.median(measured)),
                   "measured_horizontal_p90_n": float(np.percentile(measured, 90)),
                   "largest_measured": {"t": float(series["t"][tick]),
                                        "fingertip": FINGERS[tip],
                                        "measured_n": float(size[tick, tip]),
                                        "planned_n": float(np.linalg.norm(
                                            series["planned_forces"][tick, tip]))}}
            stream.write(json.dumps(row) + "\n")
            big = row["largest_measured"]
            print(f"{run}: first knots, median: the hand's net horizontal force "
                  f"{row['hand_horizontal_median_n']:.2f} N, the table's friction "
                  f"{row['table_friction_median_n']:.2f} N, left {row['left_median_n']:.2f} N; "
                  f"table friction / normal {row['table_friction_ratio_median']:.2f} (90th "
                  f"percentile {row['table_friction_ratio_p90']:.2f}); measured fingertips' "
                  f"net horizontal force median {row['measured_horizontal_median_n']:.2f} N "
                  f"(90th percentile {row['measured_horizontal_p90_n']:.2f}); largest "
                  f"measured {big['measured_n']:.1f} N ({big['fingertip']} at {big['t']:.2f} s, "
                  f"planned {big['planned_n']:.1f} N)")


PREDICTION_WINDOWS = (1, 5, 20, 60)
"""Replans over which `prediction` averages the object's velocity error."""


def prediction(args: argparse.Namespace) -> None:
    """Per recorded run: the free object's velocity error at each replan, measured position
    less the previous plan's (its knots, linear between them) over the time between the
    two, horizontal (the table's plane). Its mean is the bias an offset-free MPC can
    learn; the spread of its means over windows of 5-60 replans says how fast the error
    changes (a constant bias: the mean itself; white noise: the one-replan spread over
    the window's square root)."""
    with args.out.open("w") as stream:
        for run in args.runs:
            plans = np.load(run / "plans.npy")
            config = config_from_dict(json.loads((run / "metrics.json").read_text())["config"])
            system = load_system(SYSTEM, config.contacts)
            position = system.object_q[:3]
            up = int(np.argmax(np.abs(system.up)))
            horizontal = np.array([i for i in range(3) if i != up])
            h = config.mpc_config().h
            errors = []
            for before, after in zip(plans[:-1], plans[1:]):
                times = before["t"] + h * np.arange(len(before["xs"]))
                j, s = knot_interval(times, after["t"])
                planned = (1 - s) * before["xs"][j, position] + s * before["xs"][j + 1, position]
                dt = after["t"] - before["t"]
                errors.append((after["xs"][0, position] - planned)[horizontal] / dt)
            error = np.array(errors) * 1e3
            row = {"run": str(run), "replans": len(error),
                   "mean_mm_s": error.mean(0).tolist(), "std_mm_s": error.std(0).tolist()}
            for window in PREDICTION_WINDOWS[1:]:
                n = len(error) // window
                means = error[:n * window].reshape(n, window, -1).mean(1)
                row[f"window{window}_std_mm_s"] = means.std(0).tolist()
            stream.write(json.dumps(row) + "\n")
            print(f"{run}: horizontal velocity error [mm/s] mean {np.round(row['mean_mm_s'], 1)}, "
                  f"spread {np.round(row['std_mm_s'], 1)} a replan, "
                  + ", ".join(f"{np.round(row[f'window{w}_std_mm_s'], 1)} over {w}"
                              for w in PREDICTION_WINDOWS[1:]))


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
    torques = commands.add_parser("squeeze")
    torques.add_argument("out", type=Path)
    torques.add_argument("--systems", nargs="+",
                         default=["rotz_sphere", "rotz_cuboid", "rotz_valve", SYSTEM])
    torques.add_argument("--seeds", default="0-1")
    torques.add_argument("--duration", type=float, default=5.0)
    torques.add_argument("--mpc", action="append", default=[], metavar="NAME=VALUE",
                         help="a field of the MPC's configuration over the system's")
    resist = commands.add_parser("resistance")
    resist.add_argument("out", type=Path)
    resist.add_argument("--torques", nargs="+", type=float, default=[0.002, 0.01, 0.05])
    bias = commands.add_parser("drift")
    bias.add_argument("out", type=Path)
    bias.add_argument("--seeds", default="0-1")
    bias.add_argument("--duration", type=float, default=5.0)
    bias.add_argument("--design", default="default", choices=list(DESIGNS))
    bias.add_argument("--mpc", action="append", default=[], metavar="NAME=VALUE",
                      help="a field of the MPC's configuration over the design's")
    bias.add_argument("--pd-prediction", choices=("free", "contact"), default="free",
                      help="the joint PD's prediction (the tactile one needs the loop's sensing)")
    plans = commands.add_parser("reach")
    plans.add_argument("out", type=Path)
    plans.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR")
    leaning = commands.add_parser("table-friction")
    leaning.add_argument("out", type=Path)
    leaning.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR")
    predicted = commands.add_parser("prediction")
    predicted.add_argument("out", type=Path)
    predicted.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR")
    turning = commands.add_parser("moments")
    turning.add_argument("out", type=Path)
    turning.add_argument("--systems", nargs="+", default=["rotz_cuboid"])
    turning.add_argument("--seeds", default="0-3")
    turning.add_argument("--duration", type=float, default=20.0)
    turning.add_argument("--design", default="default", choices=list(DESIGNS))
    turning.add_argument("--mpc", action="append", default=[], metavar="NAME=VALUE",
                         help="a field of the MPC's configuration over the design's")
    table = commands.add_parser("moments-table")
    table.add_argument("files", nargs="+", type=Path, metavar="MOMENTS.jsonl")
    args = parser.parse_args()
    {"prediction": prediction, "one-step": one_step, "closed-loop": closed_loop, "squeeze": squeeze,
     "resistance": resistance, "reach": reach, "table-friction": table_friction, "drift": drift,
     "moments": moments, "moments-table": moments_table}[args.command](args)


if __name__ == "__main__":
    main()
