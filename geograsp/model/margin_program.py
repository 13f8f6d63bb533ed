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
from geograsp.model.margin_layout import Layout, csc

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
    within 1e-7 of the best (accepted when its margin is within 1e-6 of the best: the solver's
    accuracy).

    The steps share one Clarabel solver: they differ only in the values of ``A`` and ``b``
    (:class:`~geograsp.model.margin_layout.Layout`), so each later step updates them in
    place instead of setting the solver up again (equilibration, symbolic factorization).
    """
    import clarabel

    T, ny = E.shape
    if A_eq is not None and b_eq is None:  # A_eq y = 0
        b_eq = np.zeros(A_eq.shape[0])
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

    def admissible(y: Array, fn: Array) -> bool:
        """The point ``y`` (``fn``: the normal forces of ``t = c + E y``) meets the equalities,
        the balls (to 1e-6 of their radius and 1e-8) and the normal bounds (to 1e-6 of the
        unit): a solve that stopped 'almost solved' or a polish can miss them."""
        if A_eq is not None and b_eq is not None and A_eq.shape[0]:
            miss = float(np.linalg.norm(A_eq @ y - b_eq))
            if miss > 1e-6 * max(1.0, float(np.linalg.norm(b_eq))):
                return False
        # (1e-8 absolute: the solver's own feasibility on these unit-scaled data, so that a
        # ball of radius 0 admits its centre as solved)
        if any(np.linalg.norm(R @ y) > r * (1 + 1e-6) + 1e-8 for R, r in ball):
            return False
        return bool(np.all(fn >= f_min - 1e-6) and np.all(fn <= f_max * (1 + 1e-9) + 1e-6))

    homogeneous = b_eq is None or not np.any(b_eq)

    def into_balls(y: Array) -> Array:
        """``y`` scaled towards 0 (inside every ball) when a solve left it just outside one
        (Clarabel's 1e-8 on scaled data came to 1.3e-6 of a deflection ball's radius); only
        where the scaling keeps the equalities (``b_eq = 0``): the normal bounds hold on the
        segment when they hold at both ends, which :func:`admissible` checks."""
        if not ball or not homogeneous:
            return y
        out = max(float(np.linalg.norm(R @ y)) / r if r > 0 else 0.0 for R, r in ball)
        return y / out if 1.0 < out <= 1.0 + 1e-4 else y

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
    lay = Layout.of(cones, fr, Ee, ce, ny, A_eq, b_eq, f_min, f_max, ball)
    solver: Any = None
    infeasible, upper = False, np.inf
    while steps < max_steps:
        data, b = lay.at(level, dk)
        if solver is None:
            solver = clarabel.DefaultSolver(
                csc(np.triu(P)), q, lay.matrix(data), b, lay.cones, settings
            )
        else:
            solver.update(A=data, b=b)
        sol = solver.solve()
        steps += 1
        if str(sol.status) not in ("Solved", "AlmostSolved"):
            if steps == 1 and best_y is None:
                return result(np.full(ny, np.nan), np.nan, steps, "infeasible")
            break  # keep the best solved step (or y = 0 and its rho0)
        y = into_balls(np.asarray(sol.x[:ny], dtype=float))
        s = float(sol.x[ny])
        t = c + E @ y
        fn, ft = cones.parts(t)  # once a step: the margin, the bounds and the next scales
        new = float(np.min(cones.margins_of(fn, ft)[1][fr]))
        prev, prev_upper = best, upper
        if new > best and admissible(y, fn):
            best_y, best, best_dk = y, new, np.maximum(cones.mu * fn, dk_floor)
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
            if np.isfinite(best) and upper - best <= 1e-4 * max(abs(best), 1e-3):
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
            dk = np.maximum(cones.mu * fn, dk_floor)
    if best_y is None:  # no step (max_steps 0) or none admissible
        return result(np.full(ny, np.nan), np.nan, steps, "infeasible")
    if infeasible:
        return result(best_y, best, steps, "infeasible")
    if not polish:
        return result(best_y, best, steps, "solved")
    # polish: the smallest weighted forces that keep the margin found (to 1e-7 of it). It is
    # the step program with s fixed at 0 (s free in a sliver [0, ~1e-7] was a degenerate
    # direction for the interior-point method: 20-28 iterations, and on the Baxter hug's
    # squeeze a divergence to the 200-iteration limit); one that has not converged in 50
    # iterations will not, and the best step's forces are kept
    target = best - 1e-7 * max(abs(best), 1e-3)
    data, b = lay.at(target, best_dk)
    A = lay.dense(data)[:, :ny]
    settings.max_iter = 50
    sol = clarabel.DefaultSolver(
        csc(np.triu(2.0 * EwE)), 2.0 * Ewc, csc(A), b, lay.cones, settings
    ).solve()
    steps += 1
    if str(sol.status) in ("Solved", "AlmostSolved"):
        y = into_balls(np.asarray(sol.x[:ny], dtype=float))
        t = c + E @ y
        fn, ft = cones.parts(t)
        rho = float(np.min(cones.margins_of(fn, ft)[1][fr]))
        # accepted within 1e-6 of the best margin (the solver's own accuracy: at 1e-9 below
        # the target a quarter of the polishes were dropped, and which ones varied with
        # rounding), else it missed a constraint: keep the best step
        if rho >= best - 1e-6 * max(abs(best), 1e-3) and admissible(y, fn):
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


__all__ = ["MarginProgram", "maximize_margin"]
