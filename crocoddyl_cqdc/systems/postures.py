"""How far each body of the hand is from the object, and hand postures that keep clear of it.

`body_clearances` measures, with coal, the signed distance between the
object's collision geometry and every body of `allegro.BODIES` (any pair of
convex shapes: no contact pair of the model is needed). `clear_posture`
moves a hand posture the least (in joint space) so that every body is at
least a clearance away from the object at its pose in ``q``: the scenes'
start postures go through it, so that a run starts from no penetration.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from . import allegro
from .kinematics import point_jacobian

CLEARANCE = 1e-3
"""The least distance [m] between the object and any hand body at a start posture."""


def _transform(placement: pin.SE3) -> coal.Transform3s:
    return coal.Transform3s(placement.rotation, placement.translation)


class _Distances:
    """Signed distances and their gradients in the hand joints, object fixed."""

    def __init__(self, model: pin.Model, geometry: pin.GeometryModel, object_geometry: str,
                 hand_v: np.ndarray) -> None:
        self.model, self.geometry = model, geometry
        self.data, self.geometry_data = model.createData(), pin.GeometryData(geometry)
        self.object = geometry.getGeometryId(object_geometry)
        self.bodies = [geometry.getGeometryId(allegro.body_geometry(b)) for b in allegro.BODIES]
        self.hand_v = np.asarray(hand_v)
        self.request = coal.DistanceRequest()
        self.request.enable_signed_distance = True

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``phi`` (B,) and ``dphi/dq_hand`` (B, 16) at ``q``."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)
        placements = self.geometry_data.oMg
        shape = self.geometry.geometryObjects[self.object]
        phi = np.empty(len(self.bodies))
        gradient = np.zeros((len(self.bodies), self.hand_v.size))
        for k, index in enumerate(self.bodies):
            body = self.geometry.geometryObjects[index]
            result = coal.DistanceResult()
            phi[k] = coal.distance(shape.geometry, _transform(placements[self.object]),
                                   body.geometry, _transform(placements[index]),
                                   self.request, result)
            point = np.asarray(result.getNearestPoint2())
            gap = point - np.asarray(result.getNearestPoint1())
            # From the object to the body; coal leaves the normal unset for a distant pair.
            normal = gap / np.linalg.norm(gap) if phi[k] > 1e-9 else np.asarray(result.normal)
            jacobian = pin.getJointJacobian(self.model, self.data, body.parentJoint, pin.WORLD)
            gradient[k] = normal @ point_jacobian(jacobian[:, self.hand_v], point)
        return phi, gradient


def body_clearances(system, q: np.ndarray) -> dict[str, float]:
    """The signed distance [m] of every body of `allegro.BODIES` to the object at ``q``."""
    return clearances(system.model, system.scene.collision_model, system.scene.object_geometry,
                      system.hand_v, q)


def clearances(model: pin.Model, geometry: pin.GeometryModel, object_geometry: str,
               hand_v: np.ndarray, q: np.ndarray) -> dict[str, float]:
    """`body_clearances` of a model not yet made a system."""
    phi, _ = _Distances(model, geometry, object_geometry, hand_v)(np.asarray(q, dtype=float))
    return dict(zip(allegro.BODIES, phi.tolist(), strict=True))


def clear_posture(model: pin.Model, geometry: pin.GeometryModel, object_geometry: str,
                  q: np.ndarray, hand_q: np.ndarray, hand_v: np.ndarray,
                  clearance: float = CLEARANCE, iterations: int = 50) -> np.ndarray:
    """``q`` with its hand joints moved the least so that every body they move is at least
    ``clearance`` from the object (within the joint limits); ``q`` itself if it already is.
    The palm does not move with the joints: the object's pose must keep it clear.

    Gauss-Newton on the violated distances: each iteration takes the least-norm joint step
    that brings the linearized distances of the bodies closer than the clearance to it.
    Raises ValueError if no posture is found.
    """
    distances = _Distances(model, geometry, object_geometry, hand_v)
    moved = np.array([geometry.geometryObjects[index].parentJoint != 0 for index in distances.bodies])
    q = np.array(q, dtype=float)
    lower, upper = model.lowerPositionLimit[hand_q], model.upperPositionLimit[hand_q]
    for _ in range(iterations):
        phi, gradient = distances(q)
        short = moved & (phi < clearance)
        if not short.any():
            return q
        # A little beyond the clearance, so that the linearization's error is covered.
        step = np.linalg.lstsq(gradient[short], 1.1 * clearance - phi[short], rcond=None)[0]
        q[hand_q] = np.clip(q[hand_q] + step, lower, upper)
    phi, _ = distances(q)
    worst = int(np.argmin(np.where(moved, phi, np.inf)))
    raise ValueError(f"no hand posture {clearance * 1e3:g} mm clear of {object_geometry}: "
                     f"{list(allegro.BODIES)[worst]} stays at {phi[worst] * 1e3:.2f} mm")


REACH = 0.01
"""How far [m] from the object `reaching_posture` brings every fingertip, at most."""


def reaching_posture(model: pin.Model, geometry: pin.GeometryModel, object_geometry: str,
                     q: np.ndarray, hand_q: np.ndarray, hand_v: np.ndarray,
                     clearance: float = CLEARANCE, reach: float = REACH,
                     iterations: int = 100) -> np.ndarray:
    """``q`` with its hand joints moved so that every body they move is at least
    ``clearance`` from the object and every fingertip at most ``reach`` (a posture chosen
    for an object nobody gave one for); raises ValueError if none is found.

    Gauss-Newton from ``q`` as in `clear_posture`, on the bodies too close and the
    fingertips too far, each step at most 0.2 rad (the distances are far from linear).
    """
    distances = _Distances(model, geometry, object_geometry, hand_v)
    moved = np.array([geometry.geometryObjects[index].parentJoint != 0 for index in distances.bodies])
    tips = np.array([body.endswith(" tip") for body in allegro.BODIES])
    q = np.array(q, dtype=float)
    lower, upper = model.lowerPositionLimit[hand_q], model.upperPositionLimit[hand_q]
    for _ in range(iterations):
        phi, gradient = distances(q)
        close, far = moved & (phi < clearance), tips & (phi > reach)
        if not (close.any() or far.any()):
            return q
        rows = close | far
        target = np.where(close, 1.1 * clearance, 0.5 * (clearance + reach))
        step = np.linalg.lstsq(gradient[rows], (target - phi)[rows], rcond=None)[0]
        step *= min(1.0, 0.2 / max(np.abs(step).max(), 1e-12))
        q[hand_q] = np.clip(q[hand_q] + step, lower, upper)
    phi, _ = distances(q)
    labels = list(allegro.BODIES)
    worst = [f"{labels[k]} at {phi[k] * 1e3:.1f} mm" for k in np.flatnonzero(
        (moved & (phi < clearance)) | (tips & (phi > reach)))]
    raise ValueError(f"no hand posture with every body {clearance * 1e3:g} mm clear of "
                     f"{object_geometry} and every fingertip within {reach * 1e3:g} mm: "
                     + ", ".join(worst))
