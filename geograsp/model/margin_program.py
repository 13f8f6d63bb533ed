r"""The convex program of the friction margins: forces of an affine family with the largest
smallest relative friction margin (:mod:`geograsp.model.cones` defines the margins).

The best smallest relative margin over forces ``t = c + E y`` (an affine family: the preload's
balancing forces, or the preload plus a reachable internal force) is a generalized fractional
program. It is solved by Dinkelbach's iteration: with :math:`N_i = \mu f_n - \|\cdot\|` and
:math:`D_i = \mu f_n`, each step solves the second-order cone program
:math:`\max_{y, s}\ s` s.t. :math:`N_i - \rho_k D_i \ge s` (one Lorentz cone per contact, two
half-planes in a plane), then sets :math:`\rho_{k+1} = \min_i N_i / D_i`; ``ρ`` rises
monotonically to the optimum, superlinearly (gains of 5e-2, 3e-3, 8e-6, 1e-9 on the Allegro
squeeze), in 1–9 steps on the shipped grasps; it stops after a step that gains less than 1e-4
of the margin (on the Allegro squeeze the next would add ~1e-8), and one last solve picks the
smallest forces that keep it. The steps share one Clarabel solver whose data are updated in
place. Where no forces lie inside the cones (the first step's ``s < 0``) the same steps go on
below zero, to the forces of least relative violation. The program is homogeneous in the
forces, so it is solved for forces over their largest bound or datum: the answer is the same
in any force unit (it was not: a pull towards small forces grew with the unit, and a 1e5 N
pinch had its optimal margin halved).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from geograsp.model.cones import Cones

Array = np.ndarray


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
    polish: bool = True,
) -> MarginProgram:
    r"""Forces ``t = c + E y`` with the largest smallest relative friction margin (module
    docstring), subject to ``A_eq y = b_eq``, every normal force in ``[f_min, f_max]`` [N],
    ``‖y‖ ≤ y_max`` and ``‖R y‖ ≤ r`` for each ``(R, r)`` of ``balls``; ``rho0``: the
    smallest relative margin of ``y = 0`` when it is admissible (the first step's level, and
    the answer when no step improves on it; 0 when unknown). Steps stop when the margin gains
    less than 1e-4 of itself. Without
    ``polish`` the last step's forces are returned as they are (for a verdict: with
    ``max_steps=1``, whether any forces lie inside the cones, one solve). Among the maximizers
    it takes the one of smallest :math:`\|{\rm diag}(w)\, t\|` (``weights``: 1 on force rows,
    one over a stated length on moment rows): a last solve minimizes it with the margin held to
    within 1e-7 of the best.

    The steps share one Clarabel solver: they differ only in the values of ``A`` and ``b``
    (:class:`_Layout`), so each later step updates them in place instead of setting the
    solver up again (equilibration, symbolic factorization).
    """
    import clarabel

    T, ny = E.shape
    fr = np.nonzero(cones.frictional)[0]
    if fr.size == 0:
        return MarginProgram(np.zeros(ny), c.copy(), np.nan, 0, "unbounded")
    # the program is homogeneous in the forces: it is solved for forces / ``unit`` (so that
    # 1e5 N grasps are as well conditioned as 1 N ones, and the answer does not change with
    # the force unit), and ``y`` scaled back
    # the unit is the data's own size (the forces c, the wrench b_eq, the lower bound), not a
    # far cap: over f_max = 1e7 a 2 N wrench became 2e-7, below the solver's tolerances
    mags = [f_min, float(np.abs(c).max(initial=0.0))]
    if b_eq is not None:
        mags.append(float(np.abs(b_eq).max(initial=0.0)))
    unit = max(mags)
    if not (unit > 0 and np.isfinite(unit)):
        unit = f_max if 0 < f_max < np.inf else 1.0
    c0 = c
    c, f_min, f_max = c / unit, f_min / unit, f_max / unit
    b_eq = None if b_eq is None else np.asarray(b_eq, dtype=float) / unit
    ball = [(np.eye(ny), y_max / unit)] if y_max is not None else []
    ball += [(R, r / unit) for R, r in balls or []]

    def result(y: Array, rho: float, steps: int, status: str) -> MarginProgram:
        return MarginProgram(y * unit, c0 + E @ (y * unit), rho, steps, status)

    def admissible(y: Array, t: Array) -> bool:
        """The point ``y`` (forces ``t = c + E y``) meets the equalities, the balls (to 1e-6
        of their radius) and the normal bounds (to 1e-6 of the unit): a solve that stopped
        'almost solved' or a polish can miss them."""
        if A_eq is not None and b_eq is not None and A_eq.shape[0]:
            miss = float(np.linalg.norm(A_eq @ y - b_eq))
            if miss > 1e-6 * max(1.0, float(np.linalg.norm(b_eq))):
                return False
        if any(np.linalg.norm(R @ y) > r * (1 + 1e-6) for R, r in ball):
            return False
        fn = cones.parts(t)[0]
        return bool(np.all(fn >= f_min - 1e-6) and np.all(fn <= f_max * (1 + 1e-9) + 1e-6))

    w = np.ones(T) if weights is None else weights
    nx = ny + 1  # y, then s
    Ew = w[:, None] * E
    EwE = Ew.T @ Ew
    Ewc = Ew.T @ (w * c)
    # a small pull towards small forces keeps a step bounded when f_max is infinite
    P = np.zeros((nx, nx))
    P[:ny, :ny] = 2e-6 * EwE
    q = np.zeros(nx)
    q[:ny] = 2e-6 * Ewc
    q[ny] = -1.0
    Ee = np.vstack([E, np.zeros((1, ny))])
    ce = np.concatenate([c, [0.0]])
    level, steps = max(rho0, 0.0), 0
    # the best point so far and its margin: y = 0 reaches rho0 when one is given
    best_y, best = (np.zeros(ny), rho0) if rho0 > 0 else (None, -np.inf)
    # D_i(t_k): each contact's margin measured relative to it; the first step's from the
    # normal forces of c (the preload, when squeezing) or the upper bound
    fn0 = cones.parts(c)[0] if np.any(c) else np.full(len(cones.mu), 1.0)
    # each step's scales D_i(t_k), floored at 1e-3 of the force scale: a contact left unloaded
    # (f_n ≈ 0) would otherwise get no weight in the step and hold the smallest margin where it
    # is (any positive scales keep the steps monotone; D_i itself makes them superlinear)
    dk_floor = np.maximum(1e-3 * cones.mu, 1e-12)
    dk = np.maximum(cones.mu * np.maximum(fn0, f_min), dk_floor)
    best_dk = dk
    settings = _settings()
    lay = _Layout.of(cones, fr, Ee, ce, ny, A_eq, b_eq, f_min, f_max, ball)
    solver: Any = None
    infeasible, upper = False, np.inf
    while steps < max_steps:
        data, b = lay.at(level, dk)
        if solver is None:
            solver = clarabel.DefaultSolver(
                _csc(np.triu(P)), q, lay.matrix(data), b, lay.cones, settings
            )
        else:
            solver.update(A=data, b=b)
        sol = solver.solve()
        steps += 1
        if str(sol.status) not in ("Solved", "AlmostSolved"):
            if steps == 1 and best_y is None:
                return result(np.full(ny, np.nan), np.nan, steps, "infeasible")
            break  # keep the best solved step (or y = 0 and its rho0)
        y = np.asarray(sol.x[:ny], dtype=float)
        s = float(sol.x[ny])
        t = c + E @ y
        new = float(np.min(cones.margins(t)[1][cones.contact[fr]]))
        prev, prev_upper = best, upper
        if new > best and admissible(y, t):
            best_y, best, best_dk = y, new, np.maximum(cones.mu * cones.parts(t)[0], dk_floor)
        if steps == 1 and s < -1e-9:
            if rho0 > 0:  # y = 0 reaches rho0 > 0 and has s = 0: a numerical miss, keep it
                break
            # no forces inside the cones: the steps go on below 0 towards the least relative
            # violation (the first step alone maximizes the violation over μ f_max)
            infeasible, upper = True, 0.0
        if infeasible:
            if steps > 1 and s < -1e-9:  # no forces reach this level: the optimum is below
                upper = min(upper, level)
            elif steps > 1 and level == prev and best - prev <= 1e-4 * abs(prev):
                break  # a Dinkelbach step from the best point gained nothing
            elif steps > 1 and best == prev and upper == prev_upper:
                break  # a probe that moved neither bound would only repeat
            if upper - best <= 1e-4 * max(abs(best), 1e-3):
                break
            # Dinkelbach from the best point; but a contact near f_n = 0 that carries a
            # tangential force can put it at -1e12, where the step program is ill-posed: more
            # than a decade below the bracket's top, probe the geometric mean instead, and
            # no deeper than 1000 times the top (a tangential force 1000 μ f_n)
            top = max(abs(upper), 1.0)
            probe = max(-float(np.sqrt(-best * top)), -1e3 * top)
            level = best if best >= -10.0 * top else probe
        elif s <= 1e-9 or new - level <= 1e-4 * max(abs(level), 1e-3):
            break
        else:
            level = new
        if level == best:
            dk = best_dk
        else:
            dk = np.maximum(cones.mu * cones.parts(t)[0], dk_floor)
    if best_y is None:  # no step (max_steps 0) or none admissible
        return result(np.full(ny, np.nan), np.nan, steps, "infeasible")
    if infeasible:
        return result(best_y, best, steps, "infeasible")
    if not polish:
        return result(best_y, best, steps, "solved")
    # polish: the smallest weighted forces that keep the margin found (to 1e-7 of it)
    target = best - 1e-7 * max(abs(best), 1e-3)
    # is the step program with s fixed at 0 (s free in a sliver [0, ~1e-7] was a degenerate
    # direction for the interior-point method: 20-28 iterations, and on the Baxter hug's
    # squeeze a divergence to the 200-iteration limit); one that has not converged in 50
    # iterations will not, and the best step's forces are kept
    data, b = lay.at(target, best_dk)
    A = lay.dense(data)[:, :ny]
    settings.max_iter = 50
    sol = clarabel.DefaultSolver(
        _csc(np.triu(2.0 * EwE)), 2.0 * Ewc, _csc(A), b, lay.cones, settings
    ).solve()
    steps += 1
    if str(sol.status) in ("Solved", "AlmostSolved"):
        y = np.asarray(sol.x[:ny], dtype=float)
        t = c + E @ y
        rho = float(np.min(cones.margins(t)[1][cones.contact[fr]]))
        if rho >= target - 1e-9 and admissible(y, t):  # else it missed a constraint: keep the best
            return result(y, rho, steps, "solved")
    return result(best_y, best, steps, "solved")


def _settings() -> Any:
    """Clarabel's settings for the margin programs: quiet, without presolve (which would
    forbid the in-place updates between steps)."""
    import clarabel

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False
    return settings


@dataclass(frozen=True)
class _Layout:
    """The step programs of one :func:`maximize_margin` call in Clarabel's form
    ``A x + s = b``, ``s`` in ``cones`` (``x = [y, s]``; rows of ``t`` are ``ce + Ee y``, with a
    zero row appended for missing rows): contact ``j``'s margin ``N_j − ρ D_j`` is at least
    ``s · dk[j]`` (the generalized Dinkelbach step of Crouzeix, Ferland and Schaible,
    superlinear where the plain one is linear).

    ``A`` is affine in ``ρ`` and in the per-contact scales ``dk`` (column ``ny`` of the rows
    ``dk_rows``, contact ``dk_owner``), ``b`` affine in ``ρ``; both are kept as the values of
    one fixed sparsity pattern (CSC order), so a step is two vector operations.
    """

    data0: Array
    ddata: Array
    b0: Array
    db: Array
    dk_slots: Array
    dk_owner: Array
    shape: tuple[int, int]
    indices: Array
    indptr: Array
    mask: Array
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
    ) -> _Layout:
        import clarabel

        blocks: list[tuple[Array, Array, Array, Array]] = []  # (A0 on y, dA on y, b0, db)
        out: list[Any] = []
        dk_rows: list[Array] = []
        dk_owner: list[Array] = []
        m = 0

        def add(A0: Array, b0: Array, dA: Array | None = None, db: Array | None = None) -> None:
            nonlocal m
            blocks.append(
                (
                    A0,
                    np.zeros_like(A0) if dA is None else dA,
                    b0,
                    np.zeros_like(b0) if db is None else db,
                )
            )
            m += A0.shape[0]

        if A_eq is not None and A_eq.shape[0]:
            assert b_eq is not None
            add(A_eq, np.asarray(b_eq, dtype=float))
            out.append(clarabel.ZeroConeT(A_eq.shape[0]))
        # normal bounds: f_n ≥ f_min → −f_n + s = −f_min (s ≥ 0); f_n ≤ f_max
        En, cn = Ee[cones.normal], ce[cones.normal]
        if np.isfinite(f_max):
            add(np.vstack([-En, En]), np.concatenate([cn - f_min, f_max - cn]))
        else:
            add(-En, cn - f_min)
        out.append(clarabel.NonnegativeConeT(blocks[-1][0].shape[0]))
        mu = cones.mu[fr]
        En, cn = Ee[cones.normal[fr]], ce[cones.normal[fr]]
        if cones.planar and not (cones.rolling_scale[fr] > 0).any():
            # (1 − ρ) μ f_n ∓ f_t ≥ s dk: two half-planes a contact
            Et, ct = Ee[cones.tangent[fr, 0]], ce[cones.tangent[fr, 0]]
            A0 = np.vstack([-(mu[:, None] * En - Et), -(mu[:, None] * En + Et)])
            dA = np.vstack([mu[:, None] * En] * 2)
            b0 = np.concatenate([mu * cn - ct, mu * cn + ct])
            db = np.concatenate([-mu * cn] * 2)
            dk_rows.append(m + np.arange(2 * fr.size))
            dk_owner.append(np.concatenate([fr, fr]))
            add(A0, b0, dA, db)
            out.append(clarabel.NonnegativeConeT(2 * fr.size))
        else:  # ((1 − ρ) μ f_n − s dk, f_t, μ m / μ_t, μ m_r / ρ) in a Lorentz cone a contact
            src: list[int] = []
            coef: list[float] = []
            first: list[int] = []
            for j in fr:
                fric, scale = cones.friction_rows(int(j))
                first.append(len(src))
                src += [int(cones.normal[j]), *fric]
                coef += [float(cones.mu[j]), *scale]
                out.append(clarabel.SecondOrderConeT(1 + len(fric)))
            k = np.asarray(coef)
            heads = np.asarray(first)
            A0 = -k[:, None] * Ee[src]
            b0 = k * ce[src]
            dA = np.zeros_like(A0)
            db = np.zeros_like(b0)
            dA[heads] = mu[:, None] * En
            db[heads] = -mu * cn
            dk_rows.append(m + heads)
            dk_owner.append(fr)
            add(A0, b0, dA, db)
        for R, r in balls:  # (r, R y) in the Lorentz cone
            add(np.vstack([np.zeros((1, ny)), -R]), np.concatenate([[r], np.zeros(R.shape[0])]))
            out.append(clarabel.SecondOrderConeT(R.shape[0] + 1))
        A0 = np.zeros((m, ny + 1))
        dA = np.zeros((m, ny + 1))
        A0[:, :ny] = np.vstack([blk[0] for blk in blocks])
        dA[:, :ny] = np.vstack([blk[1] for blk in blocks])
        rows = np.concatenate(dk_rows)
        A0[rows, ny] = 1.0  # a placeholder: the pattern holds every dk entry
        mask = (A0 != 0) | (dA != 0)
        mt = mask.T
        indices = np.nonzero(mt)[1]
        indptr = np.concatenate([[0], np.cumsum(mt.sum(axis=1))])
        slot = np.full(mask.shape, -1)
        slot.T[mt] = np.arange(int(mt.sum()))
        A0[rows, ny] = 0.0
        return _Layout(
            data0=A0.T[mt],
            ddata=dA.T[mt],
            b0=np.concatenate([blk[2] for blk in blocks]),
            db=np.concatenate([blk[3] for blk in blocks]),
            dk_slots=slot[rows, ny],
            dk_owner=np.concatenate(dk_owner),
            shape=(m, ny + 1),
            indices=indices,
            indptr=indptr,
            mask=mask,
            cones=out,
        )

    def at(self, rho: float, dk: Array) -> tuple[Array, Array]:
        """``(values of A, b)`` of the step at ``rho`` with scales ``dk``."""
        data = self.data0 + rho * self.ddata
        data[self.dk_slots] = dk[self.dk_owner]
        return data, self.b0 + rho * self.db

    def matrix(self, data: Array) -> Any:
        """``A`` with values ``data`` as a scipy CSC matrix (explicit zeros kept: the pattern
        is the same for every step)."""
        import scipy.sparse as sp

        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape)

    def dense(self, data: Array) -> Array:
        """``A`` with values ``data`` as a dense array."""
        A = np.zeros(self.shape)
        A.T[self.mask.T] = data
        return A


def _csc(M: Array) -> Any:
    """``M`` as a scipy CSC matrix, built from its nonzeros column by column."""
    import scipy.sparse as sp

    nz = M.T != 0
    rows = np.nonzero(nz)[1]
    indptr = np.concatenate([[0], np.cumsum(nz.sum(axis=1))])
    return sp.csc_matrix((M.T[nz], rows, indptr), shape=M.shape)


__all__ = ["MarginProgram", "maximize_margin"]
