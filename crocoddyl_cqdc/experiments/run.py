"""One closed-loop run, end to end: what `cqdc run` and every experiment execute.

`RunConfig` names everything a run depends on (system, controller, plant,
task, duration, seed, noise, disturbances, changes of the simulated
physics); `execute(config, out)` builds the system, the MPC, the low-level
controller and the plant, runs the loop, and writes into ``out`` as it goes:

- ``timeseries.csv``: one row per controller tick (100 Hz on PyBullet, per
  step on the CQDC plant), flushed every second of simulated time;
- at the end ``log.npz`` (the same series, plus the MPC's plans) and
  ``metrics.json`` (`run_metrics`), whose ``status`` says how the run ended.

The seed draws a small perturbation of the hand's start posture and the
tactile (and measurement) noise, so two runs with the same seed are
identical and runs with different seeds sample the chaos of the contacts.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .. import metrics
from ..blas import blas_kernel
from ..control import CONTROLLERS, JointPD, JointPDParams, controller_parameters, make_controller
from ..loop import Disturbance, LoopOutcome, LoopTiming, run_closed_loop, run_torque_loop
from ..planning import (ContactImplicitMPC, GoalPose, MPCConfig, MPCResult, Reference, YawRate,
                        default_config)
from ..recording import SeriesWriter
from ..sim import CQDCPlant, Observation
from ..sim.settings import PyBulletSettings
from ..systems import SYSTEM_NAMES, System, load_system
from ..systems.allegro import fingertip_pairs

PLANTS = ("pybullet", "cqdc")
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


@dataclass(frozen=True)
class RunConfig:
    """Everything one closed-loop run depends on.

    `task` "yaw" commands the object's yaw rate `rate` about the vertical;
    "goal" (free object only) an SO(3) goal `goal_angle` about the vertical
    from the start, held. `posture_noise` is the standard deviation of the
    seeded perturbation of the start posture [rad]; `tactile_noise` of the
    tactile forces [N]. `measurement_noise` scales the per-step noise of the
    measured hand joints, object position and quaternion (multiples of
    `JOINT_NOISE`, `POSITION_NOISE`, `QUATERNION_NOISE`); `euler_disturbance`
    is the standard deviation of a one-off perturbation of the free object's
    Euler angles at the start [rad]. `noise_target` says who sees the
    measurement noise (`NOISE_TARGETS`): "all" (default: the MPC and the
    controller, every controller tick) or "mpc" (the MPC's state only, every
    MPC step; the controller sees the true state). `bullet` overrides fields
    of `PyBulletSettings`; `pd` of the joint PD's `JointPDParams` (e.g.
    ``{"prediction": "contact"}``); `controller_params` are the low-level
    controller's keyword arguments (for "contact", fields of
    `ContactControllerParams`, e.g. ``{"w_qd": 5.0}``; its ``torque_limit``
    defaults to the plant's); `mpc` fields of the MPC's configuration.
    """

    system: str = "rotz_sphere"
    controller: str = "contact"
    plant: str = "pybullet"
    duration: float = 10.0
    seed: int = 0
    task: str = "yaw"
    rate: float = 0.79
    goal_angle: float = np.pi / 2
    posture_noise: float = 0.01
    tactile_noise: float = 0.05
    measurement_noise: float = 0.0
    noise_target: str = "all"
    euler_disturbance: float = 0.0
    link_contacts: bool = False
    disturbances: tuple[Disturbance, ...] = ()
    bullet: dict[str, Any] = field(default_factory=dict)
    pd: dict[str, Any] = field(default_factory=dict)
    controller_params: dict[str, Any] = field(default_factory=dict)
    mpc: dict[str, Any] = field(default_factory=dict)
    gui: bool = False

    def validate(self) -> None:
        """Raise ValueError naming an unknown system, controller, plant or task."""
        for what, value, valid in (("system", self.system, SYSTEM_NAMES),
                                   ("controller", self.controller, tuple(CONTROLLERS)),
                                   ("plant", self.plant, PLANTS), ("task", self.task, TASKS),
                                   ("noise_target", self.noise_target, NOISE_TARGETS)):
            if value not in valid:
                raise ValueError(f"unknown {what} {value!r}; valid: {', '.join(valid)}")
        if not (np.isfinite(self.duration) and self.duration > 0.0):
            raise ValueError(f"duration must be positive and finite, got {self.duration}")
        for name in ("rate", "goal_angle"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)}")
        for name in ("posture_noise", "tactile_noise", "measurement_noise", "euler_disturbance"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be >= 0 and finite, got {value}")
        for what, given, valid in (("PyBullet", self.bullet, _field_names(PyBulletSettings)),
                                   ("joint PD", self.pd, _field_names(JointPDParams)),
                                   ("MPC", self.mpc, _field_names(MPCConfig)),
                                   (f"{self.controller} controller", self.controller_params,
                                    controller_parameters(self.controller))):
            unknown = sorted(set(given) - set(valid))
            if unknown:
                raise ValueError(f"unknown {what} parameter(s) {', '.join(unknown)}; "
                                 f"valid: {', '.join(valid)}")
        # Their values too, before anything is built (each raises ValueError naming one).
        PyBulletSettings(**self.bullet)
        JointPDParams(**self.pd)
        if self.mpc:
            system = load_system(self.system, link_contacts=self.link_contacts)
            default_config(system, **self.mpc).validate(system)


def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class Task:
    """The MPC's object reference and the object's target over time (for the errors)."""

    reference: Reference
    quaternion: Callable[[float], np.ndarray] | None  # free object: target orientation at t
    position: np.ndarray | None  # free object: target position


def make_task(system: System, config: RunConfig) -> Task:
    """The object reference of ``config.task`` and the target it implies."""
    q0 = system.q0
    if config.task == "goal":
        if not system.free_object:
            raise ValueError(f"task 'goal' needs a free object; {system.name} has a hinge")
        rotation = pin.Quaternion(q0[system.object_q[3:]]).toRotationMatrix()
        goal = pin.Quaternion(pin.exp3(config.goal_angle * system.up) @ rotation).coeffs()
        return Task(GoalPose(system, q0[system.object_q[:3]], goal), lambda t: goal,
                    q0[system.object_q[:3]].copy())
    reference = YawRate(system, config.rate)
    if not system.free_object:
        return Task(reference, None, None)
    rotation = pin.Quaternion(q0[system.object_q[3:]]).toRotationMatrix()

    def turning(t: float) -> np.ndarray:
        return pin.Quaternion(pin.exp3(config.rate * t * system.up) @ rotation).coeffs()

    return Task(reference, turning, reference.position.copy())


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
    """Run ``config``; write the time series, ``log.npz`` and ``metrics.json`` into
    ``out`` (nothing is written when it is None); return the metrics.

    ``on_tick(obs, plan, target)`` sees every controller tick (viewers);
    ``on_progress(t)`` the simulated time (progress bars).
    """
    config.validate()
    out = None if out is None else Path(out)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(config.seed)
    system = load_system(config.system, link_contacts=config.link_contacts)
    task = make_task(system, config)
    mpc = ContactImplicitMPC(system, task.reference,
                             config=default_config(system, **config.mpc))
    q0 = start_configuration(system, config, rng)
    recorder = SeriesWriter(None if out is None else out / "timeseries.csv")
    controller = run_controller(system, config) if config.plant == "pybullet" else None
    start = time.perf_counter()
    try:
        if config.plant == "pybullet":
            outcome = _run_pybullet(system, mpc, controller, config, q0, rng, recorder, on_tick,
                                    on_progress)
        else:
            outcome = _run_cqdc(system, mpc, config, q0, recorder, on_progress)
    finally:
        recorder.close()
    wall = time.perf_counter() - start
    series = recorder.arrays()
    result = run_metrics(system, config, task, series, outcome, wall)
    result["mpc_config"] = _jsonable(asdict(mpc.config))  # as run: the system's defaults included
    if is_dataclass(getattr(controller, "params", None)):
        result["controller_params"] = _jsonable(asdict(controller.params))  # as run, likewise
    if out is not None:
        plans = outcome.plans
        recorder.save_npz(out / "log.npz",
                          plan_times=np.array([p.t for p in plans]),
                          plan_xs=np.array([p.xs for p in plans]),
                          plan_forces=np.array([p.forces for p in plans]),
                          pair_names=np.array(mpc.pair_names))
        (out / "metrics.json").write_text(json.dumps(result, indent=2))
    return result


def bullet_settings(config: RunConfig) -> PyBulletSettings:
    """The PyBullet plant's settings of a run."""
    return PyBulletSettings(**{"tactile_noise": config.tactile_noise, **config.bullet})


def run_controller(system: System, config: RunConfig):
    """The low-level controller of a PyBullet run: the system's defaults, then ``config``'s."""
    # The contact controller limits its force references to what the plant's actuators give.
    actuators = ({"torque_limit": bullet_settings(config).torque_limit}
                 if config.controller == "contact" else {})
    return make_controller(config.controller, system, **{**actuators, **config.controller_params})


def _run_pybullet(system: System, mpc: ContactImplicitMPC, controller: Any, config: RunConfig,
                  q0: np.ndarray, rng: np.random.Generator, recorder: SeriesWriter,
                  on_tick: Callable | None, on_progress: Callable[[float], None] | None
                  ) -> LoopOutcome:
    from ..sim.bullet import PyBulletEnv

    settings = bullet_settings(config)
    pd = JointPD(JointPDParams(**config.pd))

    def tick(obs: Observation, plan: MPCResult, target: Any) -> None:
        if on_tick is not None:
            on_tick(obs, plan, target)
        if on_progress is not None:
            on_progress(obs.t)

    planner: Any = mpc
    measure = None
    if config.measurement_noise > 0.0 and config.noise_target == "mpc":
        planner = NoisyStateMPC(mpc, configuration_noise(system, config.measurement_noise, rng))
    else:
        measure = measurement(system, config.measurement_noise, rng)
    with PyBulletEnv(system, settings, gui=config.gui, seed=config.seed) as env:
        return run_torque_loop(planner, controller, pd, env, config.duration, q0=q0,
                               disturbances=config.disturbances, measure=measure,
                               recorder=recorder, on_tick=tick)


def _run_cqdc(system: System, mpc: ContactImplicitMPC, config: RunConfig, q0: np.ndarray,
              recorder: SeriesWriter, on_progress: Callable[[float], None] | None
              ) -> LoopOutcome:
    """The MPC on its own model (kappa 1e4): no low-level controller, no sensing noise.

    One row per MPC step, written as it goes; a failing MPC or model step ends
    the run with its status, keeping the rows before it.
    """
    h = mpc.config.h
    plant = CQDCPlant(system, h=h)
    fingertips = fingertip_pairs(mpc.pair_names)
    plans: list[MPCResult] = []
    start = time.perf_counter()

    def record(k: int, plan: MPCResult, q: np.ndarray) -> None:
        plans.append(plan)
        recorder.append((k + 1) * h, q=q, tactile=plant.forces[fingertips],
                        planned_forces=plan.forces[0][fingertips], phi=plant.phi[fingertips],
                        u=plan.u0, solve_time=plan.solve_time)
        if on_progress is not None:
            on_progress((k + 1) * h)

    status, reason = "ok", ""
    try:
        run_closed_loop(mpc, plant, int(round(config.duration / h)), q0=q0, on_step=record)
    except ValueError as error:
        status = "mpc_error"
        reason = f"MPC or model failed at t = {len(plans) * h:.2f} s: {error}"
    timing = LoopTiming(mpc=float(sum(p.solve_time for p in plans)),
                        total=time.perf_counter() - start)
    timing.plant = timing.total - timing.mpc
    return LoopOutcome(status=status, reason=reason, ticks=len(recorder),
                       simulated=len(recorder) * h, timing=timing, plans=plans,
                       peak_torque=float("nan"), rms_torque=float("nan"))


def _iteration_counts(plans: list[MPCResult]) -> dict[str, float]:
    """The solver iterations of the MPC's steps: mean, largest, share of steps with more than one."""
    counts = np.array([p.iterations for p in plans], dtype=float)
    if counts.size == 0:
        return {"mean": float("nan"), "max": float("nan"), "share_above_one": float("nan")}
    return {"mean": float(counts.mean()), "max": float(counts.max()),
            "share_above_one": float(np.mean(counts > 1))}


def run_metrics(system: System, config: RunConfig, task: Task, series: dict[str, np.ndarray],
                outcome: LoopOutcome, wall: float) -> dict[str, Any]:
    """The metrics of one run (see the README for each one's definition)."""
    result: dict[str, Any] = {"config": _jsonable(asdict(config)), "status": outcome.status,
                              "reason": outcome.reason, "simulated_s": outcome.simulated,
                              "wall_s": wall,
                              "realtime_factor": outcome.simulated / wall if wall > 0 else None,
                              "timing": outcome.timing.to_dict(),
                              "mpc_solve_ms": metrics.percentiles_ms(
                                  [p.solve_time for p in outcome.plans]),
                              "mpc_iterations": _iteration_counts(outcome.plans),
                              "peak_torque_nm": outcome.peak_torque,
                              "rms_torque_nm": outcome.rms_torque,
                              "machine": platform.processor() or platform.machine(),
                              # Runs repeat bit for bit on one BLAS kernel (see blas.py).
                              "blas_kernel": blas_kernel()}
    if len(series.get("t", ())) < 2:
        return result
    times, qs = series["t"], series["q"]
    yaw = metrics.object_yaw(system, qs)
    result["rotation_rad"] = float(yaw[-1] - yaw[0])
    result["rotation_speed_rad_s"] = float((yaw[-1] - yaw[0]) / (times[-1] - times[0]))
    result["contact_events"] = metrics.finger_contact_events(series["phi"])
    if "slip" in series:
        result["avg_slippage"] = metrics.slippage(series["phi"], series["slip"])
        result["avg_joint_speed_rad_s"] = float(np.mean(np.abs(series["v"][:, system.hand_v])))
    planned, measured = series["planned_forces"], series["tactile"]
    result["fingertip_force_n"] = {
        finger: {"planned_mean": float(np.mean(np.linalg.norm(planned[:, i], axis=1))),
                 "measured_mean": float(np.mean(np.linalg.norm(measured[:, i], axis=1)))}
        for i, finger in enumerate(metrics.FINGERS)}
    if task.quaternion is not None:
        targets = np.array([task.quaternion(t) for t in times])
        errors = metrics.orientation_errors(system, qs, targets)
        positions = np.linalg.norm(qs[:, system.object_q[:3]] - task.position, axis=1)
        result["orientation_error_rad"] = {"mean": float(errors.mean()), "final": float(errors[-1]),
                                           "max": float(errors.max())}
        result["position_error_m"] = {"mean": float(positions.mean()),
                                      "final": float(positions[-1]), "max": float(positions.max())}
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
    task = make_task(system, config)
    if task.quaternion is None:
        return config.rate * np.asarray(times)
    return np.array([np.concatenate([task.position, task.quaternion(t)]) for t in times])


def write_views(out: Path | str) -> list[Path]:
    """The replay and plots of a run folder written by `execute` (from its ``log.npz``
    and ``metrics.json``): ``replay.html``, the finger gaiting plot and, for a free
    object, its tracking errors. Returns the written paths."""
    from ..viz import plots
    from ..viz.replay import write_replay
    from ..viz.scene import contact_points

    out = Path(out)
    metrics_file = json.loads((out / "metrics.json").read_text())
    config = _config_from_dict(metrics_file["config"])
    system = load_system(config.system, link_contacts=config.link_contacts)
    log = np.load(out / "log.npz")
    times, qs = log["t"], log["q"]
    if times.size < 2:
        return []
    fingertips = fingertip_pairs(system.pair_names)
    padded = {}
    for name in ("tactile_true", "planned_forces"):
        if name in log.files:
            forces = np.zeros((times.size, len(system.pair_names), 3))
            forces[:, fingertips] = log[name]
            padded[name] = forces
    points = np.array([contact_points(system, q) for q in qs])
    plan = np.clip(np.searchsorted(log["plan_times"], times, side="right") - 1, 0, None)
    written = [write_replay(
        system, qs, times, out / "replay.html", contact_points=points,
        forces=padded.get("tactile_true", padded.get("tactile")),
        planned_forces=padded.get("planned_forces"), plans=log["plan_xs"][plan],
        targets=object_targets(system, config, times),
        title=f"{config.system}: {config.controller} controller on {config.plant}")]
    yaw = metrics.object_yaw(system, qs)
    written += plots.finger_gaiting(out, times, log["phi"], yaw,
                                    title=f"{config.system}: finger gaiting ({config.controller})")
    task = make_task(system, config)
    if task.quaternion is not None:
        targets = np.array([task.quaternion(t) for t in times])
        written += plots.tracking_errors(
            out, times, metrics.orientation_errors(system, qs, targets),
            np.linalg.norm(qs[:, system.object_q[:3]] - task.position, axis=1),
            [(d.start, d.end) for d in config.disturbances])
    return written


def _config_from_dict(values: dict[str, Any]) -> RunConfig:
    """The `RunConfig` recorded in a run's metrics.json."""
    values = dict(values)
    values["disturbances"] = tuple(
        Disturbance(d["target"], d["start"], d["end"], tuple(d["force"]),
                    None if d.get("torque") is None else tuple(d["torque"]))
        for d in values.get("disturbances", ()))
    return RunConfig(**values)
