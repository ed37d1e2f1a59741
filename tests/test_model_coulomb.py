"""ActionModelCQDC.coulomb_iterations: sliding pairs touch at the fixed point, derivatives
are the convex step's."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from conftest import make_model
from test_model_derivatives import random_point

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.planning.config import MPCConfig


def force_at_a_distance(model: cq.ActionModelCQDC, points: list) -> tuple[float, float]:
    """(summed contact force, its share at pairs ending the step more than 1 mm apart)."""
    data = model.createData()
    total = far = 0.0
    for q, u in points:
        model.calc(data, q, u)
        for c in data.contacts:
            if c.active:
                force = float(np.linalg.norm(c.force))
                total += force
                far += force * (model.h * c.s - c.offset > 1e-3)
    return total, far / total


@pytest.mark.parametrize("name", ["rotz_sphere", "free_sphere", "rotz_valve"])
def test_sliding_pairs_carry_force_only_touching(name: str) -> None:
    """The convex relaxation leaves most of the force on random points at pairs that end
    the step over 1 mm apart (sliding in the boundary layer mu h |v_t|); three Coulomb
    iterations leave under 5% there."""
    system = cq.load_system(name)
    rng = np.random.default_rng(0)
    points = [random_point(system, rng) for _ in range(20)]
    convex = make_model(system)
    coulomb = make_model(system)
    coulomb.coulomb_iterations = 3
    force, share = force_at_a_distance(convex, points)
    force_c, share_c = force_at_a_distance(coulomb, points)
    assert share > 0.5, share
    assert share_c < 0.05, share_c
    assert force_c > 0.0


def test_derivatives_are_the_convex_steps(rotz_sphere: cq.System,
                                          rng: np.random.Generator) -> None:
    """calc is the corrected step; on a hinge (linear integration) calcDiff gives the convex
    model's Fx, Fu; calc's offsets and next state survive calcDiff."""
    system = rotz_sphere
    convex, coulomb = make_model(system), make_model(system)
    coulomb.coulomb_iterations = 3
    dc, dk = convex.createData(), coulomb.createData()
    moved = 0
    for _ in range(8):
        q, u = random_point(system, rng)
        convex.calc(dc, q, u)
        convex.calcDiff(dc, q, u)
        coulomb.calc(dk, q, u)
        xnext = dk.xnext.copy()
        offsets = [c.offset for c in dk.contacts]
        coulomb.calcDiff(dk, q, u)
        np.testing.assert_allclose(dk.Fx, dc.Fx, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(dk.Fu, dc.Fu, rtol=1e-10, atol=1e-12)
        np.testing.assert_array_equal(dk.xnext, xnext)
        assert [c.offset for c in dk.contacts] == offsets
        moved += bool(np.max(np.abs(dk.xnext - dc.xnext)) > 1e-6)
    assert moved > 0  # the correction changed some steps


def test_hand_rows_are_the_convex_steps_on_a_free_object(free_sphere: cq.System,
                                                        rng: np.random.Generator) -> None:
    """On the free sphere the object's rows integrate at the corrected step; the hand's
    (linear integration) are the convex model's."""
    system = free_sphere
    convex, coulomb = make_model(system), make_model(system)
    coulomb.coulomb_iterations = 3
    dc, dk = convex.createData(), coulomb.createData()
    hand = np.asarray(system.hand_v)
    for _ in range(4):
        q, u = random_point(system, rng)
        for model, data in ((convex, dc), (coulomb, dk)):
            model.calc(data, q, u)
            model.calcDiff(data, q, u)
        np.testing.assert_allclose(dk.Fx[hand], dc.Fx[hand], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(dk.Fu[hand], dc.Fu[hand], rtol=1e-10, atol=1e-12)


def test_zero_iterations_is_the_convex_step(free_sphere: cq.System,
                                            rng: np.random.Generator) -> None:
    system = free_sphere
    plain, zero = make_model(system), make_model(system)
    zero.coulomb_iterations = 0
    dp, dz = plain.createData(), zero.createData()
    for _ in range(4):
        q, u = random_point(system, rng)
        plain.calc(dp, q, u)
        zero.calc(dz, q, u)
        np.testing.assert_array_equal(dz.xnext, dp.xnext)
        assert all(c.offset == 0.0 for c in dz.contacts)


def test_settings_are_checked_and_copied(rotz_sphere: cq.System) -> None:
    model = make_model(rotz_sphere)
    with pytest.raises(ValueError, match="coulomb_iterations"):
        model.coulomb_iterations = -1
    model.coulomb_iterations = 2
    assert copy.deepcopy(model).coulomb_iterations == 2
    with pytest.raises(ValueError, match="coulomb_iterations"):
        MPCConfig(coulomb_iterations=-1).validate(rotz_sphere)
    with pytest.raises(ValueError, match="coulomb_iterations"):
        MPCConfig(coulomb_iterations=1.5).validate(rotz_sphere)
