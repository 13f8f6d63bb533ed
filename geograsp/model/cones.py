r"""Friction limits of a grasp's contacts: margins, and the convex program that maximizes the
smallest one.

A unilateral contact ``i`` (one with a normal) holds while its normal force is positive and its
tangential force ``f_t`` and torsion ``m`` (soft-finger and complete contacts in space) lie in the
elliptic limit surface

.. math:: \lambda_i = \frac{\sqrt{\|f_{t,i}\|^2 + (\mu_i m_i / \mu_{t,i})^2}}{\mu_i f_{n,i}}
   \le 1,

with ``μ`` the Coulomb coefficient and ``μ_t`` [m] the torsional friction (the largest torsion is
``μ_t f_n``). Its friction margin is :math:`\mu f_n (1 - \lambda)` [N] (the distance to the limit
measured as a tangential force) and its relative margin :math:`1 - \lambda`. Frictionless
contacts only need ``f_n > 0`` (relative margin 1 while pressing); contacts without a normal
(``axes: world``, the paper's bonded springs) have none and are left out (NaN).

The best smallest relative margin over forces ``t = c + E y`` (an affine family: the preload's
balancing forces, or the preload plus a reachable internal force) is a generalized fractional
program. It is solved by Dinkelbach's iteration: with :math:`N_i = \mu f_n - \|\cdot\|` and
:math:`D_i = \mu f_n`, each step solves the second-order cone program
:math:`\max_{y, s}\ s` s.t. :math:`N_i - \rho_k D_i \ge s` (one Lorentz cone per contact, two
half-planes in a plane), then sets :math:`\rho_{k+1} = \min_i N_i / D_i`; ``ρ`` rises
monotonically to the optimum, in 2–10 steps on the shipped grasps (Clarabel, solved directly),
and one last solve picks the smallest forces that keep it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from geograsp.model.geometry import Contact

Array = np.ndarray

_ZERO = np.zeros(1)


@dataclass(frozen=True)
class Cones:
    """The friction limits of a list of contacts as index arrays into the force rows ``t``
    (length T); a missing row is index ``T``, a zero appended to ``t``.

    Attributes:
        contact: index of each limited (unilateral) contact in the contact list.
        normal: row of its normal force. tangent: (m × 2) rows of its tangential forces.
        torsion: row of its torsion about the normal. mu: μ (0 for frictionless).
        torsion_scale: ``μ / μ_t`` [1/m] (0 where there is no torsion row).
        planar: contacts in a plane (one tangent, limited by two half-planes).
        n_contacts: number of contacts in the list. rows: T.
    """

    contact: Array
    normal: Array
    tangent: Array
    torsion: Array
    mu: Array
    torsion_scale: Array
    planar: bool
    n_contacts: int
    rows: int

    @staticmethod
    def of(contacts: tuple[Contact, ...] | list[Contact], planar: bool) -> Cones:
        """The cones of ``contacts`` (in the order of ``t``)."""
        T = sum(c.rows for c in contacts)
        idx: list[int] = []
        nrm: list[int] = []
        tan: list[list[int]] = []
        tor: list[int] = []
        mu: list[float] = []
        ts: list[float] = []
        k = 0
        for i, c in enumerate(contacts):
            r = c.roles
            if r.normal is not None:
                idx.append(i)
                nrm.append(k + r.normal)
                frictional = c.model != "frictionless"
                tt = [k + j for j in r.tangents] if frictional else []
                tan.append([*tt, T, T][:2])
                has_t = frictional and r.torsion is not None and not planar
                tor.append(k + r.torsion if has_t and r.torsion is not None else T)
                mu.append(c.friction if frictional else 0.0)
                ts.append(c.friction / c.torsional_friction if has_t else 0.0)
            k += c.rows
        return Cones(
            contact=np.array(idx, dtype=int),
            normal=np.array(nrm, dtype=int),
            tangent=np.array(tan, dtype=int).reshape(len(idx), 2),
            torsion=np.array(tor, dtype=int),
            mu=np.array(mu, dtype=float),
            torsion_scale=np.array(ts, dtype=float),
            planar=planar,
            n_contacts=len(contacts),
            rows=T,
        )

    @property
    def frictional(self) -> Array:
        """Mask of the limited contacts with friction rows (μ > 0)."""
        return np.asarray(self.mu > 0)

    def parts(self, t: Array) -> tuple[Array, Array]:
        """``(f_n, ‖(f_t, μ m / μ_t)‖)`` of each limited contact [N]; ``t`` may be (..., T)."""
        fn, ft2 = self.squared_parts(t)
        return fn, np.sqrt(ft2)

    def squared_parts(self, t: Array) -> tuple[Array, Array]:
        """``(f_n, ‖(f_t, μ m / μ_t)‖²)`` of each limited contact [N, N²] (no square root: the
        contact law's all-inside test compares squares)."""
        if t.ndim == 1:  # one sample, on the plant's hot path: plain indexing
            te = np.concatenate((t, _ZERO))
            ft, fn, m = te[self.tangent], te[self.normal], te[self.torsion]
        else:
            te = np.concatenate([t, np.zeros((*t.shape[:-1], 1))], axis=-1)
            ft, fn, m = te[..., self.tangent], te[..., self.normal], te[..., self.torsion]
        m = m * self.torsion_scale
        return fn, (ft * ft).sum(axis=-1) + m * m

    def margins(self, t: Array) -> tuple[Array, Array]:
        """Per contact of the list (NaN where unlimited): friction margin ``μ f_n (1 − λ)`` [N]
        and relative margin ``1 − λ`` (frictionless: ``f_n`` and 1 while pressing; a contact
        with ``f_n ≤ 0`` has relative margin 0 if it carries nothing, else −1)."""
        fn, ft = self.parts(t)
        shape = (*t.shape[:-1], self.n_contacts)
        absolute = np.full(shape, np.nan)
        relative = np.full(shape, np.nan)
        fr = self.mu > 0
        a = np.where(fr, self.mu * fn - ft, fn)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(fn > 0, np.where(fr, a / (self.mu * fn), 1.0), 0.0)
        rel = np.where((fn <= 0) & (ft > 0), -1.0, rel)
        absolute[..., self.contact] = a
        relative[..., self.contact] = rel
        return absolute, relative


@dataclass(frozen=True)
class MarginProgram:
    """The result of :func:`maximize_margin`: ``y``, the forces ``t = c + E y``, the best
    smallest relative margin ``rho`` and the Dinkelbach steps taken; ``status`` is ``solved``,
    ``infeasible`` (no such forces inside the cones: ``y``, when the other constraints can be
    met, are then the forces of least relative violation, ``rho < 0``; else NaN) or
    ``unbounded`` (no limited contact with friction)."""

    y: Array
    t: Array
    rho: float
    steps: int
    status: str


def maximize_margin(
    cones: Cones,
    c: Array,
    E: Array,
    A_eq: Array | None = None,
    b_eq: Array | None = None,
    f_min: float = 0.0,
    f_max: float = np.inf,
    y_max: float | None = None,
    weights: Array | None = None,
    max_steps: int = 12,
    balls: list[tuple[Array, float]] | None = None,
    rho0: float = 0.0,
) -> MarginProgram:
    r"""Forces ``t = c + E y`` with the largest smallest relative friction margin (module
    docstring), subject to ``A_eq y = b_eq``, every normal force in ``[f_min, f_max]`` [N],
    ``‖y‖ ≤ y_max`` and ``‖R y‖ ≤ r`` for each ``(R, r)`` of ``balls``; ``rho0``: a smallest
    relative margin some admissible ``y`` is known to reach (the first step's level; 0 when
    none is known). Steps stop when the margin gains less than 1e-6 of itself. Among the maximizers
    it takes the one of smallest :math:`\|{\rm diag}(w)\, t\|` (``weights``: 1 on force rows,
    one over a stated length on moment rows): a last solve minimizes it with the margin held to
    within 1e-7 of the best.
    """
    import clarabel

    T, ny = E.shape
    ball = [(np.eye(ny), y_max)] if y_max is not None else []
    ball += balls or []
    fr = np.nonzero(cones.frictional)[0]
    if fr.size == 0:
        return MarginProgram(np.zeros(ny), c.copy(), np.nan, 0, "unbounded")
    w = np.ones(T) if weights is None else weights
    scale = max(f_max if np.isfinite(f_max) else 0.0, f_min, float(np.abs(c).max()), 1e-300)
    nx = ny + 1  # y, then s
    Ew = w[:, None] * E
    # a small pull towards small forces keeps a step bounded when f_max is infinite
    P = np.zeros((nx, nx))
    P[:ny, :ny] = 2e-6 / scale * (Ew.T @ Ew)
    q = np.zeros(nx)
    q[:ny] = 2e-6 / scale * (Ew.T @ (w * c))
    q[ny] = -1.0
    Ee = np.vstack([E, np.zeros((1, ny))])
    ce = np.concatenate([c, [0.0]])
    rho, steps, y = max(rho0, 0.0), 0, np.zeros(ny)
    # D_i(t_k): each contact's margin measured relative to it; the first step's from the
    # normal forces of c (the preload, when squeezing) or the upper bound
    fn0 = cones.parts(c)[0] if np.any(c) else np.full(len(cones.mu), scale)
    dk = np.maximum(cones.mu * np.maximum(fn0, f_min), 1e-12 * scale)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    step = _Steps.of(cones, fr, Ee, ce, ny, A_eq, b_eq, f_min, f_max, ball)
    Pc = _csc(np.triu(P))
    while steps < max_steps:
        A, b = step.at(rho, dk)
        sol = clarabel.DefaultSolver(Pc, q, _csc(A), b, step.cones, settings).solve()
        steps += 1
        if str(sol.status) not in ("Solved", "AlmostSolved"):
            if steps == 1:
                return MarginProgram(
                    np.full(ny, np.nan), np.full(T, np.nan), np.nan, steps, "infeasible"
                )
            break  # keep the last solved step
        y = np.asarray(sol.x[:ny], dtype=float)
        s = float(sol.x[ny])
        t = c + E @ y
        new = float(np.min(cones.margins(t)[1][cones.contact[fr]]))
        if steps == 1 and s < -1e-9:  # no forces inside the cones: the least violating ones
            return MarginProgram(y, t, new, steps, "infeasible")
        if s <= 1e-9 or new - rho <= 1e-6 * max(abs(rho), 1e-3):
            rho = max(rho, new)
            break
        rho = new
        dk = np.maximum(cones.mu * cones.parts(t)[0], 1e-12 * scale)
    # polish: the smallest weighted forces that keep the margin found (to 1e-7 of it)
    target = rho - 1e-7 * max(abs(rho), 1e-3)
    A, b = step.at(target, dk)
    A = np.vstack([A, np.eye(1, ny + 1, ny) * -1.0])  # s ≥ 0
    b = np.append(b, 0.0)
    cone = [*step.cones, clarabel.NonnegativeConeT(1)]
    Pp = np.zeros((nx, nx))
    Pp[:ny, :ny] = 2.0 * (Ew.T @ Ew)
    qp = np.zeros(nx)
    qp[:ny] = 2.0 * (Ew.T @ (w * c))
    sol = clarabel.DefaultSolver(_csc(np.triu(Pp)), qp, _csc(A), b, cone, settings).solve()
    steps += 1
    if str(sol.status) in ("Solved", "AlmostSolved"):
        y = np.asarray(sol.x[:ny], dtype=float)
        rho = float(np.min(cones.margins(c + E @ y)[1][cones.contact[fr]]))
    return MarginProgram(y, c + E @ y, rho, steps, "solved")


@dataclass(frozen=True)
class _Steps:
    """The step programs of one :func:`maximize_margin` call, affine in ``ρ`` and in the
    per-contact scales ``dk``: ``A(ρ, dk) = A0 + ρ ΔA`` with ``dk`` in column ``ny`` of the rows
    ``dk_rows`` (contact ``dk_owner``), ``b(ρ) = b0 + ρ Δb``; built from two
    :func:`_program` calls instead of one a step."""

    A0: Array
    dA: Array
    b0: Array
    db: Array
    dk_rows: Array
    dk_owner: Array
    ny: int
    cones: list[Any]

    @staticmethod
    def of(
        cones: Cones,
        fr: Array,
        Ee: Array,
        ce: Array,
        ny: int,
        A_eq: Array | None,
        b_eq: Array | None,
        f_min: float,
        f_max: float,
        balls: list[tuple[Array, float]],
    ) -> _Steps:
        tag = np.arange(1.0, len(cones.mu) + 1.0)  # dk_j = j + 1 marks contact j's rows
        args = (A_eq, b_eq, f_min, f_max, balls)
        A0, b0, cone = _program(cones, fr, Ee, ce, ny, 0.0, tag, *args)
        A1, b1, _ = _program(cones, fr, Ee, ce, ny, 1.0, tag, *args)
        rows = np.nonzero(A0[:, ny])[0]
        owner = np.rint(A0[rows, ny]).astype(int) - 1
        A0 = A0.copy()
        A0[:, ny] = 0.0
        A1[:, ny] = 0.0
        return _Steps(A0, A1 - A0, b0, b1 - b0, rows, owner, ny, cone)

    def at(self, rho: float, dk: Array) -> tuple[Array, Array]:
        """``(A, b)`` of the step at ``rho`` with scales ``dk``."""
        A = self.A0 + rho * self.dA
        A[self.dk_rows, self.ny] = dk[self.dk_owner]
        return A, self.b0 + rho * self.db


def _program(
    cones: Cones,
    fr: Array,
    Ee: Array,
    ce: Array,
    ny: int,
    rho: float,
    dk: Array,
    A_eq: Array | None,
    b_eq: Array | None,
    f_min: float,
    f_max: float,
    balls: list[tuple[Array, float]],
) -> tuple[Array, Array, list[Any]]:
    """The step program at ``rho`` in Clarabel's form ``A x + s = b``, ``s`` in the cones
    (``x = [y, s]``; rows of ``t`` are ``ce + Ee y``, with the zero row appended): contact
    ``j``'s margin ``N_j − ρ D_j`` is at least ``s · dk[j]`` (the generalized Dinkelbach
    step of Crouzeix, Ferland and Schaible, superlinear where the plain one is linear)."""
    import clarabel

    rows_A: list[Array] = []
    rows_b: list[Array] = []
    cones_out: list[Any] = []

    def add(A: Array, b: Array, cone: Any) -> None:
        rows_A.append(A)
        rows_b.append(b)
        cones_out.append(cone)

    def lin(r: Array, coef: float = 1.0) -> tuple[Array, Array]:
        """Rows of ``coef · t[r]`` as (A part on y, constant)."""
        return coef * Ee[r], coef * ce[r]

    if A_eq is not None and A_eq.shape[0]:
        assert b_eq is not None
        add(np.hstack([A_eq, np.zeros((A_eq.shape[0], 1))]), b_eq, clarabel.ZeroConeT(len(b_eq)))
    # normal bounds: f_n ≥ f_min → −f_n + s = −f_min; f_n ≤ f_max
    An, cn = lin(cones.normal)
    nn = len(cones.normal)
    bounds_A = [np.hstack([-An, np.zeros((nn, 1))])]
    bounds_b = [cn - f_min]
    if np.isfinite(f_max):
        bounds_A.append(np.hstack([An, np.zeros((nn, 1))]))
        bounds_b.append(f_max - cn)
    Ab, bb = np.vstack(bounds_A), np.concatenate(bounds_b)
    add(Ab, bb, clarabel.NonnegativeConeT(len(bb)))
    if cones.planar:  # (1 − ρ) μ f_n − s ∓ f_t ≥ 0, as  A x + s_c = b  with s_c ≥ 0
        Ar, br = [], []
        for j in fr:
            a_n, c_n = lin(np.array([cones.normal[j]]), (1 - rho) * cones.mu[j])
            a_t, c_t = lin(np.array([cones.tangent[j, 0]]))
            for sg in (1.0, -1.0):
                Ar.append(np.concatenate([-(a_n - sg * a_t)[0], [dk[j]]]))
                br.append(float((c_n - sg * c_t)[0]))
        add(np.array(Ar), np.array(br), clarabel.NonnegativeConeT(len(br)))
    else:  # ((1 − ρ) μ f_n − s, f_t, μ m / μ_t) in the Lorentz cone
        for j in fr:
            a_n, c_n = lin(np.array([cones.normal[j]]), (1 - rho) * cones.mu[j])
            a_t, c_t = lin(cones.tangent[j])
            parts_A = [np.concatenate([-a_n[0], [dk[j]]])]
            parts_b = [float(c_n[0])]
            for k in range(2):
                parts_A.append(np.concatenate([-a_t[k], [0.0]]))
                parts_b.append(float(c_t[k]))
            if cones.torsion_scale[j] > 0:
                a_m, c_m = lin(np.array([cones.torsion[j]]), cones.torsion_scale[j])
                parts_A.append(np.concatenate([-a_m[0], [0.0]]))
                parts_b.append(float(c_m[0]))
            add(np.array(parts_A), np.array(parts_b), clarabel.SecondOrderConeT(len(parts_b)))
    for R, r in balls:  # (r, R y) in the Lorentz cone
        Ay = np.zeros((R.shape[0] + 1, ny + 1))
        Ay[1:, :ny] = -R
        by = np.zeros(R.shape[0] + 1)
        by[0] = r
        add(Ay, by, clarabel.SecondOrderConeT(R.shape[0] + 1))
    return np.vstack(rows_A), np.concatenate(rows_b), cones_out


def _csc(M: Array) -> Any:
    """``M`` as a scipy CSC matrix, built from its nonzeros column by column."""
    import scipy.sparse as sp

    nz = M.T != 0
    rows = np.nonzero(nz)[1]
    indptr = np.concatenate([[0], np.cumsum(nz.sum(axis=1))])
    return sp.csc_matrix((M.T[nz], rows, indptr), shape=M.shape)


__all__ = ["Cones", "MarginProgram", "maximize_margin"]
