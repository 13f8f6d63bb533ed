"""Eigenvalue assignment for one input or eigenvalues repeated beyond rank B: the Schur method of
Varga (SLICOT SB01BD) and the Hessenberg-form Ackermann formula.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg as sla

from geograsp._arrays import svd as _svd
from geograsp.errors import SolverError
from geograsp.subspace.rank import _norm2, format_eigs

Array = np.ndarray


def _place_schur(a: Array, b: Array, p: Array, scale: float = 1.0) -> Array | None:
    """Gain ``K`` with ``eig(a + b K) = p`` by the Schur method (Varga 1981, the algorithm of
    SLICOT SB01BD): in the real Schur form ``T = Zᵀ (a + b K) Z``, the last 1×1 or 2×2 block
    gets the next requested eigenvalue(s) through a gain acting on its coordinates only (which
    keeps ``T`` block upper triangular), is re-standardized and moved to the top by ``trexc``,
    and the loop goes on with the unassigned part below it: O(n³) in all, each step backward
    stable. A block whose rows of ``Zᵀ b`` vanish is an uncontrollable eigenvalue:
    :class:`SolverError`. ``None`` when a swap fails (blocks too close) or a 2×2 step is not
    controllable through a rank-one input block; the caller then uses another method."""
    n, m = b.shape
    T, Z = sla.schur(a, output="real")
    T = np.array(T, order="F")
    Z = np.array(Z, order="F")
    K = np.zeros((m, n))
    Bt = Z.T @ b
    nb = _norm2(b) or 1.0
    reals = sorted((x.real for x in p if abs(x.imag) <= 1e-12 * max(1.0, abs(x))), reverse=True)
    pairs = [x for x in p if x.imag > 1e-12 * max(1.0, abs(x))]
    trexc = sla.lapack.dtrexc
    nfix = 0
    while nfix < n:
        two = n - nfix >= 2 and T[n - 1, n - 2] != 0.0
        # the requested eigenvalue(s) nearest the block's own (SB01BD's rule): the smallest
        # move, hence the smallest gain and the best-conditioned closed loop
        here = np.linalg.eigvals(T[n - 2 :, n - 2 :]) if two else np.array([T[n - 1, n - 1]])
        if two:
            k = 2
            target: tuple[Any, ...]
            if pairs:
                target = ("pair", _take_nearest(pairs, here[0]))
            else:
                l1 = _take_nearest(reals, here[0])
                target = ("reals", l1, _take_nearest(reals, here[1]))
        elif reals:
            k = 1
            target = ("real", _take_nearest(reals, here[0]))
        else:
            # only pairs left: bring another 1×1 block next to the last one
            j = next(
                (
                    i
                    for i in range(n - 2, nfix - 1, -1)
                    if (i == nfix or T[i, i - 1] == 0.0) and T[i + 1, i] == 0.0
                ),
                None,
            )
            if j is None:
                return None
            if j != n - 2:
                T, Z, info = trexc(T, Z, j + 1, n - 1)
                if info != 0:
                    return None
                Bt = Z.T @ b
            k = 2
            target = ("pair", _take_nearest(pairs, T[n - 1, n - 1]))
        lo = n - k
        Bk, Tk = Bt[lo:], T[lo:, lo:]
        if _norm2(Bk) <= 1e-12 * nb:
            ev = np.linalg.eigvals(Tk) * scale
            raise SolverError(
                f"place: the pair is not controllable to working precision: eigenvalue(s) "
                f"{format_eigs(ev)} cannot be "
                "moved"
            )
        f = _place_block(Tk, Bk, target)
        if f is None:
            return None
        T[:, lo:] += Bt @ f
        K += f @ Z[:, lo:].T
        if k == 2:  # standardize the 2×2 block (real eigenvalues: triangular)
            T2, Q2 = sla.schur(T[lo:, lo:], output="real")
            T[lo:, :] = Q2.T @ T[lo:, :]
            T[:, lo:] = T[:, lo:] @ Q2
            Z[:, lo:] = Z[:, lo:] @ Q2
            T[lo:, lo:] = T2
            if target[0] == "reals":
                T[n - 1, n - 2] = 0.0
        T[lo:, :lo] = 0.0
        # move the assigned block(s) up, next to those assigned before: one 2×2 block for a
        # pair, two 1×1 blocks (each its own move) for two reals
        moves = (
            [(lo + 1, nfix + 1), (lo + 2, nfix + 2)]
            if target[0] == "reals"
            else [(lo + 1, nfix + 1)]
        )
        for ifst, ilst in moves:
            if ifst > ilst:
                T, Z, info = trexc(T, Z, ifst, ilst)
                if info != 0:
                    return None
        Bt = Z.T @ b
        nfix += k
    return K


def _take_nearest(pool: list[Any], z: complex) -> Any:
    """Remove and return the element of ``pool`` nearest ``z`` (pairs by their upper member)."""
    i = int(np.argmin([min(abs(x - z), abs(np.conj(x) - z)) for x in pool]))
    return pool.pop(i)


def _place_block(Tk: Array, Bk: Array, target: tuple[Any, ...]) -> Array | None:
    """Local gain ``f`` (m × k) with ``eig(Tk + Bk f)`` the target (k = 1 or 2)."""
    if target[0] == "real":
        lam = float(target[1])
        return np.asarray(Bk.T * ((lam - Tk[0, 0]) / float((Bk @ Bk.T)[0, 0])))
    if target[0] == "pair":
        z = complex(target[1])
        Mt = np.array([[z.real, abs(z.imag)], [-abs(z.imag), z.real]])
        tr, det = 2 * z.real, abs(z) ** 2
    else:
        l1, l2 = float(target[1]), float(target[2])
        Mt = np.array([[l1, Tk[0, 1]], [0.0, l2]])
        tr, det = l1 + l2, l1 * l2
    U, sv, Vt = _svd(Bk)
    if sv.size > 1 and sv[1] > 1e-8 * sv[0]:
        return np.asarray(np.linalg.pinv(Bk) @ (Mt - Tk))
    # rank-one input block: Ackermann on the 2×2 pair (Tk, b2), b2 = Bk v
    b2 = U[:, 0] * sv[0]
    C = np.column_stack([b2, Tk @ b2])
    if abs(np.linalg.det(C)) <= 1e-12 * max(1.0, _norm2(Tk)) * sv[0] ** 2:
        return None
    pT = Tk @ Tk - tr * Tk + det * np.eye(2)
    h = -np.linalg.solve(C, pT)[1]
    return np.outer(Vt[0], h)


def _place_single(a: Array, b: Array, p: Array) -> Array:
    """Single-input assignment via an orthonormal Krylov (controller-Hessenberg) basis.

    In the basis ``Q`` of the Krylov space of ``(a, b)`` (Arnoldi), ``H = Qᵀ a Q`` is upper
    Hessenberg and ``Qᵀ b = β e₁``. The gain ``k`` with ``eig(H + β e₁ k) = p`` is the first row
    of the polynomial ``p(H)`` solved against the sub-diagonal product (Ackermann in Hessenberg
    form), which avoids the ill-conditioned controllability matrix.
    """
    n = a.shape[0]
    Q = np.zeros((n, n))
    H = np.zeros((n, n))
    beta = np.linalg.norm(b)
    Q[:, 0] = b / beta
    for j in range(n):
        w = a @ Q[:, j]
        for i in range(j + 1):
            H[i, j] = Q[:, i] @ w
            w = w - H[i, j] * Q[:, i]
        for i in range(j + 1):  # re-orthogonalize
            c = Q[:, i] @ w
            H[i, j] += c
            w = w - c * Q[:, i]
        if j + 1 < n:
            h = np.linalg.norm(w)
            if h < 1e-12:
                raise SolverError("place: the pair is not controllable from the chosen input")
            H[j + 1, j] = h
            Q[:, j + 1] = w / h
    # Ackermann: k = -e_nᵀ C⁻¹ p(H) in Hessenberg coordinates, with C upper triangular whose
    # last row is (0, ..., 0, β Π h_{i+1,i}).
    coeffs = np.real(np.poly(p))
    P = np.zeros((n, n))
    for c in coeffs:
        P = P @ H + c * np.eye(n)
    last = beta * np.prod(np.diag(H, -1)) if n > 1 else beta
    k_h = -P[n - 1] / last
    return np.asarray(k_h @ Q.T)
