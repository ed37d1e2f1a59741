"""Start postures clear of the object in the model and in PyBullet; reset postures as stated."""

from __future__ import annotations

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.systems.allegro import BODIES
from crocoddyl_cqdc.systems.postures import CLEARANCE, _Distances, body_clearances


@pytest.mark.parametrize("name", cq.SYSTEM_NAMES)
def test_every_body_starts_clear_of_the_object_in_the_model(name: str) -> None:
    system = cq.load_system(name)
    clearances = body_clearances(system, system.q0)
    assert min(clearances.values()) >= CLEARANCE - 1e-9, clearances


@pytest.mark.parametrize("name", cq.SYSTEM_NAMES)
def test_every_body_starts_clear_of_the_object_in_pybullet(name: str) -> None:
    pb = pytest.importorskip("crocoddyl_cqdc.sim.bullet").pb
    from crocoddyl_cqdc.sim.bullet import PyBulletEnv

    system = cq.load_system(name)
    with PyBulletEnv(system) as env:
        env.reset(system.q0)
        points = pb.getClosestPoints(env.hand, env.object, 2 * CLEARANCE,
                                     physicsClientId=env._client)
    assert all(point[8] >= CLEARANCE - 1e-9 for point in points), [
        (env.link_name[p[3]], p[8]) for p in points if p[8] < CLEARANCE]


def test_the_start_postures_stay_near_the_authors() -> None:
    for name in cq.SYSTEM_NAMES:
        system = cq.load_system(name)
        moved = np.abs(system.hand_start_posture - system.posture(system.spec.start_posture))
        assert moved.max() < 0.05, (name, moved.max())
    cuboid = cq.load_system("rotz_cuboid")  # already clear: unchanged
    np.testing.assert_array_equal(cuboid.hand_start_posture, cuboid.posture(cuboid.spec.start_posture))


@pytest.mark.parametrize("name, inside", [("rotz_sphere", 9e-3), ("free_sphere", 9e-3),
                                          ("rotz_cuboid", 0.0), ("rotz_valve", 1e-3)])
def test_reset_postures_reach_into_the_object_by_at_most_what_is_stated(name: str,
                                                                       inside: float) -> None:
    """The spheres' reset posture holds the fingertips and distal links inside the sphere (the
    reset cost pulls a lifted finger back onto it); the valve's second, at its level, pushes
    it (within 1 mm); the cuboid's is clear."""
    system = cq.load_system(name)
    for posture in system.spec.reset_postures:
        q = system.q0.copy()
        q[system.hand_q] = system.posture(posture)
        clearances = body_clearances(system, q)
        worst = min(clearances.values())
        assert worst >= (CLEARANCE if inside == 0.0 else -inside), clearances


def test_distance_gradients_match_finite_differences() -> None:
    system = cq.load_system("rotz_cuboid")
    distances = _Distances(system.model, system.scene.collision_model, system.scene.object_geometry,
                           system.hand_v)
    rng = np.random.default_rng(0)
    q = system.q0.copy()
    phi, gradient = distances(q)
    for _ in range(5):
        step = 1e-4 * rng.standard_normal(system.nu)  # about 5e-6 m of motion at the bodies
        ahead, behind = q.copy(), q.copy()
        ahead[system.hand_q] += step
        behind[system.hand_q] -= step
        # Central differences; coal's GJK resolves a distant pair to about 1e-7 m.
        central = 0.5 * (distances(ahead)[0] - distances(behind)[0])
        np.testing.assert_allclose(central, gradient @ step, atol=2e-7)
        assert np.abs(gradient @ step).max() > 1e-6
    assert set(body_clearances(system, q)) == set(BODIES)
