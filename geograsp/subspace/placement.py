"""Eigenvalue assignment: the robust method (Kautsky-Nichols-Van Dooren) for several inputs, the
choice among methods, and spectra (matching, Butterworth patterns).

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg as sla

from geograsp._arrays import svd as _svd
from geograsp.errors import InputError, SolverError, described, warn
from geograsp.subspace.rank import (
    RTOL,
    _as_matrix,
    _column_normalized,
    _norm2,
    _square,
    _warn_weak_inputs,
)
from geograsp.subspace.schur import _place_schur, _place_single
from geograsp.threads import single_threaded

Array = np.ndarray


def spectrum_error(
    achieved: Array, requested: Sequence[complex] | Array, floor: float = 1.0
) -> float:
    """Largest relative distance between two spectra after optimal matching.

    Each requested eigenvalue is matched to a distinct achieved one (assignment problem);
    the error is ``max |λ_req − λ_ach| / max(floor, |λ_req|)`` (``floor`` [same unit as λ]
    keeps a requested zero from dividing by zero).
    """
    from scipy.optimize import linear_sum_assignment

    a = np.asarray(achieved, dtype=complex).ravel()
    r = np.asarray(requested, dtype=complex).ravel()
    if r.size == 0:
        return 0.0
    if a.size != r.size:
        return float("inf")
    cost = np.abs(a[:, None] - r[None, :])
    i, j = linear_sum_assignment(cost)
    return float(np.max(cost[i, j] / np.maximum(floor, np.abs(r[j]))))


def _conjugate_closed(p: Array) -> bool:
    p = np.asarray(p, dtype=complex)
    return spectrum_error(np.conj(p), p) < 1e-9


def butterworth(n: int, omega: float) -> Array:
    r"""``n`` well-damped eigenvalues on the circle of radius ``omega`` [rad/s].

    The Butterworth pattern :math:`\omega\, e^{j(\pi/2 + \pi(2k+1)/(2n))}`: distinct, conjugate
    closed, damping ratio ≥ ``sin(π/(2n))``; used as the default when no eigenvalues are given.
    """
    if n == 0:
        return np.zeros(0, dtype=complex)
    k = np.arange((n + 1) // 2)
    upper = omega * np.exp(1j * (np.pi / 2 + np.pi * (2 * k + 1) / (2 * n)))
    pairs = [x for x in upper if abs(x.imag) > 1e-12 * omega]
    p = np.array([*pairs, *np.conj(pairs)] + ([complex(-omega)] if n % 2 else []), dtype=complex)
    return np.asarray(p, dtype=complex)


@single_threaded
def place(A: object, B: object, poles: Sequence[complex] | Array) -> Array:
    """Gain ``G`` with ``eig(A + B G) = poles`` for a controllable pair (A, B).

    Works on an orthonormal basis ``Q`` of ``im B`` (its rank decided on B's normalized
    columns, so an input's units do not matter; nearly dependent inputs warn,
    :data:`WEAK_INPUT_RTOL`) of the time-normalized pair ``A/s`` (``s`` the larger of ``‖A‖₂``
    and the largest requested modulus). Methods, all O(n³):

    * several inputs: the robust method of Kautsky, Nichols & Van Dooren (their method 0,
      :func:`_place_robust`): closed-loop eigenvectors chosen in their allowable subspaces to be
      as orthogonal as possible, so the assigned eigenvalues are as insensitive as the request
      allows;
    * one input (the gain is then unique), or an eigenvalue requested more often than
      ``rank B`` (no diagonalizable closed loop exists): the Schur method of Varga, the
      algorithm of SLICOT SB01BD (:func:`_place_schur`), and the Krylov/Ackermann form
      (:func:`_place_single`) when that misses.

    The gain whose closed loop is nearest the request (:func:`spectrum_error`, relative to each
    requested eigenvalue's modulus) is returned. When it misses by more than
    :data:`PLACE_RTOL` a :class:`GeograspWarning` reports the miss and the eigenvector
    condition that causes it, and above :data:`PLACE_FAIL` the request is refused
    (:class:`SolverError`): an assignment is only as accurate as about ``eps·κ(X)·‖A‖/|λ|``,
    and a request far from the open loop through few inputs can make ``κ`` huge for *every*
    gain (:func:`friend` reports the achieved spectrum and ``κ`` in its result).

    Raises:
        InputError: wrong number of poles, or a list that is not closed under conjugation.
        SolverError: an uncontrollable pair, or a request no gain meets to :data:`PLACE_FAIL`.
    """
    a = _square(A)
    n = a.shape[0]
    b = _as_matrix(B, "B", rows=n)
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size != n:
        raise InputError(
            "poles", described(f"{p.size} eigenvalues"), f"{n} (the size of the system)"
        )
    if n == 0:
        return np.zeros((b.shape[1], 0))
    if not _conjugate_closed(p):
        raise InputError("poles", p.tolist(), "a list closed under complex conjugation")
    # rank decided on B's normalized columns (an input's units do not matter)
    sn = _svd(_column_normalized(b)[0], compute_uv=False)
    r = int(np.sum(sn > RTOL * sn[0])) if sn.size and sn[0] > 0 else 0
    if r == 0:
        raise SolverError("place: the input matrix is zero; no eigenvalue can be assigned")
    _warn_weak_inputs(sn, r, "place")
    Ub, sb, Vbt = _svd(b, full_matrices=False)
    Q = Ub[:, :r]
    s = max(_norm2(a), float(np.max(np.abs(p))), 1e-300)
    an, pn = a / s, p / s
    if r == n:
        # fully actuated: A + Q Kq = a real block form with the requested spectrum
        Kq, err = Q.T @ (_real_block(pn) - an), 0.0
    else:
        Kq, err = _best_gain(an, Q, pn, s)
    if err > PLACE_RTOL:
        _, X = np.linalg.eig(an + Q @ Kq)
        miss = (
            f"the closed loop misses the requested eigenvalues by {err:.2g} (relative); its "
            f"eigenvectors have condition {np.linalg.cond(X):.2g}, which bounds the accuracy of "
            f"any assignment of this request through {r} input(s)"
        )
        if err > PLACE_FAIL:
            raise SolverError(
                f"place: {miss}; request eigenvalues nearer the open loop's (or fewer of them)"
            )
        warn(f"place: {miss}")
    # back to the original input coordinates: B = Ub_r diag(sb) Vbt_r
    G = Vbt[:r].T @ np.diag(1.0 / sb[:r]) @ (Kq * s)
    if not np.all(np.isfinite(G)):
        raise SolverError("place: eigenvalue assignment produced a non-finite gain")
    return np.asarray(G)


PLACE_RTOL: float = 1e-6
"""A closed loop whose spectrum misses the request by more than this (relative to each
requested eigenvalue's modulus) is reported by :func:`place` with a warning."""


PLACE_FAIL: float = 0.1
"""A miss above this (10 % of an eigenvalue's modulus) is no assignment: :class:`SolverError`."""


_PLACE_ACCEPT = 1e-9
"""A method's gain is kept without trying the next when its closed loop misses the requested
spectrum by at most this."""


def _best_gain(a: Array, q: Array, p: Array, scale: float) -> tuple[Array, float]:
    """The gain (of ``a + q K``) nearest the request among the methods of :func:`place`, and
    its miss; a later method runs only when the earlier ones miss by more than
    :data:`_PLACE_ACCEPT`. ``scale``: the time normalization (``a = A / scale``), for
    messages."""
    r = q.shape[1]
    mult = max(int(np.sum(np.abs(p - x) <= 1e-9 * max(1.0, abs(x)))) for x in p)
    methods: list[Callable[[Array, Array, Array], Array | None]] = []
    if r > 1 and mult <= r:
        methods.append(_place_robust)
    methods.append(lambda a_, q_, p_: _place_schur(a_, q_, p_, scale))
    if r == 1:
        methods.append(lambda a_, q_, p_: _place_single(a_, q_[:, 0], p_)[None, :])
    best: Array | None = None
    best_err = float("inf")
    failure: SolverError | None = None
    for method in methods:
        try:
            K = method(a, q, p)
        except (SolverError, np.linalg.LinAlgError, ValueError) as exc:
            if isinstance(exc, SolverError) and failure is None:
                failure = exc
            continue
        if K is None or not np.all(np.isfinite(K)):
            continue
        err = spectrum_error(np.linalg.eigvals(a + q @ K), p, floor=1e-12)
        if err < best_err:
            best, best_err = K, err
        if best_err <= _PLACE_ACCEPT:
            break
    if best is None or (best_err > PLACE_FAIL and failure is not None):
        if failure is not None:
            raise failure
        raise SolverError("place: no method assigned the requested eigenvalues")
    return best, best_err


def _allowable(a: Array, q: Array, lams: Sequence[complex]) -> list[Array]:
    """Orthonormal bases of the allowable eigenvector subspaces
    ``S(λ) = {x : (a − λI) x ∈ im q} = ker U₁ᵀ(a − λI)`` (``U₁`` a basis of ``(im q)^⊥``).

    With ``x = q y + U₁ z`` the condition reads ``(M₂ − λI) z = −M₁ y`` (``M₁ = U₁ᵀ a q``,
    ``M₂ = U₁ᵀ a U₁``), so one complex Schur form ``M₂ = W T Wᴴ`` gives every
    ``S(λ) = span(q − U₁ W (T − λI)⁻¹ Wᴴ M₁)`` by a triangular solve: O(n³) once and
    O(n² m) an eigenvalue. Where ``λ`` is (nearly) an eigenvalue of ``M₂`` the kernel is taken
    by an SVD instead. Real for real ``λ``."""
    n, r = q.shape
    Qf = np.linalg.qr(q, mode="complete")[0]
    u1 = Qf[:, r:]
    M1 = u1.T @ a @ q
    T, W = sla.schur(u1.T @ a @ u1, output="complex")
    WM1 = W.conj().T @ M1
    out = []
    for lam in lams:
        d = np.abs(np.diag(T) - lam)
        if d.size and float(np.min(d)) > 1e-8 * max(1.0, abs(lam)):
            Y = sla.solve_triangular(T - lam * np.eye(T.shape[0]), WM1)
            S = q - u1 @ (W @ Y)
        else:
            S = _svd(u1.T @ (a - lam * np.eye(n)))[2][n - r :].conj().T
        out.append(np.linalg.qr(S.real if lam.imag == 0 else S)[0])
    return out


_ROBUST_ENOUGH = 1e4
""":func:`_place_robust` stops sweeping once ``κ_F(X) = √n ‖X⁻¹‖_F`` is below this."""


def _place_robust(a: Array, q: Array, p: Array, sweeps: int = 6) -> Array:
    r"""Robust assignment (Kautsky, Nichols & Van Dooren 1985, method 0) for ``r = rank q > 1``.

    The closed-loop eigenvectors ``x_j`` are chosen in their allowable subspaces ``S(λ_j)``
    (:func:`_allowable`); a sweep replaces each ``x_j`` by the unit vector of ``S(λ_j)`` nearest
    the direction orthogonal to all the other eigenvectors (the ``j``-th row of ``X⁻¹``), which
    decreases ``‖X⁻¹‖_F`` and so the eigenvalue sensitivities; ``X⁻¹`` follows each column by
    a Sherman–Morrison update (O(n²)), so a sweep costs O(n³). A conjugate pair takes a complex
    column and its conjugate; the gain ``qᵀ(X Λ X⁻¹ − a)`` is real. Sweeps stop when
    ``‖X⁻¹‖_F`` improves by less than 2 %, when ``κ_F(X) ≤`` :data:`_ROBUST_ENOUGH`, or after
    ``sweeps`` (the first few give nearly all the gain: 1e-3 → 1e-5 relative miss on a
    200-state chain, where ten give 8e-6)."""
    n, r = q.shape
    tol = 1e-12 * np.maximum(1.0, np.abs(p))
    reals = np.sort(p[np.abs(p.imag) <= tol].real)
    ups = p[p.imag > tol]
    lam = np.concatenate([reals.astype(complex), np.ravel(np.column_stack([ups, ups.conj()]))])
    kinds = [0] * reals.size + [1, 2] * ups.size  # real, pair's first, pair's conjugate
    bases = iter(_allowable(a, q, [z for z, k in zip(lam, kinds, strict=True) if k != 2]))
    S = [next(bases) if k != 2 else np.zeros((n, 0)) for k in kinds]
    rng = np.random.default_rng(20261216)
    X = np.zeros((n, n), dtype=complex)
    for j, k in enumerate(kinds):
        v = np.conj(X[:, j - 1]) if k == 2 else S[j] @ rng.standard_normal(r)
        X[:, j] = v / np.linalg.norm(v)
    Xi = np.linalg.inv(X)
    prev = float(np.linalg.norm(Xi))
    for _ in range(sweeps):
        if np.sqrt(n) * prev <= _ROBUST_ENOUGH:
            break  # κ_F(X) this small already determines the eigenvalues to ~1e-12
        for j, k in enumerate(kinds):
            if k == 2:
                continue
            y = Xi[j].conj()
            v = S[j] @ (S[j].conj().T @ y)
            nv = float(np.linalg.norm(v))
            if nv <= 1e-12 * float(np.linalg.norm(y)):
                continue
            v = v.real / nv if k == 0 else v / nv
            for jj, vv in [(j, v)] + ([(j + 1, np.conj(v))] if k == 1 else []):
                den = Xi[jj] @ vv
                if abs(den) < 1e-8:
                    break  # the new column would make X singular: keep the old one
                Xi -= np.outer(Xi @ (vv - X[:, jj]), Xi[jj]) / den
                X[:, jj] = vv
        Xi = np.linalg.inv(X)  # refresh: no drift of the updates from one sweep to the next
        cur = float(np.linalg.norm(Xi))
        if cur > 0.98 * prev:
            break
        prev = cur
    M = np.linalg.solve(X.T, (X * lam[None, :]).T).T.real
    return np.asarray(q.T @ (M - a))


def _real_block(p: Array) -> Array:
    """A real matrix with spectrum ``p`` (conjugate pairs as 2×2 rotation blocks)."""
    n = p.size
    M = np.zeros((n, n))
    used = np.zeros(n, dtype=bool)
    i = 0
    order = np.argsort(-np.abs(p.imag))
    for k in order:
        if used[k]:
            continue
        used[k] = True
        if abs(p[k].imag) > 1e-12 * max(1.0, abs(p[k])):
            j = next(
                jj
                for jj in order
                if not used[jj] and abs(p[jj] - np.conj(p[k])) < 1e-9 * max(1, abs(p[k]))
            )
            used[j] = True
            M[i : i + 2, i : i + 2] = [[p[k].real, abs(p[k].imag)], [-abs(p[k].imag), p[k].real]]
            i += 2
        else:
            M[i, i] = p[k].real
            i += 1
    return M
