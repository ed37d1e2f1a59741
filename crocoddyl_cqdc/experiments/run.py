"""One closed-loop run, end to end: what `cqdc run` and every experiment execute.

`RunConfig` names everything a run depends on (system, controller, plant,
task, duration, seed, noise, disturbances, and the typed settings of the
plant, the joint PD, the contact controller and the MPC); `execute(config,
out)` builds the system, the MPC, the low-level controller and the plant,
runs `loop.run_loop`, and writes into ``out`` as it goes:

- ``timeseries.npy``: one row per controller tick (100 Hz on a torque plant, per
  step on the CQDC plant), and ``plans.npy``: one row per MPC plan, each
  appended a second at a time (`recording.SeriesWriter`);
- at the end ``metrics.json`` (`metrics.series_metrics` over those files),
  whose ``status`` says how the run ended ("interrupted" after Ctrl-C).

The seed draws a small perturbation of the hand's start posture and the
tactile (and measurement) noise, so two runs with the same seed are
identical and runs with different seeds sample the chaos of the contacts.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .. import metrics
from ..blas import blas_kernel
from ..control import (CONTROL_DT, CONTROLLERS, ContactControllerParams, JointPD, JointPDParams,
                       make_controller)
from ..loop import MPC_PERIOD, Disturbance, LoopOutcome, run_loop
from ..planning import ContactImplicitMPC, GoalPose, MPCConfig, MPCResult, Reference, YawRate
from ..planning.references import YAW_RATE
from ..recording import SeriesWriter
from ..sim import CQDCPlant, Observation
from ..sim.engines import ENGINES, plant_class
from ..sim.settings import DrakeSettings, MuJoCoSettings, PyBulletSettings
from ..systems import CONTACTS, System, load_system, scene_spec

PLANTS = (*ENGINES, "cqdc")
"""The torque plants of `sim.engines.ENGINES` (1 kHz physics under the low-level controller
and the joint PD), and the CQDC model itself."""
TASKS = ("yaw", "goal")
NOISE_TARGETS = ("all", "mpc")
"""Who sees the measurement noise: "all" (the MPC and the low-level controller, at
every 100 Hz tick) or "mpc" (only the MPC's state x, at every MPC step: the paper's
"we perturb ... object position, and quaternion in x at every time step")."""

JOINT_NOISE = 0.03
"""Measurement noise unit of the hand joints [rad] (the paper's robustness study)."""
POSITION_NOISE = 1e-3
"""Measurement noise unit of the object's position [m]."""
QUATERNION_NOISE = 0.01
"""Measurement noise unit of the object's quaternion (per component, then normalized)."""

RUN_BULLET = PyBulletSettings(tactile_noise=0.05)
"""A run's PyBullet plant: `PyBulletSettings` with tactile sensors of 0.05 N noise a
component. Change it with ``dataclasses.replace(RUN_BULLET, ...)``."""
RUN_DRAKE = DrakeSettings(tactile_noise=0.05)
"""A run's Drake plant: `DrakeSettings` with the tactile noise of `RUN_BULLET`."""

RUN_MUJOCO = MuJoCoSettings(tactile_noise=0.05)
"""A run's MuJoCo plant: `MuJoCoSettings` with the same tactile noise as `RUN_BULLET`."""


@dataclass(frozen=True)
class RunConfig:
    """Everything one closed-loop run depends on.

    `task` "yaw" commands the object's yaw rate `rate` about the vertical;
    "goal" (free object only) an SO(3) goal `goal_angle` about `goal_axis`
    (world frame; None: the vertical) from the start, held. `posture_noise` is the standard deviation of the
    seeded perturbation of the start posture [rad]. `measurement_noise`
    scales the per-step noise of the measured hand joints, object position
    and quaternion (multiples of `JOINT_NOISE`, `POSITION_NOISE`,
    `QUATERNION_NOISE`); `euler_disturbance` is the standard deviation of a
    one-off perturbation of the free object's Euler angles at the start
    [rad]. `noise_target` says who sees the measurement noise
    (`NOISE_TARGETS`). `contacts` says which hand bodies the model
    pairs with the object (`systems.CONTACTS`). `mpc_period` is how often the MPC
    replans on a torque plant [s], a multiple of the low-level controller's
    `CONTROL_DT` (default the paper's 20 Hz; the CQDC plant replans every
    MPC step ``h``).

    The settings: `bullet` the PyBullet plant's, `mujoco` the MuJoCo plant's and
    `drake` the Drake plant's (tactile noise included; `plant_settings` is the run's),
    `pd` the joint PD's, `contact` the contact controller's and `mpc` the MPC's; None
    takes the system's own (`SceneSpec.contact`, `SceneSpec.mpc`).
    The plant's and the contact controller's torque limits are both the
    hand's by default: a run that changes one changes the other too.
    """

    system: str = "rotz_sphere"  # a name of `SCENE_NAMES` or a scene file's path
    controller: str = "contact"
    plant: str = "pybullet"
    duration: float = 10.0
    seed: int = 0
    task: str = "yaw"
    rate: float = YAW_RATE
    goal_angle: float = np.pi / 2
    goal_axis: tuple[float, float, float] | None = None
    posture_noise: float = 0.01
    measurement_noise: float = 0.0
    noise_target: str = "all"
    euler_disturbance: float = 0.0
    contacts: str = "fingertips"
    disturbances: tuple[Disturbance, ...] = ()
    mpc_period: float = MPC_PERIOD
    bullet: PyBulletSettings = RUN_BULLET
    mujoco: MuJoCoSettings = RUN_MUJOCO
    drake: DrakeSettings = RUN_DRAKE
    pd: JointPDParams = JointPDParams()
    contact: ContactControllerParams | None = None
    mpc: MPCConfig | None = None
    gui: bool = False

    def validate(self) -> None:
        """Raise ValueError naming an unknown system, controller, plant or task, or a
        value no run can use."""
        scene_spec(self.system)  # a name or a scene file: a ValueError says what is wrong
        for what, value, valid in (("controller", self.controller, tuple(CONTROLLERS)),
                                   ("plant", self.plant, PLANTS), ("task", self.task, TASKS),
                                   ("noise_target", self.noise_target, NOISE_TARGETS),
                                   ("contacts", self.contacts, CONTACTS)):
            if value not in valid:
                raise ValueError(f"unknown {what} {value!r}; valid: {', '.join(valid)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        for name in ("duration", "rate", "goal_angle", "posture_noise", "measurement_noise",
                     "euler_disturbance", "mpc_period"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer,
                                                                 np.floating)):
                raise ValueError(f"{name} must be a number, got {value!r}")
        if not (np.isfinite(self.duration) and self.duration > 0.0):
            raise ValueError(f"duration must be positive and finite, got {self.duration}")
        for name in ("rate", "goal_angle"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)}")
        for name in ("posture_noise", "measurement_noise", "euler_disturbance"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be >= 0 and finite, got {value}")
        ticks = round(self.mpc_period / CONTROL_DT) if np.isfinite(self.mpc_period) else 0
        if ticks < 1 or abs(ticks * CONTROL_DT - self.mpc_period) > 1e-9:
            raise ValueError(f"mpc_period must be a positive multiple of the controller's "
                             f"{CONTROL_DT} s, got {self.mpc_period}")
        if self.plant == "cqdc" and self.mpc_period != MPC_PERIOD:
            raise ValueError("mpc_period: the cqdc plant replans every MPC step h "
                             "(set --mpc h=...)")
        if self.gui and self.plant != "pybullet":
            raise ValueError(f"gui: the {self.plant} plant has none (PyBullet's GUI only)")
        if self.goal_axis is not None:
            axis = np.asarray(self.goal_axis, dtype=float)
            if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-9:
                raise ValueError(f"goal_axis must be 3 finite numbers of nonzero length, got "
                                 f"{self.goal_axis!r}")
        if self.task == "goal" and not scene_spec(self.system).free_object:
            raise ValueError(f"task 'goal' needs a free object; {self.system} has a hinge")
        if self.contact is not None and self.controller != "contact":
            raise ValueError(f"contact controller settings given for the {self.controller} "
                             "controller, which takes none")
        if self.mpc is not None:
            # MPCConfig checks its weights against the system's sizes.
            self.mpc.validate(load_system(self.system, contacts=self.contacts))

    @property
    def torque_plant(self) -> bool:
        """Whether the plant is one of the torque engines (else the CQDC model)."""
        return self.plant in ENGINES

    def plant_settings(self) -> Any:
        """The settings of the run's torque plant (its `RunConfig` field)."""
        if not self.torque_plant:
            raise ValueError(f"the {self.plant} plant is no torque plant: it has no settings")
        return getattr(self, ENGINES[self.plant].settings)

    def mpc_config(self) -> MPCConfig:
        """The MPC's settings of the run: `mpc`, else the system's."""
        return scene_spec(self.system).mpc if self.mpc is None else self.mpc

    def contact_params(self) -> ContactControllerParams:
        """The contact controller's settings of the run: `contact`, else the system's."""
        return scene_spec(self.system).contact if self.contact is None else self.contact

    def with_torque_limit(self, limit: float | None) -> RunConfig:
        """The run with a hand of joint torque limit ``limit`` [N m] (None: unchanged): every
        torque plant's actuators and, for the contact controller, the limit its references
        respect."""
        if limit is None:
            return self
        contact = (replace(self.contact_params(), torque_limit=limit)
                   if self.controller == "contact" else None)
        plants = {engine.settings: replace(getattr(self, engine.settings), torque_limit=limit)
                  for engine in ENGINES.values()}
        return replace(self, contact=contact, **plants)


def with_fields(settings: Any, values: dict[str, Any]) -> Any:
    """``settings`` (a dataclass) with the fields named in ``values`` replaced; a ValueError
    names an unknown field with the valid ones, or a value the settings refuse."""
    names = tuple(f.name for f in fields(settings))
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ValueError(f"unknown {type(settings).__name__} field(s) {', '.join(unknown)}; "
                         f"valid: {', '.join(names)}")
    return replace(settings, **values)


@dataclass(frozen=True)
class Task:
    """The MPC's object reference, and for a free object its target over time."""

    reference: Reference
    targets: metrics.Targets | None  # free object: times -> (quaternions, positions)


def make_task(system: System, config: RunConfig) -> Task:
    """The object reference of ``config.task`` and the target it implies."""
    q0 = system.q0
    if config.task == "goal":
        if not system.free_object:
            raise ValueError(f"task 'goal' needs a free object; {system.name} has a hinge")
        rotation = pin.Quaternion(q0[system.object_q[3:]]).toRotationMatrix()
        axis = system.up if config.goal_axis is None else np.asarray(config.goal_axis, float)
        axis = axis / np.linalg.norm(axis)
        goal = pin.Quaternion(pin.exp3(config.goal_angle * axis) @ rotation).coeffs()
        position = q0[system.object_q[:3]].copy()

        def held(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return np.tile(goal, (len(times), 1)), np.tile(position, (len(times), 1))

        return Task(GoalPose(system, position, goal), held)
    reference = YawRate(system, config.rate)
    if not system.free_object:
        return Task(reference, None)
    rotation = pin.Quaternion(q0[system.object_q[3:]]).toRotationMatrix()
    position = reference.position.copy()

    def turning(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        quaternions = [pin.Quaternion(pin.exp3(config.rate * t * system.up) @ rotation).coeffs()
                       for t in times]
        return np.array(quaternions).reshape(-1, 4), np.tile(position, (len(times), 1))

    return Task(reference, turning)


def start_configuration(system: System, config: RunConfig, rng: np.random.Generator) -> np.ndarray:
    """``system.q0`` with the seeded posture perturbation and Euler-angle disturbance."""
    q = system.q0.copy()
    hand = q[system.hand_q] + config.posture_noise * rng.standard_normal(system.nu)
    q[system.hand_q] = np.clip(hand, system.model.lowerPositionLimit[system.hand_q],
                               system.model.upperPositionLimit[system.hand_q])
    if system.free_object and config.euler_disturbance > 0.0:
        angles = config.euler_disturbance * rng.standard_normal(3)
        rotation = pin.Quaternion(q[system.object_q[3:]]).toRotationMatrix()
        q[system.object_q[3:]] = pin.Quaternion(pin.rpy.rpyToMatrix(angles) @ rotation).coeffs()
    return q


def configuration_noise(system: System, scale: float, rng: np.random.Generator
                        ) -> Callable[[np.ndarray], np.ndarray]:
    """Noise on a configuration: hand joints, object position and quaternion."""

    def noisy(q: np.ndarray) -> np.ndarray:
        q = np.array(q, dtype=float)
        q[system.hand_q] += scale * JOINT_NOISE * rng.standard_normal(system.nu)
        if system.free_object:
            position, quaternion = system.object_q[:3], system.object_q[3:]
            q[position] += scale * POSITION_NOISE * rng.standard_normal(3)
            perturbed = q[quaternion] + scale * QUATERNION_NOISE * rng.standard_normal(4)
            q[quaternion] = perturbed / np.linalg.norm(perturbed)
        return q

    return noisy


def measurement(system: System, scale: float, rng: np.random.Generator
                ) -> Callable[[Observation], Observation] | None:
    """Per-step noise on the measured hand joints, object position and quaternion."""
    if scale <= 0.0:
        return None
    noisy = configuration_noise(system, scale, rng)

    def measure(obs: Observation) -> Observation:
        return replace(obs, q=noisy(obs.q))

    return measure


class NoisyStateMPC:
    """The MPC, planning from a noisy copy of the measured configuration.

    Delegates everything to ``mpc`` except `step`, which perturbs ``q`` with
    `configuration_noise` first: noise on the MPC's state x only
    (``noise_target="mpc"``), the controller keeps the true measurement.
    """

    def __init__(self, mpc: ContactImplicitMPC, noisy: Callable[[np.ndarray], np.ndarray]) -> None:
        self._mpc = mpc
        self._noisy = noisy

    def step(self, q: np.ndarray, t: float) -> MPCResult:
        return self._mpc.step(self._noisy(q), t)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._mpc, name)


def execute(config: RunConfig, out: Path | str | None = None, *,
            on_tick: Callable[[Observation, MPCResult, Any], None] | None = None,
            on_progress: Callable[[float], None] | None = None) -> dict[str, Any]:
    """Run ``config``; write the series as it goes and ``metrics.json`` at the end into
    ``out`` (nothing is written when it is None); return the metrics.

    ``on_tick(obs, plan, target)`` sees every tick (viewers); ``on_progress(t)``
    the simulated time (progress bars). Ctrl-C ends the run early with the
    status "interrupted": the rows and plans so far and their metrics are kept.
    """
    config.validate()
    out = None if out is None else Path(out)
    rng = np.random.default_rng(config.seed)
    system = load_system(config.system, contacts=config.contacts)
    task = make_task(system, config)
    mpc = ContactImplicitMPC(system, task.reference, config=config.mpc_config())
    q0 = start_configuration(system, config, rng)
    controller = (make_controller(config.controller, system, config.contact)
                  if config.torque_plant else None)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    recorder = SeriesWriter(out)

    def tick(obs: Observation, plan: MPCResult, target: Any) -> None:
        if on_tick is not None:
            on_tick(obs, plan, target)
        if on_progress is not None:
            on_progress(obs.t)

    start = time.perf_counter()
    try:
        if config.torque_plant:
            outcome = _run_torque_plant(system, mpc, controller, config, q0, rng, recorder,
                                        tick)
        else:
            outcome = run_loop(mpc, CQDCPlant(system, h=mpc.config.h), config.duration, q0=q0,
                               recorder=recorder, on_tick=tick)
    finally:
        recorder.close()
    wall = time.perf_counter() - start
    result = run_metrics(system, config, task, recorder, outcome, wall)
    result["mpc_config"] = _jsonable(asdict(mpc.config))  # as run: the system's defaults included
    if controller is not None and hasattr(controller, "params"):
        result["controller_params"] = _jsonable(asdict(controller.params))
    if out is not None:
        (out / "metrics.json").write_text(json.dumps(result, indent=2))
    return result


def _run_torque_plant(system: System, mpc: ContactImplicitMPC, controller: Any,
                      config: RunConfig, q0: np.ndarray, rng: np.random.Generator,
                      recorder: SeriesWriter, on_tick: Callable) -> LoopOutcome:
    """The loop on the run's torque engine (`sim.engines`), opened with its settings."""
    plant = plant_class(config.plant)
    options = {"gui": True} if config.gui else {}
    planner: Any = mpc
    measure = None
    if config.measurement_noise > 0.0 and config.noise_target == "mpc":
        planner = NoisyStateMPC(mpc, configuration_noise(system, config.measurement_noise, rng))
    else:
        measure = measurement(system, config.measurement_noise, rng)
    with plant(system, config.plant_settings(), seed=config.seed, **options) as env:
        return run_loop(planner, env, config.duration, controller=controller,
                        pd=JointPD(config.pd), q0=q0, mpc_period=config.mpc_period,
                        disturbances=config.disturbances,
                        measure=measure, recorder=recorder, on_tick=on_tick)


def run_metrics(system: System, config: RunConfig, task: Task, recorder: SeriesWriter,
                outcome: LoopOutcome, wall: float) -> dict[str, Any]:
    """The metrics of one run (see `metrics.series_metrics`), with how it ended and its timing."""
    result: dict[str, Any] = {"config": _jsonable(asdict(config)), "status": outcome.status,
                              "reason": outcome.reason, "simulated_s": outcome.simulated,
                              "wall_s": wall,
                              "realtime_factor": outcome.simulated / wall if wall > 0 else None,
                              "timing": outcome.timing.to_dict(),
                              "mpc_iterations": metrics.iteration_counts(
                                  recorder.plans.chunks(metrics.CHUNK_ROWS)),
                              "peak_torque_nm": float("nan"), "rms_torque_nm": float("nan"),
                              "machine": platform.processor() or platform.machine(),
                              # Runs repeat bit for bit on one BLAS kernel (see blas.py).
                              "blas_kernel": blas_kernel()}
    series, plans = recorder.series.chunks, recorder.plans.chunks
    result.update(metrics.series_metrics(system, series(metrics.CHUNK_ROWS),
                                         plans(metrics.CHUNK_ROWS), task.targets))
    if outcome.ticks > 0:
        noise = config.plant_settings().tactile_noise if config.torque_plant else 0.0
        result["agreement"] = {
            "motion": metrics.motion_agreement(system, series(metrics.CHUNK_ROWS),
                                               plans(metrics.CHUNK_ROWS), config.mpc_config().h,
                                               outcome.simulated / outcome.ticks),
            "force": {**metrics.force_agreement(series(metrics.CHUNK_ROWS), noise),
                      "planned_across_gap": metrics.planned_force_across_gap(
                          system, plans(metrics.CHUNK_ROWS))},
            "bodies": metrics.body_agreement(system, series(metrics.CHUNK_ROWS),
                                             plans(metrics.CHUNK_ROWS)),
            "moments": metrics.moment_agreement(system, series(metrics.CHUNK_ROWS),
                                                plans(metrics.CHUNK_ROWS))}
    return result


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def object_targets(system: System, config: RunConfig, times: np.ndarray) -> np.ndarray:
    """The object's target at ``times``: the commanded hinge angle, or the free object's pose."""
    targets = make_task(system, config).targets
    if targets is None:
        return config.rate * np.asarray(times)
    quaternions, positions = targets(np.asarray(times))
    return np.hstack([positions, quaternions])


REPLAY_FRAMES = 1000
"""The most frames of a run's replay and plots: 40 s at the replay's 25 fps, fewer frames a
second beyond (a long run's page and memory stay bounded)."""


def view_rows(out: Path, duration: float) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The rows of a run folder's series that its views draw, and each one's plan knots.

    Read a chunk at a time, keeping the rows ``1 / fps`` apart (the replay's rule,
    `viz.replay.keep_samples`) at the replay's rate or `REPLAY_FRAMES` over the run,
    whichever is fewer, and the last row."""
    from ..recording import iter_series
    from ..viz.replay import FPS

    period = max(1.0 / FPS, duration / REPLAY_FRAMES) * (1 - 1e-9)
    names = ["t", "q", "phi", "tactile_true", "planned_forces"]
    kept: list[np.ndarray] = []  # copies: a view would keep its whole chunk alive
    last_kept, last = None, None
    for chunk in iter_series(out / SeriesWriter.SERIES_FILE):
        rows = []
        for k, t in enumerate(chunk["t"]):
            if last_kept is None or t - last_kept >= period:
                rows.append(k)
                last_kept = t
        kept.append(np.array(chunk[names][rows]))
        last = np.array(chunk[names][-1:])
    if last is not None and last["t"][0] != last_kept:
        kept.append(last)
    table = np.concatenate(kept) if kept else None
    series = ({name: np.array(table[name]) for name in names} if table is not None
              else {"t": np.zeros(0)})
    plan_times, plan_xs = [], []
    for chunk in iter_series(out / SeriesWriter.PLANS_FILE):
        plan_times.append(chunk["t"].copy())  # a view would keep its whole chunk
    starts = np.concatenate(plan_times) if plan_times else np.zeros(0)
    wanted = np.clip(np.searchsorted(starts, series["t"], side="right") - 1, 0, None)
    offset = 0
    for chunk in iter_series(out / SeriesWriter.PLANS_FILE):
        hit = (wanted >= offset) & (wanted < offset + chunk.size)
        plan_xs.append((np.flatnonzero(hit), chunk["xs"][wanted[hit] - offset]))
        offset += chunk.size
    xs = np.zeros((series["t"].size, *chunk["xs"].shape[1:])) if plan_xs else np.zeros(0)
    for where, values in plan_xs:
        xs[where] = values
    return series, xs


def write_views(out: Path | str) -> list[Path]:
    """The replay and plots of a run folder written by `execute` (from its series and
    ``metrics.json``): ``replay.html``, the finger gaiting plot and, for a free
    object, its tracking errors. Returns the written paths."""
    from ..viz import plots
    from ..viz.replay import write_replay
    from ..viz.scene import contact_points

    out = Path(out)
    run = json.loads((out / "metrics.json").read_text())
    config = config_from_dict(run["config"])
    system = load_system(config.system, contacts=config.contacts)
    series, plan_xs = view_rows(out, run["simulated_s"])
    times = series["t"]
    if times.size < 2:
        return []
    qs = series["q"]
    padded = {}
    for name in ("tactile_true", "planned_forces"):
        forces = np.zeros((times.size, len(system.pair_names), 3))
        forces[:, system.fingertip_pairs] = series[name]
        padded[name] = forces
    points = np.array([contact_points(system, q) for q in qs])
    written = [write_replay(
        system, qs, times, out / "replay.html", contact_points=points,
        forces=padded["tactile_true"], planned_forces=padded["planned_forces"],
        plans=plan_xs, targets=object_targets(system, config, times), fps=None,
        title=f"{config.system}: {config.controller} controller on {config.plant}")]
    yaw = metrics.object_yaw(system, qs)
    written += plots.finger_gaiting(out, times, series["phi"], yaw,
                                    title=f"{config.system}: finger gaiting ({config.controller})")
    targets = make_task(system, config).targets
    if targets is not None:
        written += plots.tracking_errors(
            out, times, *metrics.tracking_errors(system, qs, times, targets),
            [(d.start, d.end) for d in config.disturbances])
    return written


def config_from_dict(values: dict[str, Any]) -> RunConfig:
    """The `RunConfig` recorded in a run's metrics.json."""
    values = dict(values)
    values["disturbances"] = tuple(
        Disturbance(d["target"], d["start"], d["end"], tuple(d["force"]),
                    None if d.get("torque") is None else tuple(d["torque"]))
        for d in values.get("disturbances", ()))
    values["bullet"] = PyBulletSettings(**values["bullet"])
    if "mujoco" in values:  # runs recorded before the MuJoCo plant have none
        values["mujoco"] = MuJoCoSettings(**{k: tuple(v) if isinstance(v, list) else v
                                             for k, v in values["mujoco"].items()})
    if "drake" in values:  # nor before the Drake plant
        values["drake"] = DrakeSettings(**values["drake"])
    values["pd"] = JointPDParams(**values["pd"])
    if values.get("goal_axis") is not None:
        values["goal_axis"] = tuple(values["goal_axis"])
    if values.get("contact") is not None:
        values["contact"] = ContactControllerParams(**values["contact"])
    if values.get("mpc") is not None:
        mpc = {k: tuple(v) if isinstance(v, list) else v for k, v in values["mpc"].items()}
        values["mpc"] = MPCConfig(**mpc)
    return RunConfig(**values)
