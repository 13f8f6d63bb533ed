"""The preload: contact forces that balance the object's external wrench inside the friction cones
(a second-order cone program)."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from geograsp.errors import SolverError
from geograsp.model.geometry import Contact

Array = np.ndarray


def preload(
    G: Array, w: Array, contacts: tuple[Contact, ...] | list[Contact], squeeze: float, planar: bool
) -> Array:
    r"""Preload ``t_o``: minimum-norm contact forces with :math:`G t_o + w = 0`, every defined
    normal force :math:`\ge` ``squeeze`` [N], inside the friction cones.

    A second-order-cone QP, :math:`\min \|t\|^2` with the balance as a zero cone, the normal
    bounds as a non-negative cone and one Lorentz cone :math:`(\mu f_z, f_x, f_y)` per
    contact with friction (two half-planes :math:`\mu f_n \pm f_t \ge 0` in a plane), solved
    with Clarabel directly (0.5 ms for 15 contacts; through cvxpy's canonicalization it took
    twenty times longer, which dominated building a grasp in a batch).

    Raises:
        SolverError: the balance cannot be met inside the cones (names the constraint).
    """
    t = G.shape[1]
    if squeeze == 0 and not np.any(w):
        return np.zeros(t)
    import clarabel

    # A x + s = b, s in the cones: the balance (zero cone), then per contact with a defined
    # normal −f_n + s = −squeeze (non-negative), then the friction rows: in a plane two
    # half-planes μ f_n ∓ f_t ≥ 0 (non-negative), in space the Lorentz cone (μ f_n, f_x, f_y)
    d = G.shape[0]
    normal: list[int] = []  # column of each bounded normal force
    planar_rows: list[tuple[int, int, float]] = []  # tangent column, normal column, μ
    cones_3d: list[tuple[int, int, float]] = []
    k = 0
    for c in contacts:
        if c.normal_defined:
            rn = k + (0 if c.model == "frictionless" else (1 if planar else 2))
            normal.append(rn)
            if c.model != "frictionless":
                (planar_rows if planar else cones_3d).append((k, rn, c.friction))
        k += c.rows
    n_nn = len(normal) + 2 * len(planar_rows)
    A = np.zeros((d + n_nn + 3 * len(cones_3d), t))
    b = np.zeros(A.shape[0])
    A[:d] = G
    b[:d] = -w
    i = d + np.arange(len(normal))
    A[i, normal] = -1.0
    b[i] = -squeeze
    for j, (kt, rn, mu) in enumerate(planar_rows):
        r0 = d + len(normal) + 2 * j
        A[r0, kt], A[r0 + 1, kt] = 1.0, -1.0
        A[r0, rn] = A[r0 + 1, rn] = -mu
    for j, (kt, rn, mu) in enumerate(cones_3d):
        r0 = d + n_nn + 3 * j
        A[r0, rn], A[r0 + 1, kt], A[r0 + 2, kt + 1] = -mu, -1.0, -1.0
    cones: list[Any] = [clarabel.ZeroConeT(d)]
    if n_nn:
        cones.append(clarabel.NonnegativeConeT(n_nn))
    cones += [clarabel.SecondOrderConeT(3) for _ in cones_3d]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(_identity2(t), np.zeros(t), _csc(A), b, cones, settings)
    sol = solver.solve()
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        raise SolverError(
            f"preload: no contact forces balance the object wrench {np.round(w, 4).tolist()} "
            f"with normal forces ≥ {squeeze} N inside the friction cones ({sol.status})"
        )
    return np.asarray(sol.x, dtype=float)


@lru_cache(maxsize=16)
def _identity2(t: int) -> Any:
    """``2 I`` (t × t) in CSC form: the preload's quadratic cost (Clarabel copies it)."""
    import scipy.sparse as sp

    return sp.csc_matrix((np.full(t, 2.0), np.arange(t), np.arange(t + 1)), shape=(t, t))


def _csc(M: Array) -> Any:
    """``M`` as a scipy CSC matrix, built from its nonzeros column by column."""
    import scipy.sparse as sp

    nz = M.T != 0
    rows = np.nonzero(nz)[1]
    indptr = np.concatenate([[0], np.cumsum(nz.sum(axis=1))])
    return sp.csc_matrix((M.T[nz], rows, indptr), shape=M.shape)
