"""Closed-loop runs of the MPC on a plant.

`run_closed_loop` calls ``mpc.step(q, t)`` on the plant's measured
configuration every ``h`` and applies the first planned input; the log holds
plain arrays (`crocoddyl_cqdc.metrics` turns them into the paper's metrics).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .planning import ContactImplicitMPC, MPCResult
from .sim import CQDCPlant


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
                    callback: Callable[[int, MPCResult], None] | None = None) -> ClosedLoopLog:
    """Run ``steps`` MPC steps from ``q0`` (default ``system.q0``), one plant step each.

    ``callback(k, result)``, if given, sees every MPC result (progress bars, viewers).
    """
    system = mpc.system
    h = mpc.config.h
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
    return ClosedLoopLog(
        times=t0 + h * np.arange(steps + 1), q=qs, u=us, phi=phi, forces=forces, points=points,
        cost=cost, solve_time=solve_time, pair_names=plant.pair_names,
    )
