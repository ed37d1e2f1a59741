"""The CQDC model used as the plant ("the world") in closed-loop experiments.

One step of the plant is one ``calc`` of an `ActionModelCQDC` with an empty
cost, at a stiffer ``kappa`` (default 1e4) than the planner's: closer to
hard contact, so the smoothing's force at a distance that the planner relies
on is mostly gone.

Another artefact stays: the model's convex (Anitescu) friction cone lets a
contact that slides at speed ``v_t`` act up to a gap of ``mu |v_t| h``, a few
millimetres for a fingertip sliding past the object at ``h = 0.1 s``. With
``substeps = n`` the plant takes ``n`` steps of ``h / n`` under ``u / n``
each, which thins that layer ``n``-fold.
"""

from __future__ import annotations

import crocoddyl
import numpy as np
import pinocchio as pin

from .._core import ActionModelCQDC
from ..systems import CONTACT_DISTANCE, System
from .plant import BodyContacts, FingertipContacts, Observation, PlantInput, axial_moments

PLANT_KAPPA = 1e4


class CQDCPlant:
    """Steps ``q -> q+`` of the CQDC model under commanded joint displacements ``u``.

    `transition(q, u)` is the model's step from any ``q``. As a `Plant`
    (``input = PlantInput.DISPLACEMENT``, ``dt = h``) it keeps its own
    configuration: `reset(q)`, then `step(u)`; its observation's velocity
    is the last step's ``dq / h`` and its tactile forces are the forces of
    the fingertip pairs; `fingertip_contacts` gives their distances, points
    and sliding velocities over the last step.

    After a step, `phi` holds the signed distances of the contact pairs at
    the configuration the step starts from, `forces` their contact forces on
    the object (world frame, averaged over the substeps), `points` the
    witness points on the object at the start configuration, and
    `barrier_status` the status of the model's Newton solves (the first that
    did not converge, else ``"converged"``).
    """

    def __init__(self, system: System, kappa: float = PLANT_KAPPA, h: float = 0.1,
                 substeps: int = 1) -> None:
        if substeps < 1:
            raise ValueError(f"substeps must be at least 1, got {substeps}")
        self.system = system
        self.h = float(h)
        self.substeps = int(substeps)
        self.model = ActionModelCQDC(system, crocoddyl.CostModelSum(system.state, system.nu),
                                     h / substeps, kappa)
        self.data = self.model.createData()
        self.pair_names = tuple(system.pair_names)
        self.phi = np.full(len(self.pair_names), np.inf)
        self.forces = np.zeros((len(self.pair_names), 3))
        self.points = np.zeros((len(self.pair_names), 3))
        self.jacobians = np.zeros((len(self.pair_names), 3, system.nv))
        self.normals = np.zeros((len(self.pair_names), 3))
        self.barrier_status = ""
        self.input = PlantInput.DISPLACEMENT
        self._fingertips = system.fingertip_pairs
        self._q = system.q0.copy()
        self._start = self._q  # the last step's start, where `points` are
        self._v = np.zeros(system.nv)
        self._t = 0.0

    @property
    def kappa(self) -> float:
        return self.model.kappa

    @property
    def dt(self) -> float:
        return self.h

    def reset(self, q: np.ndarray) -> Observation:
        """Start at ``q``, at rest, time 0."""
        self._q = np.array(q, dtype=float)
        self._v = np.zeros(self.system.nv)
        self._t = 0.0
        self.forces = np.zeros_like(self.forces)
        return self.observe()

    def observe(self) -> Observation:
        return Observation(self._t, self._q.copy(), self._v.copy(),
                           self.forces[self._fingertips].copy())

    def step(self, command: np.ndarray) -> Observation:
        """One step of ``h`` from the plant's configuration under displacements ``command``."""
        q = self.transition(self._q, command)
        self._v = pin.difference(self.system.model, self._q, q) / self.h
        self._q = q
        self._t += self.h
        return self.observe()

    def fingertip_contacts(self) -> FingertipContacts:
        """The fingertip pairs at the last step's start: distances, witness points, normals
        (object to fingertip) and the velocity of each fingertip's point relative to the
        object's over the step (``dq / h``)."""
        tips = self._fingertips
        # The pairs' Jacobians give the object's point relative to the other body's.
        velocity = -np.einsum("kij,j->ki", self.jacobians[tips], self._v)
        normal = self.normals[tips]
        tangential = velocity - np.einsum("ki,ki->k", velocity, normal)[:, None] * normal
        points = self.points[tips]
        return FingertipContacts(self.phi[tips].copy(), np.full_like(points, np.nan), points.copy(),
                                 normal.copy(), velocity, tangential)

    def body_contacts(self) -> BodyContacts:
        """Per body of `allegro.BODIES`: the model's pair of it within ``CONTACT_DISTANCE``
        at the last step's start, the pair's force on the object and its moment about the
        object's task axis there (bodies without a pair: never, nothing)."""
        rows = self.system.body_pairs
        paired = rows >= 0
        near = np.zeros(rows.size, dtype=bool)
        near[paired] = self.phi[rows[paired]] < CONTACT_DISTANCE
        force = np.zeros((rows.size, 3))
        force[paired] = self.forces[rows[paired]]
        slots = list(np.flatnonzero(paired))
        moment = axial_moments(self.system, self._start, slots,
                               list(self.points[rows[paired]]), list(force[paired]), rows.size)
        return BodyContacts(near, force, moment)

    def divergence(self) -> str | None:
        """The model raises where it cannot step; a non-finite state is reported here."""
        return None if np.all(np.isfinite(self._q)) else "non-finite configuration"

    def transition(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The configuration after one step (``h`` seconds) from ``q`` under ``u``.

        The model raises if it cannot take the step (invalid ``q`` or ``u``,
        or no feasible velocity at a penetrating configuration).
        """
        q = np.asarray(q, dtype=float)
        u_sub = np.asarray(u, dtype=float) / self.substeps
        forces = np.zeros_like(self.forces)
        statuses = []
        for k in range(self.substeps):
            self.model.calc(self.data, q, u_sub)
            contacts = self.data.contacts
            if k == 0:
                self._start = q
                self.phi = np.array([c.phi for c in contacts])
                self.points = np.array([c.point_object for c in contacts])
                self.normals = np.array([c.normal for c in contacts])
                self.jacobians = np.array([c.jacobian for c in contacts])
            forces += np.array([c.force for c in contacts])
            statuses.append(self.data.barrier_status)
            q = np.array(self.data.xnext)
        self.forces = forces / self.substeps
        self.barrier_status = next((s for s in statuses if s != "converged"), "converged")
        return q
