"""Force references without the plan's internal squeeze.

A plan's fingertip forces ``F_i`` give the object the generalized force
``w = sum_i G_i' F_i`` (``G_i``: the Jacobian of the object's witness point,
`ContactFrames.G`), but most of their size is internal: forces that cancel in
``w`` and move nothing. `net_wrench_forces` replaces them by the least forces
that give the same ``w`` from the same fingertips, each inside its friction
cone: the squeeze that friction needs, and no more.

Each cone is the pyramid spanned by ``edges`` unit rays on its surface
(inscribed, so every combination satisfies Coulomb's law), and the forces are
the non-negative ray weights ``beta`` of ::

    min |F(beta)|^2 + rho |G' F(beta) - w|^2,   beta >= 0

(scipy's NNLS). With ``rho`` far above the squared levers, ``w`` is met to a
relative ``1 / (rho lever^2)`` wherever the cones can give it; where they
cannot, the forces are the cones' best least-squares approximation.
"""

from __future__ import annotations

import numpy as np

from ..systems.kinematics import tangent_basis

WRENCH_WEIGHT = 1e8
"""``rho``: the weight of the generalized force's error against the forces' size
[1/m^2 for a moment]; with levers of 1-10 cm it holds ``w`` to 1e-4 or better."""


def nnls_solver():
    """scipy's NNLS, or an ImportError saying what needs it."""
    try:
        from scipy.optimize import nnls
    except ImportError:
        raise ImportError('force_reference="net_wrench" needs scipy: pip install scipy'
                          ) from None
    return nnls


def cone_edges(normals: np.ndarray, mu: float, edges: int) -> np.ndarray:
    """(fingers, edges, 3) unit rays on the friction cones of forces along ``-normals``
    (fingers x 3; one normal (3,) gives (edges, 3))."""
    n = np.asarray(normals, dtype=float)
    single = n.ndim == 1
    n = np.atleast_2d(n)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    basis = tangent_basis(n)
    t1, t2 = basis[:, 0], basis[:, 1]
    angles = 2.0 * np.pi * np.arange(edges) / edges
    rays = -n[:, None] + mu * (np.cos(angles)[None, :, None] * t1[:, None]
                               + np.sin(angles)[None, :, None] * t2[:, None])
    rays /= np.sqrt(1.0 + mu * mu)
    return rays[0] if single else rays


def net_wrench_forces(forces: np.ndarray, normals: np.ndarray, G: np.ndarray, mu: float,
                      edges: int = 8, floor: float = 1e-3) -> np.ndarray:
    """The least forces in friction cones with the plan's ``sum_i G_i' F_i``, knot by knot.

    ``forces`` (fingers x 3, or knots x fingers x 3): the planned forces on the object,
    world frame [N]; ``normals`` (fingers x 3): unit normals, object to fingertip; ``G``
    (fingers x 3 x n_o): the object witness points' Jacobians (the geometry is one for
    every knot); ``mu``: the friction coefficient. Only the fingertips whose planned force
    along ``-normal`` exceeds ``floor`` [N] carry force: the plan's choice of fingers stays.
    """
    nnls = nnls_solver()
    forces = np.asarray(forces, dtype=float)
    normals = np.asarray(normals, dtype=float)
    G = np.asarray(G, dtype=float)
    if not np.all(np.isfinite(forces)):
        raise ValueError("net_wrench_forces: the planned forces hold NaN or inf")
    if not (np.isfinite(mu) and mu > 0.0):
        raise ValueError(f"net_wrench_forces: friction must be positive and finite, got {mu!r}")
    knots = forces.reshape(-1, *normals.shape)
    fingers = normals.shape[0]
    rays = cone_edges(normals, mu, edges)  # (fingers, edges, 3)
    # E maps ray weights to stacked forces, block-diagonally; W = sqrt(rho) G' E the
    # generalized force they give.
    E = np.zeros((3 * fingers, edges * fingers))
    for i in range(fingers):
        E[3 * i:3 * i + 3, edges * i:edges * (i + 1)] = rays[i].T
    root = np.sqrt(WRENCH_WEIGHT)
    W = root * G.reshape(3 * fingers, -1).T @ E
    # A plan's forces hold over its steps, so the controller's knots repeat them: solve once.
    distinct, which = np.unique(knots.reshape(len(knots), -1), axis=0, return_inverse=True)
    distinct = distinct.reshape(-1, *normals.shape)
    wrenches = np.einsum("fjo,kfj->ko", G, distinct)
    pushing = -np.einsum("kfj,fj->kf", distinct, normals) > floor
    result = np.zeros_like(distinct)
    for k in range(len(distinct)):
        if not pushing[k].any():
            continue
        cols = np.repeat(pushing[k], edges)
        A = np.vstack([E[:, cols], W[:, cols]])
        b = np.concatenate([np.zeros(3 * fingers), root * wrenches[k]])
        beta, _ = nnls(A, b)
        result[k] = (E[:, cols] @ beta).reshape(fingers, 3)
    return result[which.ravel()].reshape(forces.shape)
