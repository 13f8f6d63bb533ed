"""Riccati equations and the LQR with a guaranteed margin: the doubling algorithm, the Schur
method, the margin a pair can meet, gain budgets and time scales.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from geograsp.errors import SolverError
from geograsp.subspace.algebra import _balance
from geograsp.subspace.invariants import _controllable_split, _unmovable
from geograsp.subspace.placement import butterworth
from geograsp.subspace.rank import (
    RTOL,
    STAB_RTOL,
    _as_matrix,
    _norm2,
    _sorted,
    _square,
    format_eigs,
)
from geograsp.threads import single_threaded

Array = np.ndarray


@dataclass(frozen=True)
class Regulator:
    """An LQR design ``u = G x`` and the spectrum of ``A + B G`` it achieved (sorted).

    Attributes:
        G: m × n gain. eigenvalues: closed-loop eigenvalues (each ``Re λ < −margin``).
        margin: the stability margin it was designed for [1/s].
    """

    G: Array
    eigenvalues: Array
    margin: float


LQR_MARGINS = (0.1, 0.03, 0.01, 0.003, 0.001)
"""Default margins of :func:`lqr`, as fractions of the time scale ω, tried in turn."""


LQR_GAIN_BUDGET = 1e3
"""Largest default gain of :func:`lqr` relative to the plant's own, in balanced coordinates:
``‖G_b‖ ‖B_b‖ / ‖A_b‖``."""


@single_threaded
def lqr(
    A: object,
    B: object,
    margin: float | Sequence[float] | None = None,
    omega: float | None = None,
    accept: Callable[[Array], bool] | None = None,
    balance: bool = True,
) -> Regulator:
    r"""Linear-quadratic regulator for ``ẋ = A x + B u``, ``u = G x``, with a guaranteed
    stability margin: every eigenvalue of ``A + B G`` has ``Re λ < −margin``.

    Weights come from the system's own scales: with the balancing ``D`` of ``A`` (exact powers
    of two), ``Q = D⁻²`` (unit weight on the balanced state) and ``R = (‖D⁻¹B‖₂/ω)² I`` with
    ``ω`` the time scale (default :func:`time_scale` of ``A``, the RMS modulus of its nonzero
    eigenvalues). The Riccati equation is solved for ``A + margin·I``.

    The margin a pair can meet is bounded by the eigenvalues no input moves (those of ``A`` on
    the complement of the reachable subspace): ``margin < −max Re λ_u``, computed directly.
    The default margin is the largest of :data:`LQR_MARGINS` ``· ω``, each clipped at half
    that bound, whose gain stays within :data:`LQR_GAIN_BUDGET` of the plant's own (balanced
    ``‖G_b‖ ‖B_b‖ / ‖A_b‖``), else the smallest: so a slow fixed mode lowers the margin to what
    it allows, on any unit scale, instead of failing the design. Where the spectrum
    spans decades, ω is set by the fastest modes, and a margin of 10 % of it drags the slow
    ones so far left that the gain grows by 1e5 and more (stiff contacts on light links). This
    keeps gains of the order of the plant's own (a Butterworth pattern through few inputs can
    need 1e5 times more).

    ``balance=False`` takes ``Q = I`` in the given coordinates (``D = I``): for coordinates
    that are already unit-free, where the design must not depend on which orthonormal basis
    of a subspace it is given (balancing is not rotation invariant).

    ``margin`` may also be a sequence, clipped and tried in turn the same way; ``accept(G)``
    (``G`` the gain in the original coordinates) then replaces the budget test. The last margin
    is taken whatever its gain.

    Raises:
        SolverError: the pair is not stabilizable (naming the eigenvalue no input moves), or a
            given margin is beyond the bound (naming it and the bound).
    """
    a = _square(A)
    n = a.shape[0]
    b = _as_matrix(B, "B", rows=n)
    if n == 0:
        return Regulator(np.zeros((b.shape[1], 0)), np.zeros(0, dtype=complex), 0.0)
    om = time_scale(a) if omega is None else float(omega)
    # solve in the balanced coordinates x = D x_b, where the weight is the identity: the
    # same problem as Q = D⁻² in the original ones, but a well-conditioned Hamiltonian
    d = _balance(a) if balance else np.ones(n)
    ab0 = a * (1.0 / d)[:, None] * d[None, :]
    bn = b / d[:, None]
    nb = _norm2(bn)
    rho = (nb / om) ** 2 or 1.0

    def solve(alpha: float) -> tuple[Array, Array]:
        return _lqr_balanced(ab0 + alpha * np.eye(n), bn, rho, om + alpha, alpha)

    def ok(Gb: Array) -> bool:
        return accept(Gb / d[None, :]) if accept is not None else _in_budget(Gb, ab0, nb)

    def limit(margin: float) -> tuple[float, str]:
        # computed only once a margin fails (a reachable subspace: ~1 ms at n = 60); where the
        # Krylov split sees none, the PBH test at the modes right of -margin finds them
        cap, blocking = _margin_limit(ab0, bn)
        note = ""
        if not blocking.size:
            blocking, dist = _unmovable(ab0, bn, -max(margin, STAB_RTOL * _norm2(ab0)))
            if not blocking.size:
                return float("inf"), ""
            cap = float(-blocking.real.max())
            note = f" (PBH distance {float(dist.max()):.1g} of ‖[A B]‖ or less)"
        what = f"the eigenvalue(s) {format_eigs(blocking)} cannot be moved by the inputs{note}"
        if not cap > STAB_RTOL * _norm2(ab0):
            # no margin by the rank decision; a nearly unreachable mode may still be moved
            return float("inf"), what
        return cap, f"{what}, so the largest margin possible is {cap:.3g}"

    if isinstance(margin, (int, float)):
        alpha = float(margin)
        try:
            Gb, ev = solve(alpha)
        except SolverError as e:
            cap, reach = limit(alpha)
            if alpha >= cap:
                raise SolverError(f"lqr: margin {alpha:.3g} is out of reach: {reach}") from None
            raise SolverError(f"{e}; {reach}" if reach else str(e)) from None
    else:
        span = [f * om for f in LQR_MARGINS] if margin is None else [float(m) for m in margin]
        alphas = sorted(set(span), reverse=True)
        try:
            alpha, Gb, ev = _first_in_budget(solve, ok, alphas, strict=True)
        except SolverError:
            # a margin the pair cannot meet: clip the list at half the bound (closer, the
            # shifted Hamiltonian approaches the imaginary axis), so the largest margin the
            # pair can meet is tried, and say which eigenvalue blocks when none works
            cap, reach = limit(min(span))
            alphas = sorted({min(a, cap / 2) for a in span}, reverse=True)
            try:
                alpha, Gb, ev = _first_in_budget(solve, ok, alphas)
            except SolverError as e:
                raise SolverError(f"{e}; {reach}" if reach else str(e)) from None
    # u = Gb x_b = Gb D⁻¹ x; eig(A + B G) = eig of the shifted closed loop, minus the shift
    return Regulator(np.asarray(Gb / d[None, :]), _sorted(ev - alpha), alpha)


def _margin_limit(ab: Array, bn: Array) -> tuple[float, Array]:
    """The largest stability margin any feedback can give ``(ab, bn)``: ``−max Re λ`` over the
    eigenvalues of ``ab`` on the complement of its reachable subspace (those no input moves),
    with them; ``inf`` and none for a reachable pair."""
    if not bn.shape[1]:
        ev = np.linalg.eigvals(ab)
        return float(-np.max(ev.real)), ev
    _, Ru = _controllable_split(ab, bn, RTOL)
    if not Ru.shape[1]:
        return float("inf"), np.zeros(0, dtype=complex)
    ev = np.linalg.eigvals(Ru.T @ ab @ Ru)
    return float(-np.max(ev.real)), ev[ev.real >= np.max(ev.real) - 1e-9 * max(1.0, _norm2(ab))]


def _first_in_budget(
    solve: Callable[[float], tuple[Array, Array]],
    ok: Callable[[Array], bool],
    alphas: Sequence[float],
    strict: bool = False,
) -> tuple[float, Array, Array]:
    """The first margin of ``alphas`` (descending) whose gain ``ok`` accepts, else the last
    (taken whatever its gain). A margin whose Riccati equation fails counts as not accepted
    (``strict``: raises at once); at the last one the failure is raised."""
    for k, alpha in enumerate(alphas):
        try:
            Gb, ev = solve(alpha)
        except SolverError:
            if strict or k == len(alphas) - 1:
                raise
            continue  # a smaller margin may be met
        if k == len(alphas) - 1 or ok(Gb):
            break
    return alpha, Gb, ev


def _in_budget(Gb: Array, ab: Array, nb: float) -> bool:
    """``‖G_b‖ ‖B_b‖ ≤ LQR_GAIN_BUDGET ‖A_b‖`` (2-norms), decided by Frobenius bounds when they
    suffice (``‖G‖₂ ≤ ‖G‖_F``, ``‖A‖₂ ≥ ‖A‖_F/√n``; microseconds), else by the 2-norms."""
    bound = LQR_GAIN_BUDGET / (nb or 1.0)
    if np.linalg.norm(Gb) <= bound * np.linalg.norm(ab) / np.sqrt(ab.shape[0]):
        return True
    return _norm2(Gb) <= bound * _norm2(ab)


def _lqr_balanced(
    ab: Array, bn: Array, rho: float, scale: float, alpha: float
) -> tuple[Array, Array]:
    """The LQR gain ``G_b`` of the shifted balanced problem (``Q = I``, ``R = ρ I``) and the
    spectrum of ``ab + bn G_b``: doubling, else the Schur method, else scipy."""
    n = ab.shape[0]
    R = rho * np.eye(bn.shape[1])
    Q = np.eye(n)
    # overflow on the way to an unstabilizable pair's failure is expected and checked for
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", sla.LinAlgWarning)
        # γ = 0.3 ω: the fewest doubling steps over the shipped scenes and batch families (8
        # on the Allegro grasps against 10 at γ = ω)
        got = _care_sda(ab, bn @ bn.T / rho, Q, 0.3 * scale)
        if got is None:
            got = _care(ab, bn, Q, R)
        if got is None:
            try:
                P = sla.solve_continuous_are(ab, bn, Q, R)
                ev = np.linalg.eigvals(ab - bn @ (bn.T @ P) / rho)
            except (np.linalg.LinAlgError, ValueError) as e:
                raise SolverError(
                    f"lqr: the pair is not stabilizable with margin {alpha:.3g} ({e})"
                ) from None
            if not (np.all(np.isfinite(ev)) and np.all(ev.real < 0)):  # scipy does not check
                raise SolverError(
                    f"lqr: the pair is not stabilizable with margin {alpha:.3g} (the Riccati "
                    "solution does not stabilize it)"
                )
        else:
            P, ev = got
    return -(bn.T @ P) / rho, ev


@single_threaded
def lqr_gain(
    A: object,
    B: object,
    margin: float | None = None,
    omega: float | None = None,
    balance: bool = True,
) -> Array:
    """The gain ``G`` of :func:`lqr`."""
    return lqr(A, B, margin, omega, balance=balance).G


def _care_sda(
    A: Array, G: Array, Q: Array, gamma: float, maxit: int = 40
) -> tuple[Array, Array] | None:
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

    Returns ``(X, eig(A − G X))``, or ``None`` (use the Schur method) when a step is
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
    getrf, getri = sla.lapack.get_lapack_funcs(("getrf", "getri"), (Hk,))
    for _ in range(maxit):
        # explicit (I + GH)⁻¹ from getrf/getri and two products: half the cost of an LU solve
        # with 2n right-hand sides at these sizes (the residual check below guards accuracy;
        # a singular or non-finite step shows in the step size)
        lu, piv, info = getrf(eye + Gk @ Hk)
        if info != 0:
            return None
        Mi, info = getri(lu, piv)
        if info != 0:
            return None
        ME = Mi @ E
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
        Gk = Gk + E @ (Mi @ Gk) @ E.T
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


def _care(A: Array, B: Array, Q: Array, R: Array) -> tuple[Array, Array] | None:
    """Stabilizing solution of ``AᵀP + PA − P B R⁻¹ Bᵀ P + Q = 0`` by the Schur method (Laub):
    the stable invariant subspace of the Hamiltonian from one ordered real Schur form, several
    times cheaper than scipy's QZ-based solver on these sizes. Returns ``(P, eig(A − B R⁻¹BᵀP))``,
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


def _riccati_accept(
    A: Array, G: Array, Q: Array, X: Array, kappa: float
) -> tuple[Array, Array] | None:
    """``(X, eig(A − G X))`` when ``X`` solves ``AᵀX + XA − XGX + Q = 0`` to the accuracy the
    problem allows (``max(1e-10, 100 eps κ)`` relative, ``κ`` a condition estimate) and the
    closed loop is stable; else None."""
    if not np.all(np.isfinite(X)):
        return None
    AtX = A.T @ X
    GX = G @ X
    res = AtX + AtX.T - X @ GX + Q  # X A = (Aᵀ X)ᵀ: X is symmetric
    scale = np.linalg.norm(AtX, 1) + np.linalg.norm(Q, 1) + 1e-300
    if np.linalg.norm(res, 1) > max(1e-10, 100 * np.finfo(float).eps * kappa) * scale:
        return None
    ev = np.linalg.eigvals(A - GX)
    if not np.all(ev.real < 0):
        return None
    return np.asarray(X), ev


def time_scale(M: Array) -> float:
    """RMS modulus of the nonzero eigenvalues of ``M`` (``‖M‖``, or 1, when all vanish).

    "Nonzero" is relative to the largest modulus (``> 1e-6 max |λ|``), so rounding-level
    eigenvalues of integrators and rigid modes do not dilute the mean."""
    n = M.shape[0]
    ev = np.linalg.eigvals(M) if n else np.zeros(0)
    mods = np.abs(ev)
    top = float(mods.max()) if mods.size else 0.0
    nz = mods[mods > 1e-6 * top] if top > 0 else mods[:0]
    return float(np.sqrt(np.mean(nz**2))) if nz.size else (_norm2(M) or 1.0)


def _default_poles(M: Array) -> Array:
    """Default eigenvalues for a block with open-loop matrix ``M``: a Butterworth pattern whose
    radius is the RMS modulus of the nonzero open-loop eigenvalues (the block's own time scale),
    or ``‖M‖₂`` (1 if zero) when all open-loop eigenvalues vanish."""
    return butterworth(M.shape[0], time_scale(M))
