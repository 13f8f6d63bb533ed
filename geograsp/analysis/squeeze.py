r"""The squeeze chosen for the grasp: how hard, and in which direction, to squeeze.

Every reachable internal force ``e ∈ R_ti`` can be added to the preload without unbalancing the
object (``G e = 0``), and changes each contact's friction margin. Two answers:

* **the optimal squeeze** ``e*``: within ``R_ti = im W``, a magnitude bound
  :math:`\|{\rm diag}(w)\, e\| \le s` [N] (moment rows over the stated length ``ℓ`` of the
  grasp forces, :meth:`~geograsp.model.grasp.GraspModel.row_weights`) and a deflection bound,
  the internal force that maximizes the smallest relative friction margin of :math:`t_o + e`
  (:func:`geograsp.model.margin_program.maximize_margin`: a second-order cone program over the
  coordinates ``y`` of ``e = W y``, solved by Dinkelbach's iteration). The deflection bound,
  :math:`y^T C^{-1} y \le s^2\, y_d^T C^{-1} y_d` with ``C`` the joints' reach
  (:func:`geograsp.analysis.controller.squeeze_reach`) and ``y_d`` the default direction,
  allows no more joint deflection than the default squeeze of the same size: without it the
  optimum leans on internal forces the joints reach only through a weak lever (on the Allegro
  grasp 0.3 rad a newton), far outside where the linear model holds, and the nonlinear plant
  leaves the grasp;
* **the largest squeeze along a direction** ``d`` (the default reference of ``simulate``,
  :func:`geograsp.analysis.controller.reference_direction`): the largest ``σ ≥ 0`` [N] with
  :math:`t_o + \sigma d` inside every cone. Each contact's margin
  :math:`\mu f_n(\sigma) - \|v(\sigma)\|` is concave in ``σ`` (``f_n`` and the tangential and
  torsional parts ``v`` are affine), so its feasible set is an interval ``[0, σ_i]`` whose end
  is a root of :math:`\mu^2 f_n^2 = \|v\|^2` (or of ``f_n = 0``); ``σ = min_i σ_i``, in closed
  form, infinite when the direction only ever presses the contacts harder into their cones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geograsp._arrays import norm2
from geograsp._text import finite_or_none, percent
from geograsp.analysis.analyze import GraspAnalysis
from geograsp.analysis.controller import reference_direction, squeeze_reach
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.result import checked_analysis
from geograsp.errors import expect, positive_number
from geograsp.model.cones import Cones
from geograsp.model.grasp import GraspModel
from geograsp.model.margin_program import maximize_margin

Array = np.ndarray


@dataclass(frozen=True)
class Squeeze:
    """The squeeze of a grasp (module docstring).

    Attributes:
        reference: ``e*`` [N, N·m] (t,): the internal force of the optimal squeeze, in R_ti
            (zero when none within the bounds improves on the preload's margin by more than
            1e-6 of it).
        margin_relative: the smallest relative friction margin of ``t_o + e*`` (NaN without
            friction-limited contacts).
        preload_margin_relative: the same of ``t_o`` alone, for comparison.
        magnitude: the bound ``s`` on ``‖diag(w) e*‖`` [N] (moments over ``ℓ``).
        direction: the internal force ``d`` (t,) of the default squeeze reference, of unit
            ``‖diag(w) d‖``.
        max_along_reference: the largest squeeze ``σ`` [N] along ``d`` that keeps every contact
            inside its cone (``inf``: no limit; 0 when the preload is on the boundary already).
        limiting_contact: the contact that sets ``σ`` (None when unlimited).
        status: ``solved``; ``infeasible`` (no squeeze within the bounds puts every contact
            inside its cone: ``e*`` is the least-violating one, possibly zero); ``unbounded``
            (no friction-limited contact: ``e* = s d``); ``none`` (no reachable internal
            force); ``unbalanced`` (no contact forces balance the object's wrench: ``e* = 0``,
            ``d = 0``, margins and ``σ`` NaN).
    """

    reference: Array
    margin_relative: float
    preload_margin_relative: float
    magnitude: float
    direction: Array
    max_along_reference: float
    limiting_contact: int | None
    status: str

    def to_json(self) -> dict[str, object]:
        """The ``squeeze`` document of ``analyze --json`` (``max_along_reference``: null when
        unlimited; margins null without friction-limited contacts)."""
        return {
            "reference": self.reference.tolist(),
            "margin_relative": finite_or_none(self.margin_relative),
            "max_along_reference": finite_or_none(self.max_along_reference),
            "preload_margin_relative": finite_or_none(self.preload_margin_relative),
            "bound": self.magnitude,
            "direction": self.direction.tolist(),
            "limiting_contact": self.limiting_contact,
            "status": self.status,
        }

    def summary(self, links: list[str] | None = None) -> str:
        """One line for the text report."""
        if self.status == "none":
            return "squeeze: no internal force is reachable"
        if self.status == "unbalanced":
            return "squeeze: none holds the object (no contact forces balance its wrench)"
        limiting = (
            links[self.limiting_contact]
            if links is not None and self.limiting_contact is not None
            else None
        )
        if not math.isfinite(self.max_along_reference):
            lim = "no limit along the default direction"
        elif self.max_along_reference == 0 and not self.preload_margin_relative < 0:
            # "up to 0 N" read oddly: the preload is on a cone's boundary and d leaves it
            whose = f"{limiting}'s" if limiting is not None else "a"
            lim = f"the default direction leaves {whose} friction cone at once"
        elif self.max_along_reference > 0 or not self.preload_margin_relative < 0:
            at = f" ({limiting} limits it)" if limiting is not None else ""
            lim = (
                f"the default direction keeps every contact in its cone up to "
                f"{self.max_along_reference:.4g} N{at}"
            )
        else:  # "up to 0 N" read oddly where the preload is outside a cone already
            whose = f"{limiting}'s" if limiting is not None else "a"
            lim = f"the preload is already outside {whose} friction cone"
        if not math.isfinite(self.margin_relative):
            return f"squeeze: no friction-limited contacts; {lim}"
        pre, best = self.preload_margin_relative, self.margin_relative
        # no squeeze improves on the preload (optimal_squeeze), or only at the solver's
        # accuracy (it read "raises … by 1e-12 percentage points, from -100.0%")
        if not np.any(self.reference) or not best > pre + 1e-6 * max(abs(pre), 1e-3):
            return (
                f"squeeze: none within {self.magnitude:.4g} N improves on the preload's smallest "
                f"friction margin, {percent(pre)}; {lim}"
            )
        digits = 1  # enough decimals to show the gain (91.10% to 91.15%, not 91.1% to 91.1%)
        while digits < 4 and percent(pre, digits) == percent(best, digits):
            digits += 1
        gain = (
            f"from {percent(pre, digits)} to {percent(best, digits)}"
            if percent(pre, digits) != percent(best, digits)
            else f"by {100.0 * (best - pre):.1g} percentage points, from {percent(pre)}"
        )
        return (
            f"squeeze: best within {self.magnitude:.4g} N raises the smallest friction margin "
            f"{gain}; {lim}"
        )

    def residual(self, G: Array) -> float:
        """``‖G e*‖ / (‖G‖₂ ‖e*‖)``: how far the optimal squeeze is from internal (≈ 0)."""
        n = float(np.linalg.norm(self.reference))
        if n == 0:
            return 0.0
        return float(np.linalg.norm(G @ self.reference) / (norm2(G) * n))


DEFAULT_BOUND = 1.0
"""Default magnitude bound ``s`` [N] of the optimal squeeze: ``simulate``'s default reference."""


def grasp_squeeze(
    gm: GraspModel,
    lin: LinearModel,
    a: GraspAnalysis,
    bound: float = DEFAULT_BOUND,
    polish: bool = True,
) -> Squeeze:
    """The squeeze of a grasp model: ``R_ti`` from its analysis, the default direction of
    ``simulate`` (:func:`reference_direction`, the steepest joint closing), ``‖diag(w) e*‖ ≤
    bound`` [N] (``w``: :meth:`GraspModel.row_weights`, moments over the stated length).
    Without ``polish`` the reference is the last Dinkelbach step's, not the smallest forces
    that keep its margin (one program less: a third of the squeeze's time on the 12-contact
    grasps; the margin and ``max_along_reference`` are the same to 1e-6, the reference vector
    differs by up to ~1 %): what a batch's columns need."""
    expect(gm, GraspModel, "gm", "a GraspModel (build_model)")
    expect(a, GraspAnalysis, "a", "the GraspAnalysis of lin (analyze(lin))")
    checked_analysis(lin, a)  # lin a LinearModel, a its analysis
    bound = positive_number(bound, "bound", "a positive squeeze magnitude [N]")
    W = a.internal.basis
    if not gm.forces.balanced:  # no forces hold the object: no squeeze can, nor has a margin
        z = np.zeros(gm.t)
        return Squeeze(z, math.nan, math.nan, bound, z, math.nan, None, "unbalanced")
    w = gm.row_weights()
    if not W.shape[1]:
        return optimal_squeeze(W, gm.t_o, gm.cones(), np.zeros(gm.t), bound, weights=w)
    C = squeeze_reach(lin, W, a.internal.P_NG)  # the direction and the deflection bound's
    d = W @ reference_direction(lin, W, gm.inward(), C, w)
    return optimal_squeeze(W, gm.t_o, gm.cones(), d, bound, C, w, polish)


def optimal_squeeze(
    W: Array,
    t_o: Array,
    cones: Cones,
    direction: Array,
    magnitude: float,
    reach: Array | None = None,
    weights: Array | None = None,
    polish: bool = True,
) -> Squeeze:
    """The squeeze of a grasp with reachable internal forces ``im W`` (``W`` t × k orthonormal),
    preload ``t_o``, friction limits ``cones``, default direction ``direction`` (unit, t rows,
    in ``im W``), magnitude bound ``magnitude`` [N] on ``‖diag(w) e‖`` (``weights`` ``w``:
    moments over a stated length; None: ``‖e‖``) and, when ``reach`` (``C``, k × k) is given,
    the deflection bound (module docstring); ``polish``: see :func:`grasp_squeeze`."""
    fr = cones.frictional
    rel0 = cones.margins(t_o)[1][cones.contact[fr]]
    pre = float(np.min(rel0)) if rel0.size else math.nan
    sigma, which = max_along(cones, t_o, direction)
    if W.shape[1] == 0:
        z = np.zeros_like(t_o)
        return Squeeze(z, pre, pre, magnitude, z, math.inf, None, "none")
    balls = [] if reach is None else [_deflection_ball(reach, W.T @ direction, magnitude)]
    if weights is not None:  # ‖diag(w) W y‖ = ‖R y‖ with diag(w) W = Q R: k rows, not t
        balls.append((np.asarray(np.linalg.qr(weights[:, None] * W, mode="r")), magnitude))
    prog = (  # y = 0 (the preload alone) reaches its own margin: the first step starts there
        maximize_margin(
            cones,
            t_o,
            W,
            y_max=magnitude if weights is None else None,
            balls=balls,
            rho0=pre if math.isfinite(pre) else 0.0,
            polish=polish,
        )
        if magnitude > 0
        else None
    )
    if prog is None or prog.status != "solved":
        # no optimum inside the cones: the least-violating squeeze when the program found one,
        # the default squeeze without friction limits, and nothing rather than a worse one
        options = [np.zeros_like(t_o), magnitude * direction]
        if prog is not None and np.all(np.isfinite(prog.y)):
            options.append(W @ prog.y)
        rels = [cones.margins(t_o + e)[1][cones.contact[fr]] for e in options]
        if not rels[0].size:
            e, rho = options[1], math.nan
        else:
            k = int(np.argmax([r.min() for r in rels]))
            e, rho = options[k], float(rels[k].min())
        status = "infeasible" if prog is not None and prog.status == "infeasible" else "unbounded"
        return Squeeze(e, rho, pre, magnitude, direction, sigma, which, status)
    if not prog.rho > pre + 1e-6 * max(abs(pre), 1e-3):
        # no gain beyond the program's tolerance: the preload alone is the optimum (the
        # adaptive gripper's program returned a 2e-7 N squeeze 1e-7 below the preload's margin,
        # which --reference auto then tracked)
        z = np.zeros_like(t_o)
        return Squeeze(z, pre, pre, magnitude, direction, sigma, which, "solved")
    e = W @ prog.y
    return Squeeze(e, prog.rho, pre, magnitude, direction, sigma, which, "solved")


def _deflection_ball(C: Array, y_d: Array, magnitude: float) -> tuple[Array, float]:
    """``(R, r)`` with ``‖R y‖ ≤ r`` the deflection bound ``yᵀ C⁻¹ y ≤ s² y_dᵀ C⁻¹ y_d``:
    ``R = Λ^{-1/2} Vᵀ`` from ``C = V Λ Vᵀ``, eigenvalues floored at 1e-12 of the largest (a
    direction the joints cannot reach at all is then all but excluded; its triangular factor,
    half the nonzeros, left the Baxter hug's squeeze 2e-4 outside the bound: Clarabel scales a
    cone's rows together, and they spread over five decades)."""
    lam, V = np.linalg.eigh(C)
    lam = np.maximum(lam, 1e-12 * max(float(lam.max()), 1e-300))
    R = V.T / np.sqrt(lam)[:, None]
    return R, magnitude * float(np.linalg.norm(R @ y_d))


def max_along(cones: Cones, t_o: Array, d: Array) -> tuple[float, int | None]:
    """The largest ``σ ≥ 0`` with ``t_o + σ d`` inside every cone, and the contact that sets it
    (``(inf, None)`` when none does; ``(0, i)`` when contact ``i`` is outside at ``σ = 0``)."""
    best, which = math.inf, None
    te, de = np.append(t_o, 0.0), np.append(d, 0.0)
    for j, i in enumerate(cones.contact):
        an, bn = te[cones.normal[j]], de[cones.normal[j]]
        rows, scale = cones.friction_rows(j)
        av, bv = te[rows] * scale, de[rows] * scale
        s = _interval_end(float(cones.mu[j]), an, bn, av, bv)
        if s < best:
            best, which = s, int(i)
    return best, which


def _interval_end(mu: float, an: float, bn: float, av: Array, bv: Array) -> float:
    r"""End of ``{σ ≥ 0 : μ (a_n + σ b_n) ≥ ‖a_v + σ b_v‖}`` (an interval starting at 0, or
    empty: 0). Frictionless (``av`` empty): ``f_n ≥ 0``. Otherwise the first positive root of
    :math:`h(σ) = ασ^2 + 2βσ + γ` with :math:`α = μ^2b_n^2 - \|b_v\|^2`,
    :math:`β = μ^2 a_n b_n - a_v·b_v`, :math:`γ = μ^2 a_n^2 - \|a_v\|^2`, cut where ``f_n`` turns
    negative."""
    if an < 0 or (av.size and mu * an < float(np.linalg.norm(av))):
        return 0.0
    end = -an / bn if bn < 0 else math.inf  # where f_n reaches 0
    if not av.size:
        return end
    m2 = mu * mu
    alpha = m2 * bn * bn - float(bv @ bv)
    beta = m2 * an * bn - float(av @ bv)
    gamma = m2 * an * an - float(av @ av)
    tiny = 1e-14 * (m2 * bn * bn + float(bv @ bv))
    if abs(alpha) <= tiny:  # linear: 2βσ + γ ≥ 0
        root = -gamma / (2 * beta) if beta < 0 else math.inf
    else:
        disc = beta * beta - alpha * gamma
        if alpha < 0:  # one positive root (αγ < 0)
            root = (beta + math.sqrt(max(disc, 0.0))) / -alpha
        elif beta < 0 and disc >= 0:  # opens upwards: the smaller root, both positive
            root = gamma / (-beta + math.sqrt(disc))  # = (−β − √disc)/α, without cancellation
        else:
            root = math.inf
    return min(end, root)


__all__ = ["DEFAULT_BOUND", "Squeeze", "grasp_squeeze", "max_along", "optimal_squeeze"]
