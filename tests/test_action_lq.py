"""ActionModelLQ: Crocoddyl's LQR numbers, rewritten in place without the PSD check."""

from __future__ import annotations

import copy

import crocoddyl
import numpy as np
import pytest

from crocoddyl_cqdc._core import ActionModelLQ, set_lq_nodes

NX, NU = 7, 3


def random_lq(rng: np.random.Generator) -> dict[str, np.ndarray]:
    L = rng.standard_normal((NX + NU, NX + NU))
    L = L @ L.T + 0.1 * np.eye(NX + NU)  # [Q N; N' R] positive definite
    return {"A": rng.standard_normal((NX, NX)), "B": rng.standard_normal((NX, NU)),
            "Q": L[:NX, :NX].copy(), "R": L[NX:, NX:].copy(), "N": L[:NX, NX:].copy(),
            "f": rng.standard_normal(NX), "q": rng.standard_normal(NX), "r": rng.standard_normal(NU)}


def lq_node(m: dict[str, np.ndarray]) -> ActionModelLQ:
    node = ActionModelLQ(NX, NU)
    node.set(m["A"], m["B"], m["Q"], m["R"], m["N"], m["f"], m["q"], m["r"])
    return node


def lqr_node(m: dict[str, np.ndarray]) -> crocoddyl.ActionModelLQR:
    return crocoddyl.ActionModelLQR(m["A"], m["B"], m["Q"], m["R"], m["N"], m["f"], m["q"], m["r"])


FIELDS = ("xnext", "cost", "Fx", "Fu", "Lx", "Lu", "Lxx", "Luu", "Lxu")


def test_same_numbers_as_crocoddyl_lqr_bit_for_bit():
    rng = np.random.default_rng(0)
    for _ in range(5):
        m = random_lq(rng)
        ours, theirs = lq_node(m), lqr_node(m)
        d_ours, d_theirs = ours.createData(), theirs.createData()
        x, u = rng.standard_normal(NX), rng.standard_normal(NU)
        for model, data in ((ours, d_ours), (theirs, d_theirs)):
            model.calc(data, x, u)
            model.calcDiff(data, x, u)
        for name in FIELDS:
            assert np.array_equal(getattr(d_ours, name), getattr(d_theirs, name)), name
        for model, data in ((ours, d_ours), (theirs, d_theirs)):
            model.calc(data, x)
            model.calcDiff(data, x)
        for name in ("xnext", "cost", "Lx", "Lxx"):
            assert np.array_equal(getattr(d_ours, name), getattr(d_theirs, name)), name


def test_ddp_on_lq_nodes_matches_lqr_nodes_bit_for_bit():
    rng = np.random.default_rng(1)
    models = [random_lq(rng) for _ in range(4)]
    solutions = []
    for make in (lq_node, lqr_node):
        nodes = [make(m) for m in models]
        problem = crocoddyl.ShootingProblem(np.ones(NX), nodes[:-1], nodes[-1])
        problem.nthreads = 1
        solver = crocoddyl.SolverDDP(problem)
        solver.solve([np.ones(NX)] * 4, [np.zeros(NU)] * 3, 1, False, 1e-12)
        solutions.append((np.array(solver.xs), np.array(solver.us), solver.cost))
    for ours, theirs in zip(*solutions):
        assert np.array_equal(ours, theirs)


def test_a_new_set_reaches_data_that_was_differentiated_before():
    rng = np.random.default_rng(2)
    first, second = random_lq(rng), random_lq(rng)
    node = lq_node(first)
    data = node.createData()
    x, u = rng.standard_normal(NX), rng.standard_normal(NU)
    node.calcDiff(data, x, u)
    node.calcDiff(data, x)
    assert np.array_equal(data.Fx, first["A"])
    node.set(second["A"], second["B"], second["Q"], second["R"], second["N"],
             second["f"], second["q"], second["r"])
    node.calcDiff(data, x)
    assert np.array_equal(data.Lxx, second["Q"])
    node.calcDiff(data, x, u)
    for name, key in (("Fx", "A"), ("Fu", "B"), ("Lxx", "Q"), ("Luu", "R"), ("Lxu", "N")):
        assert np.array_equal(getattr(data, name), second[key]), name
    assert np.array_equal(node.A, second["A"]) and np.array_equal(node.r, second["r"])


def test_bad_input_names_what_is_wrong():
    m = random_lq(np.random.default_rng(3))
    node = ActionModelLQ(NX, NU)
    with pytest.raises(ValueError, match=r"B has wrong dimension \(it is 7 x 2, it should be 7 x 3\)"):
        node.set(m["A"], m["B"][:, :2], m["Q"], m["R"], m["N"], m["f"], m["q"], m["r"])
    bad = m["q"].copy()
    bad[2] = np.nan
    with pytest.raises(ValueError, match="finite"):
        node.set(m["A"], m["B"], m["Q"], m["R"], m["N"], m["f"], bad, m["r"])
    data = node.createData()
    with pytest.raises(ValueError, match=r"x has wrong dimension \(it is 6, it should be 7\)"):
        node.calc(data, np.zeros(NX - 1), np.zeros(NU))
    with pytest.raises(ValueError, match=r"u has wrong dimension \(it is 4, it should be 3\)"):
        node.calcDiff(data, np.zeros(NX), np.zeros(NU + 1))
    for wrong in (crocoddyl.ActionModelLQR(NX, NU).createData(), ActionModelLQ(NX + 1, NU).createData(),
                  None):
        with pytest.raises(ValueError, match="data was not created by this model"):
            node.calc(wrong, np.zeros(NX), np.zeros(NU))


def test_set_lq_nodes_writes_row_k_on_node_k():
    rng = np.random.default_rng(4)
    m = random_lq(rng)
    nodes = [ActionModelLQ(NX, NU) for _ in range(3)]
    f, q, r = rng.standard_normal((3, NX)), rng.standard_normal((3, NX)), rng.standard_normal((3, NU))
    Q_last, R_last = 2.0 * m["Q"], np.zeros((NU, NU))
    set_lq_nodes(nodes, m["A"], m["B"], m["N"], m["Q"], m["R"], Q_last, R_last, f, q, r)
    for k, node in enumerate(nodes):
        assert np.array_equal(node.f, f[k]) and np.array_equal(node.q, q[k])
        assert np.array_equal(node.r, r[k]) and np.array_equal(node.A, m["A"])
    assert np.array_equal(nodes[-1].Q, Q_last) and np.array_equal(nodes[0].Q, m["Q"])
    with pytest.raises(ValueError, match="one row per node"):
        set_lq_nodes(nodes, m["A"], m["B"], m["N"], m["Q"], m["R"], Q_last, R_last, f[:2], q, r)


def test_copies_are_nodes_of_their_own():
    """copy.copy and copy.deepcopy work as for crocoddyl.ActionModelLQR (they raised), and
    a data used with a copy (equal sizes are accepted) takes the copy's matrices even when
    the two are set the same number of times."""
    rng = np.random.default_rng(5)
    first, second, third = random_lq(rng), random_lq(rng), random_lq(rng)
    node = lq_node(first)
    data = node.createData()
    x, u = rng.standard_normal(NX), rng.standard_normal(NU)
    node.calcDiff(data, x, u)
    for duplicate in (copy.copy(node), copy.deepcopy(node), node.copy()):
        assert np.array_equal(duplicate.A, first["A"])
        duplicate.set(second["A"], second["B"], second["Q"], second["R"], second["N"],
                      second["f"], second["q"], second["r"])
        assert np.array_equal(node.A, first["A"])  # the original is untouched
        node.set(third["A"], third["B"], third["Q"], third["R"], third["N"],
                 third["f"], third["q"], third["r"])
        node.calcDiff(data, x, u)  # the data holds the third set of the original ...
        assert np.array_equal(data.Fx, third["A"])
        duplicate.calcDiff(data, x, u)  # ... and the copy, set as often, has its own
        assert np.array_equal(data.Fx, second["A"]) and np.array_equal(data.Lxx, second["Q"])
        node.set(first["A"], first["B"], first["Q"], first["R"], first["N"],
                 first["f"], first["q"], first["r"])
        node.calcDiff(data, x, u)
        assert np.array_equal(data.Fx, first["A"])
