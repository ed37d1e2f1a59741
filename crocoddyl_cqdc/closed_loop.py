"""Closed-loop runs of the MPC on a plant, and the metrics of the paper's figures.

`run_closed_loop` calls ``mpc.step(q, t)`` on the plant's measured
configuration every ``h`` and applies the first planned input; the log holds
plain arrays. The metrics: object yaw about the vertical (`object_yaw`),
contact events per contact pair (`contact_events`; the paper's Fig. 6 calls
``phi < 3 mm`` contact, `CONTACT_THRESHOLD`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import pinocchio as pin

from .mpc import ContactImplicitMPC, MPCResult
from .plant import CQDCPlant
from .references import FINGERS, up_axis
from .scenes import FINGERTIP_GEOMETRIES
from .systems import System

CONTACT_THRESHOLD = 3e-3
"""A pair is in contact when its signed distance is below this [m] (paper, Fig. 6)."""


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
        q = plant.step(q, result.u0)
        phi[k] = plant.phi
        forces[k] = plant.forces
        points[k] = plant.points
        qs[k + 1] = q
    return ClosedLoopLog(
        times=t0 + h * np.arange(steps + 1), q=qs, u=us, phi=phi, forces=forces, points=points,
        cost=cost, solve_time=solve_time, pair_names=plant.pair_names,
    )


def object_yaw(system: System, qs: np.ndarray) -> np.ndarray:
    """The object's accumulated rotation about the world's vertical [rad], per row of ``qs``.

    RotZ: the hinge angle. Free: the sum of the vertical components of the
    rotation vectors between successive orientations (unwrapped yaw).
    """
    qs = np.atleast_2d(qs)
    if system.kind == "RotZ":
        return qs[:, system.object_q[0]].copy()
    up = up_axis(system)
    rotations = [pin.Quaternion(q[system.object_q[3:]]).normalized().toRotationMatrix() for q in qs]
    increments = [pin.log3(r1 @ r0.T) @ up for r0, r1 in pairwise(rotations)]
    return np.concatenate([[0.0], np.cumsum(increments)])


def pair_labels(pair_names: tuple[str, ...] | list[str]) -> list[str]:
    """A short label per contact pair: the finger for a fingertip pair, else the
    other geometry (``"object/other"`` names, as in ``system.pair_names``)."""
    fingers = dict(zip(FINGERTIP_GEOMETRIES, FINGERS, strict=True))
    return [fingers.get(other, other) for other in (name.split("/")[-1] for name in pair_names)]


def contact_events(contact: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Makes and breaks of contact per pair over a run.

    ``contact`` is a boolean (steps, n_pairs) array, for example
    ``log.phi < CONTACT_THRESHOLD``. A make is a step from False to True, a
    break the converse. Returns (makes, breaks), one count per pair.
    """
    change = np.diff(np.asarray(contact, dtype=int), axis=0)
    return (change == 1).sum(axis=0), (change == -1).sum(axis=0)
