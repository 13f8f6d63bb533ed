r"""Observability and state observers: the unobservable subspace, detectability, the steady-state
Kalman–Bucy filter and pole-placed (Luenberger) observers.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions). For
:math:`\dot x = A x + B u`, :math:`y = C x`:

* the unobservable subspace is :math:`\mathcal{N} = \max \mathcal{I}(A, \ker C) =
  \langle A^T \mid \operatorname{im} C^T\rangle^\perp`, the largest A-invariant subspace in
  :math:`\ker C` (Basile–Marro 3.2-1: the dual of the reachable subspace); the pair is
  *detectable* when :math:`A|_\mathcal{N}` is stable (with the margin of :func:`is_stable`);
* an observer :math:`\dot{\hat x} = A\hat x + B u + L (y - C\hat x)` has error dynamics
  :math:`\dot\varepsilon = (A - LC)\varepsilon`, whatever the input: the eigenvalues of
  :math:`A|_\mathcal{N}` are in every :math:`A - LC` (they cannot be moved by ``L``), the
  others can be placed (:func:`observer_place`, by duality with :func:`place`) or chosen by the
  filter Riccati equation (:func:`kalman`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from geograsp.errors import InputError, SolverError, described
from geograsp.subspace.algebra import _balance
from geograsp.subspace.care import Closed, _care, _care_sda
from geograsp.subspace.placement import place
from geograsp.subspace.rank import (
    RTOL,
    STAB_RTOL,
    _as_matrix,
    _kernel_abs,
    _norm2,
    _sorted,
    _square,
)
from geograsp.subspace.zeros import is_stable
from geograsp.threads import single_threaded

Array = np.ndarray


@dataclass(frozen=True)
class Observability:
    """The unobservable subspace of (A, C) and whether the pair is detectable.

    Attributes:
        N: orthonormal basis (n × k) of the unobservable subspace (``n × 0``: observable).
        eigenvalues: eigenvalues of ``A`` restricted to it (sorted; they are in every observer's
            error dynamics).
        detectable: every one of them stable with the margin ``stab_rtol ‖A‖₂``.
    """

    N: Array
    eigenvalues: Array
    detectable: bool

    @property
    def dim(self) -> int:
        """``dim N``: 0 when (A, C) is observable."""
        return int(self.N.shape[1])

    def invariance_residual(self, A: Array) -> float:
        """``‖(I − N Nᵀ) A N‖₂ / ‖A‖₂``: how far ``N`` is from A-invariant (round-off)."""
        if self.dim == 0:
            return 0.0
        AN = A @ self.N  # Frobenius norms: an upper bound of the 2-norm ratio, no SVD
        return float(np.linalg.norm(AN - self.N @ (self.N.T @ AN)) / (np.linalg.norm(A) or 1.0))


@single_threaded
def observability(
    A: object, C: object, rtol: float = RTOL, stab_rtol: float = STAB_RTOL
) -> Observability:
    r"""Unobservable subspace ``max I(A, ker C)`` of (A, C), its eigenvalues and detectability.

    The decreasing sequence :math:`\mathcal{N}_0 = \ker C`,
    :math:`\mathcal{N}_{i+1} = \mathcal{N}_i \cap A^{-1}\mathcal{N}_i` (Basile–Marro 3.2-1),
    which ends at the unobservable subspace in at most n steps and cannot cycle (each step keeps a
    subspace of the last). With :math:`\mathcal{N}_i = \operatorname{im} K` (orthonormal) a
    step is one kernel: :math:`\mathcal{N}_{i+1} = K \ker\big((I - KK^T) A K\big)`, an
    ``n × dim N_i`` SVD. On the balanced matrix (state units do not matter), with ``C``'s rows
    normalized (nor do output units): ``ker C`` first takes out every coordinate a row measures
    alone (a joint encoder), exactly, and decides the rest with one SVD of the remaining rows on
    the remaining coordinates; the steps' thresholds are ``rtol ‖A‖₂`` (a lower bound of it
    within a few per cent, :func:`_norm2_lower`). Where the sensors
    measure most coordinates (a robot's joints) this works on the few unmeasured ones only,
    several times cheaper than the dual reachable subspace ``⟨Aᵀ | im Cᵀ⟩^⊥`` (the same
    subspace; the tests compare both with the observability matrix's kernel)."""
    a = _square(A)
    n = a.shape[0]
    c = _as_matrix(C, "C", cols=n)
    D = _balance(a)
    ab = a * (1.0 / D)[:, None] * D[None, :]
    K = _kernel_of_outputs(c * D[None, :], rtol)
    if K.shape[1]:
        atol = rtol * (_norm2_lower(ab) or 1.0)
        while K.shape[1]:
            AK = ab @ K
            R = AK - K @ (K.T @ AK)
            R -= K @ (K.T @ R)  # projected twice: orthogonal to rounding
            Z = _kernel_abs(R, atol)
            if Z.shape[1] == K.shape[1]:
                break
            K = K @ Z
    if K.shape[1] == 0:
        return Observability(np.zeros((n, 0)), np.zeros(0, dtype=complex), True)
    # A restricted to it, from the balanced basis (the same linear map in any basis)
    ev = _sorted(np.linalg.eigvals(K.T @ ab @ K))
    N = K if np.all(D == 1.0) else np.linalg.qr(K * D[:, None])[0]  # back: decides no rank
    return Observability(N, ev, is_stable(ev, _norm2(a), stab_rtol))


def _norm2_lower(a: Array, steps: int = 4) -> float:
    """A lower bound of ``‖a‖₂`` for rank thresholds: the largest ``‖a v‖`` over power-iteration
    steps on ``aᵀa`` from the column of largest norm (each ``‖a v‖``, ``‖v‖ = 1``, is at most
    ``‖a‖₂``; within 15 % of it on 2,000 random matrices, 5 % on 99 % of them). Nine
    matrix-vector products, against an SVD (40 against 180 µs at n = 44)."""
    col = np.einsum("ij,ij->j", a, a)
    j = int(np.argmax(col)) if col.size else 0
    if not col.size or col[j] == 0:
        return 0.0
    best = math.sqrt(col[j])
    v = a.T @ a[:, j]
    for _ in range(steps):
        nv = math.sqrt(float(v @ v))
        if nv == 0:
            break
        w = a @ v
        nw = math.sqrt(float(w @ w))
        best = max(best, nw / nv)  # ‖a v‖ / ‖v‖
        if nw == 0:
            break
        v = (a.T @ w) / nw  # rescaled: no overflow over the steps
    return best


def _kernel_of_outputs(c: Array, rtol: float) -> Array:
    """Orthonormal basis of ``ker c`` (rows normalized to 1): the coordinates no row measures
    alone, then the kernel of the other rows restricted to them (one SVD; singular values
    ``≤ rtol``, the unit rows' scale, count as zero)."""
    n = c.shape[1]
    norms = np.linalg.norm(c, axis=1)
    c = c[norms > 0] / norms[norms > 0, None]
    nz = c != 0
    alone = nz.sum(axis=1) == 1
    free = np.ones(n, dtype=bool)
    free[np.nonzero(nz[alone])[1]] = False
    idx = np.nonzero(free)[0]
    # not renormalized: a row almost all on measured coordinates says almost nothing more
    rest = c[~alone][:, idx]
    Kr = _kernel_abs(rest, rtol) if rest.shape[0] else np.eye(idx.size)
    K = np.zeros((n, Kr.shape[1]))
    K[idx] = Kr
    return K


@dataclass(frozen=True)
class Estimator:
    """An observer gain and its error dynamics.

    Attributes:
        L: n × p gain (``ε̇ = (A − L C) ε``). eigenvalues: ``eig(A − L C)`` (sorted).
        kind: ``kalman`` or ``luenberger``. P: the filter Riccati solution (error covariance
            density, ``kalman`` only; else None).
    """

    L: Array
    eigenvalues: Array
    kind: str
    P: Array | None = None

    def spectrum_residual(self, A: Array, C: Array) -> float:
        """Largest distance from an eigenvalue of ``A − L C`` to the nearest reported one,
        relative to ``‖A‖₂`` (the object knows whether it describes its own error dynamics)."""
        ev = np.linalg.eigvals(A - self.L @ C)
        if ev.size == 0:
            return 0.0
        d = np.abs(ev[:, None] - self.eigenvalues[None, :]).min(axis=1)
        return float(d.max() / (_norm2(A) or 1.0))


@single_threaded
def kalman(A: object, C: object, Q: object, R: object) -> Estimator:
    r"""Steady-state Kalman–Bucy gain :math:`L = P C^T R^{-1}` for process-noise density ``Q``
    (n × n, ⪰ 0; or a vector: its diagonal) and measurement-noise density ``R`` (p × p, ≻ 0; or a
    vector of p positive densities: independent channels), with ``P`` the stabilizing solution of
    the filter Riccati equation

    .. math:: A P + P A^T - P C^T R^{-1} C P + Q = 0,

    the control equation of the dual pair :math:`(A^T, C^T)`: solved by the doubling algorithm
    (Cayley shift 0.5 ``‖A‖_F / √n``, an upper bound of the RMS eigenvalue modulus that costs
    no eigenvalue decomposition), else the Schur method, else scipy.

    Raises:
        InputError: a shape that does not fit, or a vector ``Q`` or ``R`` with an entry that is
            negative (``Q``) or not positive (``R``).
        SolverError: no stabilizing solution (the pair is not detectable, or ``Q`` leaves a
            mode on the imaginary axis unexcited).
    """
    a = _square(A)
    n = a.shape[0]
    c = _as_matrix(C, "C", cols=n)
    p = c.shape[0]
    qv = np.asarray(Q, dtype=float)
    if qv.ndim == 1:
        _check_densities(qv, n, "Q", positive=False)
        q = np.diag(qv)
    else:
        q = _as_matrix(Q, "Q", rows=n, cols=n)
        q = (q + q.T) / 2
    rv = np.asarray(R, dtype=float)
    if rv.ndim == 1:
        _check_densities(rv, p, "R", positive=True)
        diag = rv
        independent = True
    else:
        r = _as_matrix(R, "R", rows=p, cols=p)
        diag = np.diag(r).copy()
        independent = bool(np.all(diag > 0)) and np.count_nonzero(r) == np.count_nonzero(diag)
    if independent:  # channels with independent noise: R⁻¹ is a scaling
        CtRi = c.T / diag[None, :]
    else:
        CtRi = c.T @ np.linalg.inv(r)
    Gm = CtRi @ c
    Gm = (Gm + Gm.T) / 2
    sol = _care_sda(a.T, Gm, q, 0.5 * (float(np.linalg.norm(a)) / np.sqrt(n) or 1.0))
    if sol is None:
        if rv.ndim == 1:
            r = np.diag(rv)
        sol = _care(a.T, c.T, q, r)
    if sol is None:
        try:
            P = sla.solve_continuous_are(a.T, c.T, q, r)
        except (np.linalg.LinAlgError, ValueError) as e:
            raise SolverError(f"kalman: no stabilizing filter Riccati solution ({e})") from None
        acl = a - P @ Gm
        ev = np.linalg.eigvals(acl)
        if not np.all(ev.real < 0):
            raise SolverError("kalman: the filter Riccati solution is not stabilizing")
        sol = ((P + P.T) / 2, Closed(acl, ev))
    P, closed = sol
    L = P @ CtRi
    return Estimator(L, _sorted(np.asarray(closed.eigenvalues())), "kalman", P)


def _check_densities(v: Array, size: int, name: str, positive: bool) -> None:
    """A vector of noise densities: ``size`` finite entries, ``> 0`` (``positive``) or ``≥ 0``."""
    want = f"{size} finite entries {'> 0' if positive else '≥ 0'}"
    if v.shape != (size,):
        raise InputError(name, described(f"a vector of {v.size} entries"), want)
    bad = ~np.isfinite(v) | ((v <= 0) if positive else (v < 0))
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{name}[{i}]", float(v[i]), want)


@single_threaded
def observer_place(A: object, C: object, poles: Sequence[complex] | Array) -> Estimator:
    """Gain ``L`` with ``eig(A − L C) = poles`` for an observable pair, by :func:`place` on the
    dual pair: ``Aᵀ + Cᵀ G`` has the poles, ``L = −Gᵀ``.

    Raises:
        InputError: a pole list whose length is not ``n``.
        SolverError: the pair is not observable, or the assignment fails.
    """
    a = _square(A)
    n = a.shape[0]
    c = _as_matrix(C, "C", cols=n)
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size != n:
        raise InputError(
            "observer poles", described(f"{p.size} eigenvalues"), f"{n} (the state dimension)"
        )
    obs = observability(a, c)
    if obs.dim:
        raise SolverError(
            f"observer poles: {obs.dim} modes are unobservable (eigenvalues "
            f"{', '.join(f'{z:.4g}' for z in obs.eigenvalues)}) and cannot be placed; "
            "leave the poles out for the Kalman filter"
        )
    G = place(a.T, c.T, p)
    L = -np.asarray(G).T
    return Estimator(L, _sorted(np.linalg.eigvals(a - L @ c)), "luenberger")


__all__ = ["Estimator", "Observability", "kalman", "observability", "observer_place"]
