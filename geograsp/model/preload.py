r"""The preload: grasp force optimization.

The preload ``t_o`` is the set of contact forces that balances the object's external wrench,
:math:`G t_o + w = 0`, with every normal force in :math:`[f_{min}, f_{max}]` (``squeeze`` and
``max_normal_force`` of the scene) and the **largest smallest relative friction margin**
:math:`\rho^* = \max \min_i (1 - \lambda_i)` (:mod:`geograsp.model.cones`); among the forces that
reach it, the one of smallest :math:`\|t\|` with moment rows divided by a stated length ``ℓ``
(the RMS distance of the contacts from the object origin), so newtons and newton-metres are
weighed alike. The upper bound is needed: without it the margin grows towards its supremum as
the squeeze grows without end. Its default is ``4 max(squeeze, ‖f_ext‖)`` with ``f_ext`` the
force part of the external wrench.

A grasp whose wrench cannot be balanced strictly inside the cones is a verdict, not an error:
``force_closure`` is False with the reason, and the preload is then the balance of least
relative friction violation (or, when the normal bounds cannot be met, the least-squares
balance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geograsp.model.cones import Cones
from geograsp.model.geometry import Contact
from geograsp.model.margin_layout import csc
from geograsp.model.margin_program import maximize_margin

Array = np.ndarray

MARGIN_TOL = 1e-6
"""Relative margin below which a balance counts as on the cone boundary (no force closure)."""


@dataclass(frozen=True)
class GraspForces:
    """The grasp-force verdict and the preload.

    Attributes:
        force_closure: the external wrench is balanced strictly inside every friction cone
            with normal forces in the bounds.
        reason: why not (None when it is).
        preload: ``t_o`` [N, N·m] (t,). margin, margin_relative: per contact, the friction
            margin [N] and relative margin of ``t_o`` (NaN for contacts without a normal).
        margin_relative_min: the smallest relative margin over the contacts with friction and
            the frictionless ones that pull (NaN without friction-limited contacts, and
            when no forces balance the wrench at all: the least-squares preload's margins, which
            may be large, say nothing about holding the object).
        f_min, f_max: the normal-force bounds used [N]. length: ``ℓ`` [m] weighing moments.
        steps: Dinkelbach steps taken.
        balanced: the preload balances the wrench (False: it is not in im G, and the preload
            is the least-squares one).
    """

    force_closure: bool
    reason: str | None
    preload: Array
    margin: Array
    margin_relative: Array
    margin_relative_min: float
    f_min: float
    f_max: float
    length: float
    steps: int
    balanced: bool = True

    def balance_residual(self, G: Array, w: Array) -> float:
        """``‖G t_o + w‖`` [N, N·m]: zero unless the wrench cannot be balanced at all."""
        return float(np.linalg.norm(G @ self.preload + w))


def grasp_forces(
    G: Array,
    w: Array,
    contacts: tuple[Contact, ...] | list[Contact],
    squeeze: float,
    planar: bool,
    max_normal: float | None = None,
    object_position: Array | None = None,
) -> GraspForces:
    """The preload and its verdict (module docstring)."""
    T = G.shape[1]
    cones = Cones.of(contacts, planar)
    f_ext = float(np.linalg.norm(w[:2] if planar else w[:3]))
    f_max = max_normal if max_normal is not None else 4.0 * max(squeeze, f_ext)
    o = np.zeros(3) if object_position is None else object_position
    length = float(np.sqrt(np.mean([np.sum((c.point - o) ** 2) for c in contacts]))) or 1.0
    weights = np.concatenate(
        [np.where(np.any(c.directions[:, 3:] != 0, axis=1), 1.0 / length, 1.0) for c in contacts]
    )

    def verdict(
        t: Array, closure: bool, reason: str | None, steps: int, balanced: bool = True
    ) -> GraspForces:
        a, r = cones.margins(t)
        lim: list[float] = []
        if cones.contact.size and balanced:
            rel = r[cones.contact]
            # the contacts with friction, and the frictionless ones that pull (outside too:
            # they had been left out of the least)
            lim = rel[cones.frictional | (rel < 0)].tolist()
        rmin = min(lim) if lim else float("nan")
        return GraspForces(closure, reason, t, a, r, rmin, squeeze, f_max, length, steps, balanced)

    if squeeze == 0 and not np.any(w):
        if not cones.contact.size:  # bonded contacts only: nothing to hold, nothing to press
            return verdict(np.zeros(T), True, None, 0)
        # unilateral contacts that nothing presses carry no force: on the cones' boundary
        return verdict(
            np.zeros(T),
            False,
            "no squeeze and no object wrench: the contacts carry no force (a squeeze > 0 N "
            "presses them into the object)",
            0,
        )
    prog = maximize_margin(cones, np.zeros(T), np.eye(T), G, -w, squeeze, f_max, weights=weights)
    if prog.status == "solved" and prog.rho > MARGIN_TOL:
        return verdict(prog.t, True, None, prog.steps)
    if prog.status == "solved":
        return verdict(
            prog.t,
            False,
            f"the object wrench is balanced only on the friction-cone boundary (best relative "
            f"margin {prog.rho:.2g})",
            prog.steps,
        )
    if prog.status == "unbounded":  # no friction rows to limit: the smallest balance
        t = _smallest_balance(cones, G, w, squeeze, f_max, weights)
        if t is not None:
            return verdict(t, True, None, prog.steps)
        # within the normal bounds none: without the upper one (it had been dropped here, and
        # a frictionless pinch was said to hold with 4 N over a 2 N bound)
        wide = _smallest_balance(cones, G, w, squeeze, np.inf, weights)
        if wide is not None:
            reason = (
                f"balancing the object wrench needs a normal force above max_normal_force = "
                f"{f_max:.4g} N"
            )
            return verdict(wide, False, reason, prog.steps)
        t = _least_squares(G, w)
        reason = _reason(cones, G, w, squeeze, np.inf)
        return verdict(t, False, reason, prog.steps, _balances(G, w, t))
    balanced = True  # the solvers' balances hold the wrench (to their tolerance, 1e-8)
    if np.all(np.isfinite(prog.t)):  # the balance of least friction violation
        t = prog.t
    else:  # the normal bounds cannot be met with friction: without it, else least squares
        smallest = _smallest_balance(cones, G, w, squeeze, f_max, weights)
        t = smallest if smallest is not None else _least_squares(G, w)
        balanced = smallest is not None or _balances(G, w, t)
    reason = _reason(cones, G, w, squeeze, f_max)
    return verdict(t, False, reason, prog.steps, balanced)


def _least_squares(G: Array, w: Array) -> Array:
    """The least-squares balance ``argmin ‖G t + w‖`` of smallest norm."""
    return np.asarray(np.linalg.lstsq(G, -w, rcond=None)[0])


def _balances(G: Array, w: Array, t: Array) -> bool:
    """``G t + w = 0`` to 1e-9 of ``‖w‖``: the forces hold the object's wrench."""
    return float(np.linalg.norm(G @ t + w)) <= 1e-9 * max(float(np.linalg.norm(w)), 1e-300)


def _reason(cones: Cones, G: Array, w: Array, f_min: float, f_max: float) -> str:
    """Why no balance lies inside the cones: not in im G at all, the bound on the normal forces,
    or the cones themselves."""
    t = _least_squares(G, w)
    if not _balances(G, w, t):
        res = float(np.linalg.norm(G @ t + w))
        return (
            f"the contacts cannot balance the object wrench {np.round(w, 4).tolist()} at all "
            f"(it is not in im G; least-squares residual {res:.3g})"
        )
    if np.isfinite(f_max) and cones.frictional.any():
        # only whether forces inside the cones exist without the upper bound: the first step
        wide = maximize_margin(
            cones, np.zeros(G.shape[1]), np.eye(G.shape[1]), G, -w, f_min, max_steps=1, polish=False
        )
        if wide.status == "solved":
            return (
                f"balancing the object wrench inside the friction cones needs a normal force "
                f"above max_normal_force = {f_max:.4g} N"
            )
    inside = (
        "inside the friction cones"
        if cones.frictional.any()
        else "along the contact normals (the contacts are frictionless)"
    )
    return (
        f"no contact forces {inside} balance the object wrench "
        f"{np.round(w, 4).tolist()} with normal forces ≥ {f_min:.4g} N"
    )


def _smallest_balance(
    cones: Cones, G: Array, w: Array, f_min: float, f_max: float, weights: Array
) -> Array | None:
    """The balance of smallest weighted norm with the normal bounds and no friction limit
    (a QP), or None when the bounds cannot be met."""
    import clarabel

    T = G.shape[1]
    nn = len(cones.normal)
    A = [G]
    b = [-w]
    cone: list[object] = [clarabel.ZeroConeT(G.shape[0])]
    if nn:
        S = np.zeros((nn, T))
        S[np.arange(nn), cones.normal] = 1.0
        A.append(-S)
        b.append(np.full(nn, -f_min))
        k = nn
        if np.isfinite(f_max):
            A.append(S)
            b.append(np.full(nn, f_max))
            k += nn
        cone.append(clarabel.NonnegativeConeT(k))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    P = csc(np.diag(2.0 * weights**2))
    sol = clarabel.DefaultSolver(
        P, np.zeros(T), csc(np.vstack(A)), np.concatenate(b), cone, settings
    ).solve()
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        return None
    return np.asarray(sol.x, dtype=float)


__all__ = ["MARGIN_TOL", "GraspForces", "grasp_forces"]
