"""The closed loop: the MPC on a plant, one loop for every kind of plant.

`run_loop` runs the paper's cascade on a torque plant (PyBullet): the MPC
every `MPC_PERIOD` (20 Hz), a low-level controller every ``controller.dt``
(100 Hz), the joint PD and the plant every ``plant.dt`` (1 kHz). On a
displacement plant (the CQDC model) the MPC's first input is the plant's
command, one MPC step per plant step. Either way a row per tick goes to a
`recording.SeriesWriter` as the run goes, so a run keeps what it computed
whatever ends it; `crocoddyl_cqdc.metrics` reads the metrics from that
series.

`run_closed_loop` is the same loop on the CQDC model, with its steps
returned as arrays (`ClosedLoopLog`) instead of written.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .control import JointPD, JointTarget, LowLevelController
from .control.pd import PinocchioHandDynamics, TactileBlocking
from .planning import ContactImplicitMPC, MPCResult
from .recording import SeriesWriter
from .sim import CQDCPlant, Observation, Plant, PlantInput

MPC_PERIOD = 0.05
"""The MPC's replanning period on a torque plant [s]: the paper's 20 Hz."""

TickCallback = Callable[[Observation, MPCResult, "JointTarget | np.ndarray"], None]


@dataclass(frozen=True)
class Disturbance:
    """A world-frame force (and torque) on ``target`` ("object", a finger name or a
    hand link) during ``[start, end)`` seconds of simulated time."""

    target: str
    start: float
    end: float
    force: tuple[float, float, float]
    torque: tuple[float, float, float] | None = None

    def active(self, t: float) -> bool:
        return self.start <= t < self.end


@dataclass
class LoopTiming:
    """Wall time spent in each part of a loop [s]."""

    plant: float = 0.0
    controller: float = 0.0
    pd: float = 0.0
    mpc: float = 0.0
    total: float = 0.0

    @property
    def python(self) -> float:
        """Everything else: recording, sensing glue, the loop itself."""
        return self.total - self.plant - self.controller - self.pd - self.mpc

    def to_dict(self) -> dict[str, float]:
        return {"plant_s": self.plant, "controller_s": self.controller, "pd_s": self.pd,
                "mpc_s": self.mpc, "python_s": self.python, "total_s": self.total}


@dataclass(frozen=True)
class LoopOutcome:
    """How a loop ended: ``status`` "ok", "diverged", "mpc_error" or "interrupted",
    with a one-line reason, after ``ticks`` ticks (``simulated`` seconds)."""

    status: str
    reason: str
    ticks: int
    simulated: float
    timing: LoopTiming


def run_loop(mpc: ContactImplicitMPC, plant: Plant, duration: float, *,
             controller: LowLevelController | None = None, pd: JointPD | None = None,
             q0: np.ndarray | None = None, mpc_period: float = MPC_PERIOD,
             disturbances: tuple[Disturbance, ...] = (),
             measure: Callable[[Observation], Observation] | None = None,
             recorder: SeriesWriter | None = None,
             on_tick: TickCallback | None = None) -> LoopOutcome:
    """Run the MPC on ``plant`` for ``duration`` seconds from ``q0`` (default ``system.q0``).

    A torque plant needs the low-level ``controller`` and the joint ``pd``; a
    displacement plant takes neither. ``measure`` turns the plant's
    observation into what the MPC and the controller see (sensor noise);
    disturbances are applied on a torque plant. Every tick appends a row to
    ``recorder`` (true state, measured and planned fingertip forces,
    fingertip distances, points, normals and sliding speeds, which hand
    bodies touch the object and their forces, the latest solve time; on a
    torque plant also the target and the torques; each new plan goes to
    ``recorder.plans``) and calls ``on_tick(obs, plan, target or input)``.
    A diverging plant, an MPC or model error, or Ctrl-C ends the run with
    its status and a one-line reason; what was recorded is kept.
    """
    torque = plant.input is PlantInput.TORQUE
    if torque and (controller is None or pd is None):
        raise ValueError("a torque plant needs a low-level controller and a joint PD")
    if not torque and (controller is not None or pd is not None):
        raise ValueError("a displacement plant takes the MPC's input: no controller or PD")
    if not torque and abs(plant.dt - mpc.config.h) > 1e-12:
        raise ValueError(f"the plant steps {plant.dt} s and the MPC plans steps of "
                         f"{mpc.config.h} s: build the plant with h=mpc.config.h")
    if torque and abs(pd.dt - plant.dt) > 1e-12:
        raise ValueError(f"the joint PD steps {pd.dt} s and the plant {plant.dt} s")
    tick = controller.dt if torque else plant.dt
    plant_steps = int(round(tick / plant.dt))
    mpc_ticks = int(round(mpc_period / tick)) if torque else 1
    if torque and (abs(plant_steps * plant.dt - tick) > 1e-9
                   or abs(mpc_ticks * tick - mpc_period) > 1e-9):
        raise ValueError(f"the rates must nest: plant dt {plant.dt}, controller dt {tick}, "
                         f"MPC period {mpc_period}")
    system = mpc.system
    hand_q, hand_v = system.hand_q, system.hand_v
    timing = LoopTiming()
    start = time.perf_counter()
    obs = plant.reset(system.q0 if q0 is None else q0)
    if torque:
        target = controller.reset(measure(obs) if measure is not None else obs)
        model_dynamics = (PinocchioHandDynamics(system) if pd.params.dynamics == "model"
                          else None)
        tactile_blocking = (TactileBlocking(system, pd.params.contact_force, pd.params.contact_gap,
                                            pd.params.stick)
                            if pd.needs_tactile else None)
    plan: MPCResult | None = None
    status, reason, ticks_done = "ok", "", 0
    try:
        for k in range(int(round(duration / tick))):
            t = k * tick
            seen = measure(obs) if measure is not None else obs
            solve_time = np.nan
            if k % mpc_ticks == 0:
                t0 = time.perf_counter()
                try:
                    plan = mpc.step(seen.q, t)
                except ValueError as error:
                    status, reason = "mpc_error", f"MPC failed at t = {t:.2f} s: {error}"
                    break
                timing.mpc += time.perf_counter() - t0
                solve_time = plan.solve_time
                if recorder is not None:
                    recorder.add_plan(plan)
            row: dict[str, np.ndarray | float] = {}
            if torque:
                t0 = time.perf_counter()
                target = controller.update(seen, plan)
                t1 = time.perf_counter()
                timing.controller += t1 - t0
                if model_dynamics is not None:  # the hand's own model at the measured q
                    mass, gravity = model_dynamics(seen.q)
                else:
                    mass, gravity = plant.hand_mass_matrix(), plant.hand_gravity()
                if tactile_blocking is not None:
                    tactile_blocking.update(seen.q)
                timing.pd += time.perf_counter() - t1
                peak, square = 0.0, 0.0
                for j in range(plant_steps):
                    t_step = t + j * plant.dt
                    t0 = time.perf_counter()
                    if tactile_blocking is not None:
                        blocked = tactile_blocking.rows(obs.tactile)
                    else:
                        blocked = plant.blocked_directions(obs.q) if pd.needs_contacts else None
                    tau = pd.torque(obs.q[hand_q], obs.v[hand_v], target, t_step, mass, gravity,
                                    blocked)
                    t1 = time.perf_counter()
                    for disturbance in disturbances:
                        if disturbance.active(t_step):
                            plant.apply_force(disturbance.target, disturbance.force,
                                              disturbance.torque)
                    obs = plant.step(tau)
                    timing.pd += t1 - t0
                    timing.plant += time.perf_counter() - t1
                    applied = plant.last_torque  # after the plant's clamp
                    peak = max(peak, float(np.max(np.abs(applied))))
                    square += float(applied @ applied)
                row = {"q_d": target.position(t + tick), "tau": tau, "torque_peak": peak,
                       "torque_square": square, "torque_samples": plant_steps * applied.size}
                if target.forces is not None:  # what the controller asked of the hand
                    row["reference_forces"] = target.forces
                command: JointTarget | np.ndarray = target
            else:
                command = plan.u0
                t0 = time.perf_counter()
                try:
                    obs = plant.step(command)
                except ValueError as error:
                    status, reason = "mpc_error", f"model step failed at t = {t:.2f} s: {error}"
                    break
                timing.plant += time.perf_counter() - t0
                row = {"u": command}
            t0 = time.perf_counter()
            contacts = plant.fingertip_contacts()
            bodies = plant.body_contacts()
            timing.plant += time.perf_counter() - t0
            if recorder is not None:
                recorder.append(t + tick, q=obs.q, v=obs.v, tactile=seen.tactile if torque else obs.tactile,
                                tactile_true=obs.tactile,
                                planned_forces=plan.fingertip_forces(t + tick), phi=contacts.phi,
                                points=contacts.point_on_object, normals=contacts.normal,
                                slip=np.linalg.norm(contacts.tangential_velocity, axis=1),
                                body_near=bodies.near, body_force=bodies.force,
                                body_moment=bodies.moment,
                                solve_time=solve_time, **row)
            ticks_done = k + 1  # after the row: an interrupted append leaves no count ahead
            if on_tick is not None:
                on_tick(obs, plan, command)
            problem = plant.divergence()
            if problem is not None:
                status, reason = "diverged", f"simulation diverged: {problem}"
                break
    except KeyboardInterrupt:
        status, reason = "interrupted", f"interrupted at t = {ticks_done * tick:.2f} s"
    timing.total = time.perf_counter() - start
    return LoopOutcome(status=status, reason=reason, ticks=ticks_done,
                       simulated=ticks_done * tick, timing=timing)


@dataclass(frozen=True)
class ClosedLoopLog:
    """A run of the MPC on the CQDC model, ``steps`` steps; row ``k`` is step k.

    ``q[k]`` is the plant's configuration at ``times[k]`` (``steps + 1`` rows);
    ``u[k]`` the applied input; ``phi[k]``, ``forces[k]`` and ``points[k]`` the
    plant's signed distances (at ``q[k]``), contact forces and witness points on
    the object of step k, one column per contact pair; ``cost[k]``,
    ``solve_time[k]`` the MPC's cost and wall time.
    """

    times: np.ndarray
    q: np.ndarray
    u: np.ndarray
    phi: np.ndarray
    forces: np.ndarray
    points: np.ndarray
    cost: np.ndarray
    solve_time: np.ndarray
    pair_names: tuple[str, ...]

    def to_dict(self) -> dict[str, object]:
        """Plain arrays (for ``np.savez`` or JSON after ``tolist``)."""
        return {
            "times": self.times, "q": self.q, "u": self.u, "phi": self.phi,
            "forces": self.forces, "points": self.points, "cost": self.cost,
            "solve_time": self.solve_time, "pair_names": list(self.pair_names),
        }


def run_closed_loop(mpc: ContactImplicitMPC, plant: CQDCPlant, steps: int,
                    q0: np.ndarray | None = None,
                    callback: Callable[[int, MPCResult], None] | None = None) -> ClosedLoopLog:
    """`run_loop` on the CQDC model for ``steps`` steps, its steps as arrays.

    ``callback(k, result)``, if given, sees every MPC result (progress bars,
    viewers). Raises ValueError if the MPC or the model fails.
    """
    rows: dict[str, list] = {name: [] for name in ("q", "u", "phi", "forces", "points", "cost",
                                                   "solve_time")}

    def collect(obs: Observation, plan: MPCResult, u: np.ndarray) -> None:
        if callback is not None:
            callback(len(rows["u"]), plan)
        for name, value in (("q", obs.q), ("u", u), ("phi", plant.phi), ("forces", plant.forces),
                            ("points", plant.points), ("cost", plan.cost),
                            ("solve_time", plan.solve_time)):
            rows[name].append(value)

    q_start = np.array(mpc.system.q0 if q0 is None else q0, dtype=float)
    outcome = run_loop(mpc, plant, steps * plant.dt, q0=q_start, on_tick=collect)
    if outcome.status != "ok":
        raise ValueError(outcome.reason)
    arrays = {name: np.array(values) for name, values in rows.items()}
    return ClosedLoopLog(times=plant.dt * np.arange(steps + 1),
                         q=np.vstack([q_start[None], arrays["q"]]), u=arrays["u"],
                         phi=arrays["phi"], forces=arrays["forces"], points=arrays["points"],
                         cost=arrays["cost"], solve_time=arrays["solve_time"],
                         pair_names=plant.pair_names)
