"""SolverBoxDDPRecentStep: Crocoddyl's BoxDDP whose line search starts where recent solves accepted."""

from __future__ import annotations

from typing import Any, Callable

import crocoddyl
import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.planning.mpc import ContactImplicitMPC, MPCConfig, default_config
from crocoddyl_cqdc.planning.references import YawRate
from crocoddyl_cqdc.sim import CQDCPlant

RATE = 0.79
WINDOW = 10


def per_step(system: cq.System, steps: int, read: Callable[[ContactImplicitMPC, Any], Any],
             prepare: Callable[[ContactImplicitMPC], None] | None = None,
             **overrides) -> tuple[ContactImplicitMPC, list]:
    """The MPC in closed loop on the CQDC plant (``prepare(mpc)`` first), and
    ``read(mpc, result)`` after each step."""
    mpc = ContactImplicitMPC(system, YawRate(system, RATE), config=default_config(system, **overrides))
    if prepare is not None:
        prepare(mpc)
    plant = CQDCPlant(system).transition
    q, out = system.q0.copy(), []
    for k in range(steps):
        result = mpc.step(q, k * mpc.config.h)
        out.append(read(mpc, result))
        q = plant(q, result.u0)
    return mpc, out


def closed_loop(system: cq.System, steps: int, **overrides) -> tuple[ContactImplicitMPC, list, list]:
    """The MPC on the CQDC plant: per step, the line searches' starts and the last step length."""
    mpc, rows = per_step(system, steps, lambda mpc, result: (
        list(getattr(mpc.solver, "starts", [1.0] * result.iterations)), mpc.solver.stepLength),
        **overrides)
    starts, accepted = (list(column) for column in zip(*rows))
    return mpc, starts, accepted


def expected_start(history: list[tuple[int, bool]], full: list[float]) -> float:
    """The documented rule: the longest step length accepted over the window, one step of
    the list longer if the last solve took its first trial."""
    if not history:
        return full[0]
    recent = history[-WINDOW:]
    longest = min(index for index, _ in recent)
    last, first_trial = recent[-1]
    if first_trial:
        longest = min(longest, max(last - 1, 0))
    return full[longest]


@pytest.fixture(scope="module")
def full_alphas(free_sphere: cq.System) -> list[float]:
    solver = crocoddyl.SolverBoxDDP(ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE)).problem)
    return [float(a) for a in solver.alphas]


def test_without_history_it_is_boxddp(free_sphere: cq.System) -> None:
    mpc = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE))
    xs = [free_sphere.q0.copy() for _ in range(mpc.horizon + 1)]
    us = [np.zeros(free_sphere.nu) for _ in range(mpc.horizon)]
    recent, plain = cq.SolverBoxDDPRecentStep(mpc.problem), crocoddyl.SolverBoxDDP(mpc.problem)
    recent.solve(xs, us, 3, False)
    solved = [x.copy() for x in recent.xs], [u.copy() for u in recent.us], recent.cost, recent.stepLength
    plain.solve(xs, us, 3, False)
    assert all(np.array_equal(a, b) for a, b in zip(solved[0], plain.xs))
    assert all(np.array_equal(a, b) for a, b in zip(solved[1], plain.us))
    assert (solved[2], solved[3]) == (plain.cost, plain.stepLength)
    assert recent.starts == [1.0] * recent.iter


def test_line_search_starts_where_recent_steps_accepted(free_sphere: cq.System,
                                                        full_alphas: list[float]) -> None:
    mpc, starts, accepted = closed_loop(free_sphere, 40, th_stop=None)  # two iterations a step
    assert isinstance(mpc.solver, cq.SolverBoxDDPRecentStep) and mpc.config.iterations == 2
    history: list[tuple[int, bool]] = []
    for step_starts, step_length in zip(starts, accepted):
        # The first iteration starts from the shifted, infeasible guess: whole list, not recorded.
        assert step_starts[0] == 1.0
        assert step_starts[1] == expected_start(history, full_alphas)
        history.append((full_alphas.index(step_length), step_length == step_starts[1]))
    assert mpc.solver.line_search_start(1) == expected_start(history, full_alphas)
    assert len(set(s[1] for s in starts)) > 1  # the start moved


def test_fewer_rollouts_than_the_full_line_search(free_sphere: cq.System,
                                                  full_alphas: list[float]) -> None:
    def rollouts(starts: list, accepted: list) -> float:
        return float(np.mean([full_alphas.index(a) - full_alphas.index(s[-1]) + 1
                              for s, a in zip(starts, accepted)]))

    full = rollouts(*closed_loop(free_sphere, 40, line_search="full", th_stop=None)[1:])
    recent = rollouts(*closed_loop(free_sphere, 40, th_stop=None)[1:])
    assert full >= 3.5 and recent <= full - 1.0, (full, recent)


def test_one_iteration_systems_keep_the_whole_list(rotz_sphere: cq.System) -> None:
    _, starts, _ = closed_loop(rotz_sphere, 10)
    assert all(s == [1.0] for s in starts)


def test_assigning_alphas_sets_the_list_and_forgets(free_sphere: cq.System) -> None:
    mpc, _, _ = closed_loop(free_sphere, 5, th_stop=None)
    solver = mpc.solver
    assert solver.line_search_start(1) < 1.0
    solver.alphas = [1.0, 0.5, 0.25]
    assert solver.line_search_start(1) == 1.0
    mpc.step(free_sphere.q0, 1.0)
    assert solver.starts[1] == 1.0 and solver.stepLength in (1.0, 0.5, 0.25)
    assert solver.line_search_start(1) in (1.0, 0.5, 0.25)
    solver.reset()
    assert solver.line_search_start(1) == 1.0


def test_bad_settings_are_refused(free_sphere: cq.System) -> None:
    problem = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE)).problem
    with pytest.raises(ValueError, match="window"):
        cq.SolverBoxDDPRecentStep(problem, 0)
    solver = cq.SolverBoxDDPRecentStep(problem, 3)
    assert solver.window == 3
    with pytest.raises(ValueError, match="window"):
        solver.window = 0
    with pytest.raises(ValueError, match="line_search"):
        ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE),
                           config=MPCConfig(solver="BoxFDDP", line_search="recent"))
    with pytest.raises(ValueError, match="line_search"):
        MPCConfig(line_search="backtrack").validate(free_sphere)
    fddp = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE), config=MPCConfig(solver="BoxFDDP"))
    assert type(fddp.solver) is crocoddyl.SolverBoxFDDP
    plain = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE), config=MPCConfig(line_search="full"))
    assert type(plain.solver) is crocoddyl.SolverBoxDDP


def test_th_stop_ends_a_step_after_its_first_iteration(free_sphere: cq.System) -> None:
    """With MPCConfig.th_stop above the first iteration's stopping criterion the
    solve stops there; without it every free-sphere step runs its two iterations,
    and with the free sphere's default (500) some steps do."""
    def iterations(**overrides) -> list[int]:
        return per_step(free_sphere, 8, lambda mpc, result: result.iterations, **overrides)[1]

    assert iterations(th_stop=None) == [2] * 8
    assert iterations(th_stop=1e12) == [1] * 8
    assert default_config(free_sphere).th_stop == 500.0
    assert set(per_step(free_sphere, 16, lambda mpc, result: result.iterations)[1]) == {1, 2}
    with pytest.raises(ValueError, match="th_stop"):
        MPCConfig(th_stop=-1.0).validate(free_sphere)
    with pytest.raises(ValueError, match="th_stop must be None with line_search 'full'"):
        MPCConfig(th_stop=1000.0, line_search="full").validate(free_sphere)
    with pytest.raises(ValueError, match="th_stop must be None with line_search 'full'"):
        default_config(free_sphere, solver="BoxFDDP").validate(free_sphere)


def test_regularization_floor_keeps_the_second_iteration_regularized(free_sphere: cq.System) -> None:
    """Crocoddyl divides the regularization by 10 after the first iteration's full
    step, so the second runs at a tenth of MPCConfig.regularization; with
    regularization_min (the free sphere's default: 2) it stays at the floor."""
    def regularizations(**overrides) -> list[float]:
        return per_step(free_sphere, 6, lambda mpc, result: mpc.solver.preg,
                        th_stop=None, **overrides)[1]

    assert min(regularizations(regularization=2.0, regularization_min=None)) < 1.0
    floored = regularizations()
    assert min(floored) >= 2.0
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="regularization_min"):
            MPCConfig(regularization_min=bad).validate(free_sphere)


def test_line_search_window_reaches_the_solver(free_sphere: cq.System) -> None:
    mpc = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE),
                             config=default_config(free_sphere, line_search_window=3))
    assert mpc.solver.window == 3
    for bad in (0, 2.5, None):
        with pytest.raises(ValueError, match="line_search_window"):
            MPCConfig(line_search_window=bad).validate(free_sphere)


def test_early_rejection_gives_the_same_plans_with_fewer_calcs(free_sphere: cq.System) -> None:
    """A trial whose partial cost already fails the Armijo test is stopped; with
    nonnegative node costs the solver's iterates are those of whole rollouts,
    bit for bit, and node calcs are skipped."""
    def plans(early: bool, **overrides) -> tuple[list, list[int]]:
        def prepare(mpc: ContactImplicitMPC) -> None:
            assert mpc.solver.early_rejection  # the MPC's costs are nonnegative
            mpc.solver.early_rejection = early

        mpc, rows = per_step(free_sphere, 25, lambda mpc, result: (
            result.xs.copy(), result.us.copy(), result.cost, mpc.solver.stepLength,
            mpc.solver.skipped_nodes), prepare, **overrides)
        # Outside solve a forward pass is the whole rollout, whatever the last search left.
        mpc.solver.forwardPass(1.0)
        return [row[:4] for row in rows], [row[4] for row in rows]

    for overrides in ({}, {"th_stop": None}):
        whole, none_skipped = plans(False, **overrides)
        early, skipped = plans(True, **overrides)
        assert set(none_skipped) == {0}
        assert sum(skipped) > 0, overrides
        for a, b in zip(whole, early):
            assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
            assert (a[2], a[3]) == (b[2], b[3])
    assert not cq.SolverBoxDDPRecentStep(
        ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE)).problem).early_rejection
