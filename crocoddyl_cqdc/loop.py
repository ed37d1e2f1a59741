"""Closed-loop runs of the MPC on a plant.

- `run_closed_loop`: a displacement plant (the CQDC model): ``mpc.step(q, t)``
  on the plant's configuration every ``h``, the first planned input applied;
  the log holds plain arrays.
- `run_torque_loop`: a torque plant (PyBullet): the paper's cascade of the
  MPC (20 Hz), a low-level controller (100 Hz) and the joint PD (1 kHz),
  writing its time series as it goes.

`crocoddyl_cqdc.metrics` turns the logs into the paper's metrics.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .control import JointPD, JointTarget, LowLevelController
from .planning import ContactImplicitMPC, MPCResult
from .recording import SeriesWriter
from .sim import CQDCPlant, Observation, Plant
from .systems.allegro import fingertip_pairs


@dataclass(frozen=True)
class ClosedLoopLog:
    """A closed-loop run of ``steps`` MPC steps; row ``k`` of the per-step arrays is step k.

    ``q[k]`` is the plant's configuration at ``times[k]`` (``steps + 1`` rows);
    ``u[k]`` the applied input; ``phi[k]``, ``forces[k]`` and ``points[k]`` the
    plant's signed distances (at ``q[k]``), contact forces and witness points on
    the object of step k; ``cost[k]``, ``solve_time[k]``
    the MPC's cost and wall time.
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
            "forces": self.forces, "points": self.points, "cost": self.cost, "solve_time": self.solve_time,
            "pair_names": list(self.pair_names),
        }


def run_closed_loop(mpc: ContactImplicitMPC, plant: CQDCPlant, steps: int,
                    q0: np.ndarray | None = None, t0: float = 0.0,
                    callback: Callable[[int, MPCResult], None] | None = None,
                    on_step: Callable[[int, MPCResult, np.ndarray], None] | None = None
                    ) -> ClosedLoopLog:
    """Run ``steps`` MPC steps from ``q0`` (default ``system.q0``), one plant step each.

    ``callback(k, result)``, if given, sees every MPC result (progress bars, viewers);
    ``on_step(k, result, q)`` every finished step, with the plant's new
    configuration (its `phi`, `forces`, `points` are the step's): a recorder
    that writes as the run goes keeps what ran if a later step raises.
    """
    system = mpc.system
    h = mpc.config.h
    if abs(plant.h - h) > 1e-12:
        raise ValueError(f"the plant steps {plant.h} s and the MPC plans steps of {h} s: "
                         "build the plant with h=mpc.config.h")
    q = np.array(system.q0 if q0 is None else q0, dtype=float)
    n_pairs = len(plant.pair_names)
    qs = np.empty((steps + 1, system.nq))
    us = np.empty((steps, system.nu))
    phi = np.empty((steps, n_pairs))
    forces = np.empty((steps, n_pairs, 3))
    points = np.empty((steps, n_pairs, 3))
    cost = np.empty(steps)
    solve_time = np.empty(steps)
    qs[0] = q
    for k in range(steps):
        result = mpc.step(q, t0 + k * h)
        if callback is not None:
            callback(k, result)
        us[k] = result.u0
        cost[k] = result.cost
        solve_time[k] = result.solve_time
        q = plant.transition(q, result.u0)
        phi[k] = plant.phi
        forces[k] = plant.forces
        points[k] = plant.points
        qs[k + 1] = q
        if on_step is not None:
            on_step(k, result, q)
    return ClosedLoopLog(
        times=t0 + h * np.arange(steps + 1), q=qs, u=us, phi=phi, forces=forces, points=points,
        cost=cost, solve_time=solve_time, pair_names=plant.pair_names,
    )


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
    """Wall time spent in each part of a torque loop [s]."""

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


@dataclass
class LoopOutcome:
    """How a torque loop ended: ``status`` "ok", "diverged" or "mpc_error", with a reason."""

    status: str
    reason: str
    ticks: int
    simulated: float
    timing: LoopTiming
    plans: list[MPCResult] = field(repr=False)
    peak_torque: float
    rms_torque: float


def run_torque_loop(mpc: ContactImplicitMPC, controller: LowLevelController, pd: JointPD,
                    plant: Plant, duration: float, *, q0: np.ndarray | None = None,
                    mpc_period: float = 0.05, disturbances: tuple[Disturbance, ...] = (),
                    measure: Callable[[Observation], Observation] | None = None,
                    recorder: SeriesWriter | None = None,
                    on_tick: Callable[[Observation, MPCResult, JointTarget], None] | None = None,
                    ) -> LoopOutcome:
    """The paper's cascade on a torque plant: MPC every ``mpc_period`` (20 Hz), the
    low-level ``controller`` every ``controller.dt`` (100 Hz), the joint PD and the
    plant every ``plant.dt`` (1 kHz), for ``duration`` seconds from ``q0``.

    ``measure`` turns the plant's observation into what the MPC and the
    controller see (sensor noise); disturbances are applied on the plant.
    Every controller tick appends a row to ``recorder`` (true state,
    measured forces, planned forces, targets, fingertip distances and
    sliding speeds, the latest solve time). A diverging plant or an MPC
    error ends the run with its status and a one-line reason; what was
    recorded is kept.
    """
    system = mpc.system
    tick = controller.dt
    plant_steps = int(round(tick / plant.dt))
    mpc_ticks = int(round(mpc_period / tick))
    if abs(plant_steps * plant.dt - tick) > 1e-9 or abs(mpc_ticks * tick - mpc_period) > 1e-9:
        raise ValueError(f"the rates must nest: plant dt {plant.dt}, controller dt {tick}, "
                         f"MPC period {mpc_period}")
    ticks = int(round(duration / tick))
    fingertips = fingertip_pairs(mpc.pair_names)
    hand_q, hand_v = system.hand_q, system.hand_v
    timing = LoopTiming()
    start = time.perf_counter()
    obs = plant.reset(system.q0 if q0 is None else q0)
    seen = measure(obs) if measure is not None else obs
    target = controller.reset(seen)
    plans: list[MPCResult] = []
    plan: MPCResult | None = None
    status, reason = "ok", ""
    torque_peak, torque_square, torque_count = 0.0, 0.0, 0
    tick_count = 0
    for k in range(ticks):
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
            plans.append(plan)
        t0 = time.perf_counter()
        target = controller.update(seen, plan)
        t1 = time.perf_counter()
        timing.controller += t1 - t0
        mass, gravity = plant.hand_mass_matrix(), plant.hand_gravity()
        timing.pd += time.perf_counter() - t1
        tau = np.zeros(system.nu)
        for j in range(plant_steps):
            t_step = t + j * plant.dt
            t0 = time.perf_counter()
            blocked = plant.blocked_directions(obs.q) if pd.needs_contacts else None
            tau = pd.torque(obs.q[hand_q], obs.v[hand_v], target, t_step, mass, gravity, blocked)
            t1 = time.perf_counter()
            for disturbance in disturbances:
                if disturbance.active(t_step):
                    plant.apply_force(disturbance.target, disturbance.force, disturbance.torque)
            obs = plant.step(tau)
            timing.pd += t1 - t0
            timing.plant += time.perf_counter() - t1
            applied = plant.last_torque  # after the plant's clamp
            torque_peak = max(torque_peak, float(np.max(np.abs(applied))))
            torque_square += float(applied @ applied)
            torque_count += applied.size
        t0 = time.perf_counter()
        contacts = plant.fingertip_contacts()
        timing.plant += time.perf_counter() - t0
        tick_count = k + 1
        if recorder is not None:
            recorder.append(t + tick, q=obs.q, v=obs.v, tactile=seen.tactile,
                            tactile_true=obs.tactile,
                            planned_forces=plan.interpolator.forces(t + tick)[fingertips],
                            q_d=target.position(t + tick), tau=tau, phi=contacts.phi,
                            points=contacts.point_on_object,
                            slip=np.linalg.norm(contacts.tangential_velocity, axis=1),
                            solve_time=solve_time)
        if on_tick is not None:
            on_tick(obs, plan, target)
        problem = plant.divergence()
        if problem is not None:
            status, reason = "diverged", f"simulation diverged: {problem}"
            break
    timing.total = time.perf_counter() - start
    return LoopOutcome(status=status, reason=reason, ticks=tick_count,
                       simulated=tick_count * tick, timing=timing, plans=plans,
                       peak_torque=torque_peak,
                       rms_torque=float(np.sqrt(torque_square / max(torque_count, 1))))
