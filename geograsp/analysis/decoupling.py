r"""Decoupling subspaces: the paper's construction (section 7) and the general V* test.

Section 7: with :math:`L = M_o^{-1} G K G^T`,
:math:`\mathcal{Y} = \langle L^T \mid \operatorname{im}\Gamma_{uc}\rangle^\perp` (the largest
L-invariant subspace in :math:`\ker\Gamma_{uc}^T`), :math:`\mathcal{X} = (M_o^{-1}GKJ)^{-1}
\mathcal{Y}` and

.. math:: \mathcal{S} = \mathcal{X} \times \mathcal{Y} \times \mathcal{X} \times \mathcal{Y}
   \subseteq \ker E_{uc}

in the state order ``[δq, δu, q̇, u̇]``. Under H1–H2, S is an :math:`(A, B_\tau)`-controlled
invariant (Theorem 1).

General test (beyond H2): :math:`\mathcal{V}^* = \mathcal{V}^*(A, \operatorname{im}B_\tau,
\ker E_{uc})` and its reachable subspace :math:`\mathcal{R}_{\mathcal{V}^*}`. Every reachable
internal force can be commanded without moving the object iff
:math:`E_{ti}\mathcal{R}_{\mathcal{V}^*} = \operatorname{im}E_{ti}`; stably iff the fixed
internal eigenvalues of :math:`\mathcal{V}^*` (on :math:`\mathcal{V}^*/\mathcal{R}_{\mathcal{V}^*}`)
are stable with a margin.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from geograsp import subspace as ss
from geograsp._arrays import norm2
from geograsp._arrays import svd as _svd
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.structure import Hypothesis, object_metric_complement
from geograsp.errors import InputError, NumericalError
from geograsp.threads import single_threaded

Array = np.ndarray


def theorem1_subspace(lin: LinearModel, Gamma_uc: Array, rtol: float = ss.RTOL) -> Array:
    """Orthonormal basis of the section-7 subspace ``S = X × Y × X × Y``."""
    L = np.linalg.solve(lin.Mo, lin.G @ lin.K @ lin.G.T)
    d, nv = lin.d, lin.nv
    if Gamma_uc.shape[1]:
        # Y: the kinetic-energy complement of the smallest L-invariant subspace containing
        # Γ_uc (the paper's Euclidean complement of the Lᵀ-reachable one, for Mo = I): L is
        # Mo-self-adjoint, so Y is L-invariant, and it does not depend on the units
        Y = object_metric_complement(lin.Mo, ss.reachable_subspace(L, Gamma_uc, rtol))
    else:
        Y = np.eye(d)
    MGKJ = np.linalg.solve(lin.Mo, lin.G @ lin.K @ lin.J)
    X = ss.inverse_image(MGKJ, Y, rtol) if Y.shape[1] < d else np.eye(nv)
    kx, ky = X.shape[1], Y.shape[1]
    if kx == nv and ky == d:
        return np.eye(lin.n)  # no coordinated rigid motion: S is the whole state space
    sl = lin.slices()
    S = np.zeros((lin.n, 2 * (kx + ky)))
    S[sl["dq"], :kx] = X
    S[sl["du"], kx : kx + ky] = Y
    S[sl["qdot"], kx + ky : 2 * kx + ky] = X
    S[sl["udot"], 2 * kx + ky :] = Y
    return ss.orth(S, rtol) if S.shape[1] else S


THEOREM1_TOL: float = 1e-7
"""Tolerance of :func:`theorem1_invariance` (the friend's own invariance check)."""

THEOREM1_BROKEN = (
    "H2 holds, but Theorem 1's subspace is not controlled invariant once the model's "
    "geometric-stiffness terms, which H2 does not see, are in A"
)
"""What the report and the synthesis' note say where :func:`theorem1_invariance` fails."""


def theorem1_invariance(lin: LinearModel, Gamma_uc: Array, rtol: float = ss.RTOL) -> Hypothesis:
    r"""Whether Theorem 1's subspace ``S`` is :math:`(A, \operatorname{im} B_\tau)`-controlled
    invariant on the model's own ``A``: ``value`` the residual
    :math:`\|(I - P_{\hat S + \operatorname{im}\hat B})\,\hat A \hat S\|_2 / \|\hat A\|_2` in
    the design coordinates, against :data:`THEOREM1_TOL`. Theorem 1 proves it on the paper's
    model; the geometric-stiffness terms of a preload (``K_geo``), which H2 does not see, can
    break it, so the analysis tests it on such models (a squeezed box between two point fingers:
    2.7e-2), and holds it without testing on the others."""
    dc = lin.design
    S = dc.subspace(theorem1_subspace(lin, Gamma_uc, rtol))
    if S.shape[1] in (0, lin.n):
        return Hypothesis(True, 0.0, THEOREM1_TOL)
    res = ss.controlled_invariance_residual(dc.A, dc.B, S)
    return Hypothesis(res <= THEOREM1_TOL, res, THEOREM1_TOL)


FRAGILE_DECADES: float = 1.0
"""A V* verdict whose closest rank decision is within this many decades of its threshold is
reported as one rounding may change (seen: decisions at 0.6 and 4 times the threshold flipped
between one and two BLAS threads on a grasp with stiffnesses over seven decades)."""


@dataclass(frozen=True)
class VstarTest:
    """Decoupled internal-force control beyond H2, through V*(A, im B_tau, ker E_uc).

    Attributes:
        Vstar: n × k orthonormal basis of V*.
        R_Vstar: orthonormal basis of R_V*.
        fixed_internal: eigenvalues on V*/R_V* (fixed for every decoupling feedback).
        output_rank: ``dim E_ti R_V*``; ``target_rank``: ``dim im E_ti``.
        solvable: ``E_ti R_V* = im E_ti`` (every reachable internal force is reachable decoupled).
        stable: the fixed internal eigenvalues are stable with the margin, and no unstable
            eigenvalue is one the inputs cannot move (``unmovable``).
        Vstar_design: V* in the design coordinates (:attr:`LinearModel.design`).
        friend: the least-squares friend of V* it was computed with, in the design
            coordinates (its ``R`` is R_V* there, its ``U`` the inputs acting inside V*, in
            normalized input units); the synthesis reuses it when S = V*.
        ambiguity: ``None``, or why the verdict could not be decided (a rank decision near
            its threshold that changes the verdict a decade of tolerance away); then
            ``solvable`` and ``stable`` are False.
        rank_margin: how close the closest rank decision behind V* and R_V* came to its
            threshold [decades]: below :data:`FRAGILE_DECADES` the verdict rests on a
            decision that rounding at the level of the model's own (1e-14 relative, e.g.
            another BLAS thread count) has been seen to flip, even when the tolerance probes
            agree; the report says so.
    """

    Vstar: Array
    Vstar_design: Array
    R_Vstar: Array
    fixed_internal: Array
    output_rank: int
    target_rank: int
    solvable: bool
    stable: bool
    friend: ss.Friend = field(repr=False)
    ambiguity: str | None = None
    rank_margin: float = float("inf")
    unmovable: Array = field(default_factory=lambda: np.zeros(0, dtype=complex))
    """Eigenvalues of A not stable with the margin that no input moves
    (:func:`geograsp.subspace.unmovable_unstable`, design coordinates): no feedback stabilizes
    the grasp while one is left (a soft-contact gripper under gravity: +40 to +53 s⁻¹)."""
    reachable_residual: float = 0.0
    r"""How invariant the computed R_V* is: :math:`\|(I - P_R)(A + B F_0) R\|_2 / \|A\|_2` in
    the design coordinates (0 in exact arithmetic; below 3e-13 on the shipped scenes). Above
    :data:`REACH_RTOL` its rank decisions are ill-conditioned (grasps whose stiffnesses span
    many decades, where the PBH split of V*'s modes cannot replace the staircase's R_V*: a
    reached and an unreached mode coincide, or a decision lies within its eigenvalue's own
    uncertainty of the threshold), and a loop designed on it may not be stable: the synthesis'
    check of the loop it forms decides, and its message names this residual."""


REACH_RTOL: float = 1e-7
"""Invariance residual of R_V* above which the report warns that a loop designed on it may not
be stable (the analysis' self-check tolerance)."""


def output_reachable_rank(
    E_ti: Array,
    R: Array,
    rtol: float = ss.RTOL,
    scale: float | None = None,
    image: Array | None = None,
) -> tuple[int, int, float]:
    """``(dim E_ti R, dim im E_ti, gap)`` with ``gap`` the projector gap between the images.

    With ``image`` (an orthonormal basis of ``im E_ti`` decided from the operands, as
    :attr:`InternalForces.output_basis`), ``dim im E_ti`` is its width and ``dim E_ti R`` the
    rank of ``V_tᵀ R``, ``V_t`` an orthonormal basis of E_ti's row space (``imageᵀ E_ti`` has
    full row rank, so ``E_ti R = Q S V_tᵀ R`` has the rank of ``V_tᵀ R``, whose singular values
    are cosines: no force units and no ``‖E_ti‖`` enter the decision). Without it, both ranks
    against ``rtol·scale`` (default ``‖E_ti‖₂``, right only when E_ti is not zero up to
    rounding)."""
    if image is not None:
        target = image.shape[1]
        if target == 0:
            return 0, 0, 0.0
        if R.shape[1] == R.shape[0]:
            return target, target, 0.0
        if R.shape[1] == 0:
            return 0, target, 1.0
        _, _, Vt = _svd(image.T @ E_ti, full_matrices=False)
        c = _svd(Vt @ R, compute_uv=False)
        got = ss.decide_rank(c, 1.0, rtol, "E_ti R_V* (row space of E_ti against R_V*)").rank
        return got, target, 0.0 if got == target else 1.0
    sc = float(norm2(E_ti)) if scale is None else float(scale)
    if E_ti.size == 0 or sc == 0.0:
        return 0, 0, 0.0
    Ut, st, _ = _svd(E_ti, full_matrices=False)
    target = ss.decide_rank(st, sc, rtol, "E_ti").rank
    if R.shape[1] == R.shape[0]:  # R is the whole state space: E_ti R = im E_ti
        return target, target, 0.0
    if R.shape[1] == 0:
        return 0, target, 1.0 if target else 0.0
    Ug, sg, _ = _svd(E_ti @ R, full_matrices=False)
    got = ss.decide_rank(sg, sc, rtol, "E_ti R_V*").rank
    gap = ss.subspace_distance(Ug[:, :got], Ut[:, :target]) if got or target else 0.0
    return got, target, gap


@single_threaded
def vstar_test(
    lin: LinearModel,
    E_uc: Array,
    E_ti: Array,
    rtol: float = ss.RTOL,
    stab_rtol: float = ss.STAB_RTOL,
    image: Array | None = None,
) -> VstarTest:
    """Run the general solvability test (see module docstring); ``image``: an orthonormal
    basis of ``im E_ti`` (:attr:`InternalForces.output_basis`) for a unit-free rank test.

    The iterations behind V* and R_V* decide ranks against ``rtol``. When one of those
    decisions falls within a decade of its threshold (:func:`~geograsp.subspace.rank_audit`;
    on grasps whose stiffnesses span many decades), the test is repeated at ``rtol/10`` and
    ``10·rtol`` (farther decisions cannot change there): if the verdict (solvable, stable)
    changes, the test is *ambiguous* (:attr:`VstarTest.ambiguity` says how) and reports
    neither solvable nor stable, rather than a verdict that rounding could flip."""
    # the modes no input moves do not depend on the rank tolerance: decided once
    dc = lin.design
    unmovable = ss.unmovable_unstable(dc.A, dc.B, stab_rtol, eigenvalues=dc.eigenvalues)
    with ss.rank_audit() as audit:
        vt = _vstar_once(lin, E_uc, E_ti, rtol, stab_rtol, image, unmovable)
    vt = replace(vt, rank_margin=audit.decades)
    if audit.decades < FRAGILE_DECADES and vt.friend.invariance_residual > REACH_RTOL:
        # the V* a fragile decision gave is not controlled invariant (to the analysis' check):
        # no verdict rests on it (a fuzzed Panda grasp: 5e-5 at 0.3 decades)
        return replace(
            vt,
            solvable=False,
            stable=False,
            ambiguity=(
                f"the V* test is numerically ambiguous on this grasp (the V* its rank "
                f"decisions give, {_from_threshold(audit.decades)}, is controlled invariant "
                f"only to {vt.friend.invariance_residual:.1g})"
            ),
        )
    if audit.decades >= 1.0:
        # every decision is more than a decade from its threshold: at rtol/10 and 10 rtol
        # the iterations take the same path and give the same verdict
        return vt
    runs: list[tuple[float, VstarTest | None]] = [(rtol, vt)]
    for rt in (rtol / 10, rtol * 10):
        try:
            runs.append((rt, _vstar_once(lin, E_uc, E_ti, rt, stab_rtol, image, unmovable)))
        except NumericalError:
            runs.append((rt, None))
    verdicts = {(r.solvable, r.stable) if r is not None else None for _, r in runs}
    if len(verdicts) == 1:
        return vt
    runs.sort(key=lambda x: x[0])

    def said(r: VstarTest | None) -> str:
        if r is None:
            return "an ambiguous rank"
        return (
            f"dim V* {r.Vstar.shape[1]}, dim R_V* {r.R_Vstar.shape[1]}, "
            f"{'solvable' if r.solvable else 'not solvable'}, "
            f"{'stable' if r.stable else 'unstable'}"
        )

    why = "; ".join(f"rtol {rt:.0e}: {said(r)}" for rt, r in runs)
    return replace(
        vt,
        solvable=False,
        stable=False,
        ambiguity=f"the V* test is numerically ambiguous on this grasp ({why})",
    )


def _from_threshold(decades: float) -> str:
    """How near a rank decision came to its threshold, in words ("0.0 decades" read oddly)."""
    if decades < 0.05:
        return "at their threshold"
    return f"{decades:.1f} decades from their threshold"


def _vstar_once(
    lin: LinearModel,
    E_uc: Array,
    E_ti: Array,
    rtol: float,
    stab_rtol: float,
    image: Array | None,
    unmovable: Array,
) -> VstarTest:
    # in the unit-free design coordinates (LinearModel.design), where the synthesis reuses it
    dc = lin.design
    kerE = dc.subspace(ss.kernel(E_uc, rtol)) if np.any(E_uc) else np.eye(lin.n)
    V = ss.max_controlled_invariant(dc.A, dc.B, kerE, rtol)
    try:
        fr = ss.friend(dc.A, dc.B, V, rtol=rtol, assign=False)
    except InputError as e:
        # the V* just computed fails its own invariance check: its rank decisions are too close
        # to their thresholds for this grasp (a fuzz found 3 such grasps in 10,000)
        raise NumericalError(
            f"V* test: the V* computed for this grasp is not an (A, im B)-controlled invariant "
            f"to 1e-7 ({e.value}): its rank decisions are too ill-conditioned to decide"
        ) from None
    got, target, gap = output_reachable_rank(E_ti * dc.D[None, :], fr.R, rtol, image=image)
    scale = dc.norm_A
    return VstarTest(
        Vstar=dc.subspace_out(V),
        Vstar_design=V,
        R_Vstar=dc.subspace_out(fr.R),
        fixed_internal=fr.internal_fixed,
        output_rank=got,
        target_rank=target,
        solvable=bool(got == target and gap < 1e-6),
        stable=(
            ss.is_stable(fr.internal_fixed, scale, stab_rtol) if fr.internal_fixed.size else True
        )
        and not unmovable.size,
        friend=fr,
        unmovable=unmovable,
        reachable_residual=ss.invariance_residual(fr.A_cl, fr.R, scale),
    )
