"""Riccati equations and the LQR with a guaranteed margin: the doubling algorithm, the Schur
method, the margin a pair can meet, gain budgets and time scales.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sla

from geograsp.errors import InputError, SolverError, described
from geograsp.subspace.algebra import _balance
from geograsp.subspace.care import Closed, _care, _care_sda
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
        G: m × n gain. margin: the stability margin it was designed for [1/s].
        closed: the shifted closed loop it was solved for, ``A + B G + margin·I`` in the
            solver's coordinates, stable (certified).
    """

    G: Array
    margin: float
    closed: Closed = field(repr=False)

    @cached_property
    def eigenvalues(self) -> Array:
        """Closed-loop eigenvalues, each ``Re λ < −margin`` (sorted; computed on first use:
        the synthesis reads the spectrum of the loop it forms instead)."""
        return _sorted(self.closed.eigenvalues() - self.margin)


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
    budget: bool = True,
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
    ``‖G_b‖ ‖B_b‖ / ‖A_b‖``), else the largest smaller one that does (searched below the
    list), else the one of smallest gain: so a slow fixed mode lowers the margin to what it
    allows, on any unit scale, instead of failing the design. Where the spectrum
    spans decades, ω is set by the fastest modes, and a margin of 10 % of it drags the slow
    ones so far left that the gain grows by 1e5 and more (stiff contacts on light links). This
    keeps gains of the order of the plant's own (a Butterworth pattern through few inputs can
    need 1e5 times more).

    ``balance=False`` takes ``Q = I`` in the given coordinates (``D = I``): for coordinates
    that are already unit-free, where the design must not depend on which orthonormal basis
    of a subspace it is given (balancing is not rotation invariant).

    ``margin`` may also be a sequence, clipped and tried in turn the same way; ``accept(G)``
    (``G`` the gain in the original coordinates) then replaces the budget test. Where no listed
    margin is met within the budget, smaller ones are searched (decades, then bisected) for the
    largest that is, else the one of smallest gain is taken (:func:`_largest_margin`): the
    last listed margin taken whatever its gain had given 10 of 189 fuzzed designs loop gains
    of 1e6–1e8 times the plant's own (none above 1e6 with the search).
    ``budget=False`` keeps that older rule (the last listed margin met, whatever its gain):
    the synthesis falls back to it where the design within the budget leaves its outer loop
    no margin.

    Raises:
        SolverError: the pair is not stabilizable (naming the eigenvalue no input moves), or a
            given margin is beyond the bound (naming it and the bound).
    """
    a = _square(A)
    n = a.shape[0]
    b = _as_matrix(B, "B", rows=n)
    given = [] if margin is None else [margin] if isinstance(margin, (int, float)) else margin
    bad = [m for m in given if not (np.isfinite(m) and m >= 0)]
    if bad:
        raise InputError("margin", described(f"{bad[0]}"), "finite margins ≥ 0 [1/s]")
    if n == 0:
        return Regulator(np.zeros((b.shape[1], 0)), 0.0, Closed(np.zeros((0, 0))))
    om = time_scale(a) if omega is None else float(omega)
    # solve in the balanced coordinates x = D x_b, where the weight is the identity: the
    # same problem as Q = D⁻² in the original ones, but a well-conditioned Hamiltonian
    d = _balance(a) if balance else np.ones(n)
    ab0 = a * (1.0 / d)[:, None] * d[None, :]
    bn = b / d[:, None]
    nb = _norm2(bn)
    rho = (nb / om) ** 2 or 1.0

    def solve(alpha: float) -> tuple[Array, Closed]:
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
            note = f" (PBH distance {float(dist.max()):.1g} of ‖[A βB]‖ or less, β = ‖A‖/‖B‖)"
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
        # the margin a stable verdict needs (on the time scale where ‖A‖ = 0: a margin search
        # would otherwise step down decades to underflow)
        floor = 2 * STAB_RTOL * max(_norm2(ab0), om)

        def within(got: Met) -> Met:
            """A listed margin met over the budget: the largest below it within the budget."""
            if not budget or ok(got[1]):
                return got
            return _largest_margin(solve, ok, got[0], floor, [got]) or got

        try:
            alpha, Gb, ev = within(_first_in_budget(solve, ok, alphas, strict=True))
        except SolverError:
            # a margin the pair cannot meet: clip the list at half the bound (closer, the
            # shifted Hamiltonian approaches the imaginary axis), so the largest margin the
            # pair can meet is tried, and say which eigenvalue blocks when none works
            cap, reach = limit(min(span))
            alphas = sorted({min(a, cap / 2) for a in span}, reverse=True)
            try:
                alpha, Gb, ev = within(_first_in_budget(solve, ok, alphas))
            except SolverError as e:
                # below the list: a margin the pair can meet within the budget, by decades down
                # to the stability threshold, then bisected (a spectrum over seven decades, its
                # slow modes barely reachable, met 1e-4 ω where 2e-3 ω failed)
                got = _largest_margin(solve, ok, min(alphas), floor)
                if got is None:
                    why = (
                        f"{e}, nor at the smaller margins tried, a decade apart down to {floor:.3g}"
                        if min(alphas) > floor
                        else str(e)
                    )
                    raise SolverError(f"{why}; {reach}" if reach else why) from None
                alpha, Gb, ev = got
    # u = Gb x_b = Gb D⁻¹ x; eig(A + B G) = eig of the shifted closed loop, minus the shift
    return Regulator(np.asarray(Gb / d[None, :]), alpha, ev)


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


Met = tuple[float, Array, Closed]
"""A margin met: the margin, the balanced gain and the certified closed loop."""


def _first_in_budget(
    solve: Callable[[float], tuple[Array, Closed]],
    ok: Callable[[Array], bool],
    alphas: Sequence[float],
    strict: bool = False,
) -> Met:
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


def _largest_margin(
    solve: Callable[[float], tuple[Array, Closed]],
    ok: Callable[[Array], bool],
    failed: float,
    floor: float,
    met: list[Met] | None = None,
    halvings: int = 3,
) -> Met | None:
    """A margin below ``failed`` (the smallest listed one: not met, or met over the budget):
    margins a decade apart down to ``floor``, the floor itself last. The first that ``solve``
    meets with a gain ``ok`` accepts is raised by ``halvings`` geometric bisections towards
    the margin above it (failed, or over budget), a factor 10^(1/8) ≈ 1.33 apart; where no
    met margin is accepted, the one of smallest gain (‖G‖_F) among them and ``met`` (margins
    met before, over the budget) is taken (the largest margin met had given 1e15 gains and a
    spectrum off by 65 % on a fuzzed grasp, where a margin 200 times smaller met the budget).
    None when none is met."""
    met = list(met or [])
    tries = []
    if failed > floor:
        alpha = failed / 10
        while alpha > floor:
            tries.append(alpha)
            alpha /= 10
        tries.append(floor)
    hi = failed
    for alpha in tries:
        try:
            Gb, ev = solve(alpha)
        except SolverError:
            hi = alpha
            continue
        if not ok(Gb):
            met.append((alpha, Gb, ev))
            hi = alpha
            continue
        lo, got = alpha, (alpha, Gb, ev)
        for _ in range(halvings):
            mid = float(np.sqrt(lo * hi))
            try:
                G2, e2 = solve(mid)
            except SolverError:
                hi = mid
                continue
            if ok(G2):
                lo, got = mid, (mid, G2, e2)
            else:
                hi = mid
        return got
    return min(met, key=lambda m: float(np.linalg.norm(m[1]))) if met else None


def _in_budget(Gb: Array, ab: Array, nb: float) -> bool:
    """``‖G_b‖ ‖B_b‖ ≤ LQR_GAIN_BUDGET ‖A_b‖`` (2-norms), decided by Frobenius bounds when they
    suffice (``‖G‖₂ ≤ ‖G‖_F``, ``‖A‖₂ ≥ ‖A‖_F/√n``; microseconds), else by the 2-norms."""
    bound = LQR_GAIN_BUDGET / (nb or 1.0)
    if np.linalg.norm(Gb) <= bound * np.linalg.norm(ab) / np.sqrt(ab.shape[0]):
        return True
    return _norm2(Gb) <= bound * _norm2(ab)


def _lqr_balanced(
    ab: Array, bn: Array, rho: float, scale: float, alpha: float
) -> tuple[Array, Closed]:
    """The LQR gain ``G_b`` of the shifted balanced problem (``Q = I``, ``R = ρ I``) and its
    closed loop ``ab + bn G_b`` (stable): doubling, else the Schur method, else scipy.

    The Riccati equation is solved in the time unit ``1/scale`` (``scale`` [1/s] the loop's
    time scale ω plus the shift): ``A' = ab/s``, ``B' = bn/s``, cost ``s (Q, R)`` in that unit,
    so that ``A'``, ``B' R⁻¹ B'ᵀ`` and ``Q = I`` and so its solution ``X = s P`` are the same in
    any time unit; the gain and the loop are the same as the problem's own. Solved in the
    model's unit, the Hamiltonian's blocks had spread with the time unit (``A ~ s``,
    ``B R⁻¹ Bᵀ ~ s²``, ``Q ~ 1``) and the same grasp's margin search found other margins in
    seconds than in tenths of a second (−4.9 against −78.9 s⁻¹ on a fuzzed Allegro grasp)."""
    n = ab.shape[0]
    s = scale if scale > 0 and np.isfinite(scale) else 1.0
    a1, b1 = ab / s, bn / s
    R = rho * np.eye(bn.shape[1])
    Q = np.eye(n)
    # overflow on the way to an unstabilizable pair's failure is expected and checked for
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", sla.LinAlgWarning)
        # γ = 0.3 ω: the fewest doubling steps over the shipped scenes and batch families (8
        # on the Allegro grasps against 10 at γ = ω)
        got = _care_sda(a1, b1 @ b1.T / rho, Q, 0.3)
        if got is None:
            got = _care(a1, b1, Q, R)
        if got is None:
            # scipy's QZ solver, last: in the normalized unit, then in the model's (where both
            # others failed the problem is at the edge of what double precision solves, and
            # which scaling its rounding favours varies; the model's had met a margin of 2 on
            # a slow mode reached through 1e-8 that the normalized one does not)
            why = "the Riccati solution does not stabilize it"
            for unit in (s, 1.0):
                try:
                    X = sla.solve_continuous_are(ab / unit, bn / unit, Q, R) * (s / unit)
                    acl = ab - bn @ (bn.T @ X) / (rho * s)
                    ev = np.linalg.eigvals(acl)
                except (np.linalg.LinAlgError, ValueError) as e:
                    why = str(e)
                    continue
                if np.all(np.isfinite(ev)) and np.all(ev.real < 0):  # scipy does not check
                    return -(bn.T @ X) / (rho * s), Closed(acl, ev)
            raise SolverError(f"lqr: the pair is not stabilizable with margin {alpha:.3g} ({why})")
        X, closed = got
    known = None if closed.known is None else closed.known * s
    return -(bn.T @ X) / (rho * s), Closed(closed.A * s, known)


@single_threaded
def lqr_gain(
    A: object,
    B: object,
    margin: float | None = None,
    omega: float | None = None,
    balance: bool = True,
    budget: bool = True,
) -> Array:
    """The gain ``G`` of :func:`lqr`."""
    return lqr(A, B, margin, omega, balance=balance, budget=budget).G


def time_scale(M: Array, eigenvalues: Array | None = None) -> float:
    """RMS modulus of the nonzero eigenvalues of ``M`` (``‖M‖``, or 1, when all vanish).

    "Nonzero" is relative to the largest modulus (``> 1e-6 max |λ|``), so rounding-level
    eigenvalues of integrators and rigid modes do not dilute the mean. Where even the largest
    is below ``1e-6 ‖M‖_F``, the eigenvalues are either rounding (a double integrator's were
    3e-15 s⁻¹ at norm 1.3: no time scale) or genuine in badly scaled coordinates (an
    oscillator of 1e6 s⁻¹ has ``‖M‖ = 1e12``); each is then kept only when it exceeds ten
    times its own uncertainty, ``eps ‖M‖_F / s_i`` with ``s_i`` its condition
    (``|y_iᴴ x_i|`` of unit left and right eigenvectors: near 0 for a defective one).
    ``eigenvalues``: those of ``M`` when the caller has them."""
    n = M.shape[0]
    if eigenvalues is not None:
        ev = np.asarray(eigenvalues)
    else:
        ev = np.linalg.eigvals(M) if n else np.zeros(0)
    mods = np.abs(ev)
    top = float(mods.max()) if mods.size else 0.0
    nz = mods[mods > 1e-6 * top] if top > 0 else mods[:0]
    nm = float(np.linalg.norm(M))
    if nz.size and top > 1e-6 * nm:
        return float(np.sqrt(np.mean(nz**2)))
    if nz.size:
        lam, yl, xr = sla.eig(M, left=True, right=True)
        s = np.abs(np.sum(yl.conj() * xr, axis=0)) / (
            np.linalg.norm(yl, axis=0) * np.linalg.norm(xr, axis=0)
        )
        real = np.abs(lam) > 10 * np.finfo(float).eps * nm / np.maximum(s, 1e-300)
        if np.any(real):
            return float(np.sqrt(np.mean(np.abs(lam[real]) ** 2)))
    return _norm2(M) or 1.0


def _default_poles(M: Array) -> Array:
    """Default eigenvalues for a block with open-loop matrix ``M``: a Butterworth pattern whose
    radius is the RMS modulus of the nonzero open-loop eigenvalues (the block's own time scale),
    or ``‖M‖₂`` (1 if zero) when all open-loop eigenvalues vanish."""
    return butterworth(M.shape[0], time_scale(M))
