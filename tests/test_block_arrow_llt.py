"""The barrier Hessian's block-arrow Cholesky solve against a dense solve."""

from __future__ import annotations

import numpy as np
import pytest

import crocoddyl_cqdc as cq


def arrow_matrix(rng: np.random.Generator, hub: list[int], groups: list[list[int]], singletons: list[int],
                 n: int) -> np.ndarray:
    """A positive definite matrix with entries only inside the pattern."""
    H = np.zeros((n, n))
    for g in groups:
        idx = g + hub
        A = rng.standard_normal((len(idx), len(idx)))
        H[np.ix_(idx, idx)] += A @ A.T
    for i in singletons:
        H[i, i] = 1.0 + rng.random()
    H[np.ix_(hub, hub)] += np.eye(len(hub))
    return H


@pytest.mark.parametrize("hub_size", [0, 1, 6])
def test_solve_matches_dense(rng: np.random.Generator, hub_size: int) -> None:
    hub = list(range(hub_size))
    groups = [[hub_size + 4 * g + k for k in range(4)] for g in range(4)]
    singletons = [hub_size + 16, hub_size + 17]
    n = hub_size + 18
    H = arrow_matrix(rng, hub, groups, singletons, n)
    llt = cq.BlockArrowLLT()
    llt.analyze(n, hub, [hub + g for g in groups])
    assert sorted(map(sorted, llt.groups)) == groups
    # Entries outside the pattern are not read.
    noisy = H.copy()
    noisy[groups[0][0], groups[1][0]] = noisy[groups[1][0], groups[0][0]] = 1e6
    assert llt.compute(noisy)
    for rhs in (rng.standard_normal(n), rng.standard_normal((n, n + 3))):
        x = llt.solve(rhs.reshape(n, -1))
        assert np.allclose(x.reshape(rhs.shape), np.linalg.solve(H, rhs), rtol=1e-10, atol=1e-10)


def test_couplings_merge_groups(rng: np.random.Generator) -> None:
    """Two lists sharing an index (e.g. a pair between two fingers) give one group."""
    llt = cq.BlockArrowLLT()
    llt.analyze(9, [0], [[0, 1, 2], [2, 3], [0, 5, 6]])
    assert sorted(map(sorted, llt.groups)) == [[1, 2, 3], [5, 6]]
    H = arrow_matrix(rng, [0], [[1, 2, 3], [5, 6]], [4, 7, 8], 9)
    assert llt.compute(H)
    b = rng.standard_normal(9)
    assert np.allclose(llt.solve(b), np.linalg.solve(H, b), rtol=1e-10, atol=1e-12)


def test_not_positive_definite_and_bad_input() -> None:
    llt = cq.BlockArrowLLT()
    llt.analyze(3, [0], [[0, 1]])
    H = np.diag([1.0, -1.0, 1.0])
    assert not llt.compute(H)
    with pytest.raises(ValueError, match="successful compute"):
        llt.solve(np.ones(3))
    with pytest.raises(ValueError, match="pattern is for 3"):
        llt.compute(np.eye(4))
    with pytest.raises(ValueError, match="outside"):
        llt.analyze(3, [5], [])
