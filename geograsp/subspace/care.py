"""Algebraic Riccati equations: the structure-preserving doubling algorithm, the Schur method
and the acceptance test both share (a residual the problem's conditioning allows, a stable
closed loop). :func:`~geograsp.subspace.lqr` and the Kalman filter of
:mod:`geograsp.subspace.observers` call them.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

Array = np.ndarray


def _care_sda(
    A: Array, G: Array, Q: Array, gamma: float, maxit: int = 40
) -> tuple[Array, Closed] | None:
    r"""Stabilizing solution of ``AᵀX + XA − XGX + Q = 0`` (``G, Q ⪰ 0``) by the
    structure-preserving doubling algorithm (Chu, Fan, Lin 2005) on n × n matrices.

    The Cayley transform :math:`(H+\gamma I)(H-\gamma I)^{-1}` of the Hamiltonian, written in
    standard symplectic form with :math:`A_- = A - \gamma I`, :math:`W = A_-^T + Q A_-^{-1} G`:

    .. math:: E_0 = I + 2\gamma W^{-T},\quad G_0 = 2\gamma W^{-T} G A_-^{-T},\quad
       H_0 = 2\gamma W^{-1} Q A_-^{-1},

    then :math:`E_{k+1} = E_k (I + G_k H_k)^{-1} E_k`, :math:`G_{k+1} = G_k + E_k (I + G_k
    H_k)^{-1} G_k E_k^T`, :math:`H_{k+1} = H_k + E_k^T H_k (I + G_k H_k)^{-1} E_k \to X`,
    quadratically (``E_k ~ S^{2^k}`` with ``S`` the Cayley image of the closed loop): 5–10
    steps on the shipped grasps, about 3 times faster than the ordered Schur form of the
    2n × 2n Hamiltonian. ``gamma`` [1/s]: the Cayley shift (:func:`lqr` uses 0.3 ω).

    Returns ``(X, A − G X)`` (:class:`Closed`), or ``None`` (use the Schur method) when a step is
    ill-conditioned, it does not converge, the residual is not small or the closed loop is not
    stable.
    """
    n = A.shape[0]
    eye = np.eye(n)
    eps = np.finfo(float).eps
    Ami = _inverse(A - gamma * eye, 1e3 * eps)
    if Ami is None:
        return None
    AmiG = Ami @ G  # A₋⁻¹ G
    Wi = _inverse(A.T - gamma * eye + Q @ AmiG, 1e3 * eps)
    if Wi is None:
        return None
    E = eye + 2 * gamma * Wi.T
    Gk = 2 * gamma * Wi.T @ AmiG.T
    Hk = 2 * gamma * Wi @ Q @ Ami
    getrf, getrs = sla.lapack.get_lapack_funcs(("getrf", "getrs"), (Hk,))
    for _ in range(maxit):
        # (I + GH)⁻¹ [E, G] by one LU solve with 2n right-hand sides: as fast as the explicit
        # inverse and two products up to n ≈ 50, 25–30 % faster from the 69 states of the
        # 20-joint hand's loop on (getri is slow at these sizes), and backward stable (the
        # residual check below guards accuracy; a singular or non-finite step shows in the
        # step size)
        lu, piv, info = getrf(eye + Gk @ Hk)
        if info != 0:
            return None
        MEG, info = getrs(lu, piv, np.hstack([E, Gk]))
        if info != 0:
            return None
        ME, MG = MEG[:, :n], MEG[:, n:]
        dH = E.T @ (Hk @ ME)
        Hk = Hk + dH
        # ‖dH‖_F² and ‖H‖_F² as dot products (one BLAS call each, a fifth of an absolute sum)
        step2 = float(np.vdot(dH, dH))
        if not np.isfinite(step2):
            return None
        # quadratic convergence: what the later steps would add is ~ step² (relative; measured
        # 9e-9 → 7e-16 on the Allegro filter), so after a step of 1e-7 X is converged to
        # ~1e-14, well inside the residual check below (one doubling step less than stopping
        # at 1e-10; a slower tail only fails that check and falls back to the Schur method)
        if step2 <= 1e-14 * float(np.vdot(Hk, Hk)):
            break
        Gk = Gk + E @ MG @ E.T
        E = E @ ME
    else:
        return None
    X = (Hk + Hk.T) / 2
    # the accuracy the problem allows, as for the Schur method: ~ eps · cond([I; X]) ≈ eps ‖X‖
    kappa = max(1.0, float(np.abs(X).sum(axis=0).max()))  # ‖X‖₁ (NaN fails the check below)
    return _riccati_accept(A, G, Q, X, kappa)


def _inverse(M: Array, rcond_min: float) -> Array | None:
    """``M⁻¹`` by LAPACK getrf/getri, or None when ``M`` is singular or its reciprocal
    condition number (1-norm estimate) is below ``rcond_min``."""
    getrf, getri, gecon = sla.lapack.get_lapack_funcs(("getrf", "getri", "gecon"), (M,))
    lu, piv, info = getrf(M)
    if info != 0:
        return None
    if rcond_min > 0:
        rc, info = gecon(lu, np.linalg.norm(M, 1), norm="1")
        if info != 0 or rc < rcond_min:
            return None
    inv, info = getri(lu, piv)
    return np.asarray(inv) if info == 0 and np.all(np.isfinite(inv)) else None


def _care(A: Array, B: Array, Q: Array, R: Array) -> tuple[Array, Closed] | None:
    """Stabilizing solution of ``AᵀP + PA − P B R⁻¹ Bᵀ P + Q = 0`` by the Schur method (Laub):
    the stable invariant subspace of the Hamiltonian from one ordered real Schur form, several
    times cheaper than scipy's QZ-based solver on these sizes. Returns ``(P, A − B R⁻¹BᵀP)``,
    or ``None`` (use scipy) when the stable subspace has the wrong dimension, the residual is not
    small or the regulator is not stabilizing."""
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    H = np.block([[A, -G], [-Q, -A.T]])
    try:
        _, Z, sdim = sla.schur(H, output="real", sort="lhp")
        if sdim != n:
            return None
        lu = sla.lu_factor(Z[:n, :n].T, check_finite=False)
        P = sla.lu_solve(lu, Z[n:, :n].T, check_finite=False).T
        rcond, _ = sla.lapack.dgecon(lu[0], np.linalg.norm(Z[:n, :n], 1), norm="1")
    except (np.linalg.LinAlgError, ValueError):
        return None
    if rcond <= 0:
        return None
    # accuracy the problem allows: ~ eps · cond(Z11) (scipy's QZ solver does no better); the
    # spectrum is that of the closed loop the gain from this P gives (the stable eigenvalues
    # of H, in T11, can differ from it by the conditioning of P)
    return _riccati_accept(A, G, Q, (P + P.T) / 2, 1.0 / rcond)


@dataclass(frozen=True)
class Closed:
    """A closed-loop matrix whose stability is established, and its eigenvalues on demand
    (``known`` when they were computed to establish it)."""

    A: Array
    known: Array | None = None

    def eigenvalues(self) -> Array:
        """``eig(A)`` (unsorted)."""
        return self.known if self.known is not None else np.linalg.eigvals(self.A)


def _riccati_accept(
    A: Array, G: Array, Q: Array, X: Array, kappa: float
) -> tuple[Array, Closed] | None:
    r"""``(X, A − G X)`` when ``X`` solves ``AᵀX + XA − XGX + Q = 0`` to the accuracy the problem
    allows (``max(1e-10, 100 eps κ)`` relative, ``κ`` a condition estimate) and the closed loop
    is stable; else None.

    Stability is certified, where it can be, by the Lyapunov inequality the solution gives:
    :math:`A_{cl}^T X + X A_{cl} = -(Q + XGX) \prec 0` with :math:`X \succ 0` (two Cholesky
    factorizations, the computed left side shifted by a bound of its own rounding, about a
    tenth of an eigenvalue computation at n = 69); the eigenvalues are then left to callers
    that need them. Elsewhere (``Q`` only semidefinite, as a filter's may be) the eigenvalues
    decide."""
    if not np.all(np.isfinite(X)):
        return None
    AtX = A.T @ X
    GX = G @ X
    res = AtX + AtX.T - X @ GX + Q  # X A = (Aᵀ X)ᵀ: X is symmetric
    scale = np.linalg.norm(AtX, 1) + np.linalg.norm(Q, 1) + 1e-300
    if np.linalg.norm(res, 1) > max(1e-10, 100 * np.finfo(float).eps * kappa) * scale:
        return None
    Acl = A - GX
    L = Acl.T @ X
    S = -(L + L.T)
    n = A.shape[0]
    # rounding of the product: ~ n eps ‖A_cl‖ ‖X‖ (Frobenius bounds), taken off S's spectrum
    slack = 10 * n * np.finfo(float).eps * float(np.linalg.norm(Acl) * np.linalg.norm(X))
    try:
        np.linalg.cholesky(X)
        np.linalg.cholesky(S - slack * np.eye(n))
    except np.linalg.LinAlgError:
        ev = np.linalg.eigvals(Acl)
        if not np.all(ev.real < 0):
            return None
        return np.asarray(X), Closed(Acl, ev)
    return np.asarray(X), Closed(Acl)
