r"""Controller synthesis: the decoupling internal-force controller and the paper's baseline.

Decoupled controller (sections 6–8). A decoupling subspace :math:`\mathcal{S} \subseteq
\ker E_{uc}` is chosen by route:

* ``theorem1``: H1 and H2 hold, :math:`\mathcal{S}` is the section-7 subspace;
* ``vstar``: H2 fails but the V* test passes, :math:`\mathcal{S} = \mathcal{V}^*(A, B_\tau,
  \ker E_{uc})` (K untouched); also where H1 and H2 hold but the geometric stiffness of a
  large preload leaves the section-7 subspace not controlled invariant (V* contains it);
* ``repaired``: neither, and the caller allows the nearest H2-admissible stiffness; the
  section-7 construction then runs on the repaired model.

A friend ``F₀`` keeps :math:`\mathcal{S}` invariant and places the assignable eigenvalues on
:math:`\mathcal{X}/\mathcal{S}`; ``U`` selects :math:`\operatorname{im}B_\tau \cap \mathcal{S}`.
The internal-force loop integrates the error of the tracked coordinates
:math:`y = Y_W e_{ti}` (``W`` an orthonormal basis of :math:`\mathcal{R}_{ti}`, ``Y_W`` the
projection onto it orthogonal in the compliance metric :math:`K^{-1}`, ``Wᵀ`` on it):
:math:`\dot z = y_{ref} - y`, and acts only through :math:`B_\tau U`:

.. math:: \tau' = (F_0 + U G)\,x + U K_z z .

Feedback through :math:`B_\tau U` keeps :math:`\mathcal{S}` invariant, so the state stays in
:math:`\mathcal{R}_\mathcal{S} \subseteq \ker E_{uc}`: the object does not move. ``G`` and ``K_z``
place the eigenvalues of the augmented loop restricted to :math:`\mathcal{R}_\mathcal{S} \times
\mathbb{R}^r` (controllable when ``E_ti R_S = im E_ti`` and no invariant zero sits at 0).

Baseline (section 5, fig. 4): joint PD plus an integral force loop through ``Jᵀ``,
:math:`\tau' = -K_p \delta q - K_d \dot q + k_i J^T W H^{+} z`, with ``H`` the DC gain from
:math:`J^T W` to the tracked coordinates under the PD (a positive scalar in the paper's case).

Without a pole list, each block (the augmented loop on R_S, the assignable part of X/S) gets an
LQR gain weighted by the block's own scales with a stability margin
(:func:`geograsp.subspace.lqr_gain`): a Butterworth pattern through few inputs needed gains
1e2–1e5 times larger on the shipped scenes. The internal-force loop's margin is the largest of
:data:`MARGINS` whose gain stays within :data:`GAIN_BUDGET` of the plant's own; where none can be
met, a margin below them that the pair meets within the budget (:func:`geograsp.subspace.lqr`).
The loop is designed on ``A_R = Rᵀ(A + B F₀)R`` of a friend that places X/S and, by an LQR
within the gain budget, R_S (the outer loop places R_S again); an LQR there over the budget is
left out (gains of 1e11 had left no margin the outer loop could meet) unless the outer loop then
fails. The reported spectrum is that of the closed loop the gains form.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from geograsp import subspace as ss
from geograsp._arrays import norm2
from geograsp.analysis.analyze import GraspAnalysis, analyze, repaired_model
from geograsp.analysis.baseline import baseline
from geograsp.analysis.controller import (
    Controller,
    _loop_eigenvalues,
    _sorted,
    _tracked_basis,
    augmented_loop,
    check_stable_poles,
    invariance_residual,
    reference_direction,
    tracked_map,
)
from geograsp.analysis.decoupling import (
    THEOREM1_BROKEN,
    output_reachable_rank,
    theorem1_subspace,
)
from geograsp.analysis.linear import DesignCoordinates, LinearModel
from geograsp.analysis.refusals import not_stable, unstable_loop, why_not
from geograsp.analysis.result import checked_analysis
from geograsp.errors import GeograspError, InputError, SolverError, described
from geograsp.threads import single_threaded

Array = np.ndarray


def _same_subspace(S: Array, V: Array, tol: float = 1e-9) -> bool:
    """``S = V`` for orthonormal bases of equal dimension (``‖S − V Vᵀ S‖_F ≤ tol``)."""
    return S.shape == V.shape and bool(np.linalg.norm(S - V @ (V.T @ S)) <= tol)


def _repair_decouples(lin: LinearModel, a: GraspAnalysis, sizes: list[int] | None) -> bool:
    """The analysis proposes a stiffness repair and the synthesis on the repaired model
    succeeds: only then does ``--repair`` help (a hint that it might, where H1 failed too,
    sent a user to a second refusal)."""
    if a.repair is None or a.repair.K is None:
        return False
    try:
        synthesize(lin, a, allow_repair=True, sizes=sizes)
    except GeograspError:
        return False
    return True


def _split_poles(
    poles: Array | None, n_inner: int, n_outer: int
) -> tuple[Array | None, Array | None]:
    if poles is None:
        return None, None
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size != n_inner + n_outer:
        raise InputError(
            "poles",
            described(f"{p.size} eigenvalues"),
            f"{n_inner + n_outer}: {n_inner} for the internal-force loop on R_S "
            f"(with its integrators) then {n_outer} for X/S",
        )
    check_stable_poles(p, "poles")
    return p[:n_inner], p[n_inner:]


MARGINS = (0.05, 0.02, 0.01, 0.005, 0.002)
"""Default stability margins of the internal-force loop, tried in turn (fractions of its RMS
frequency): the first whose gain stays within :data:`GAIN_BUDGET` is used, else the largest
smaller margin that does (:func:`~geograsp.subspace.lqr`'s search below its list, down to the
stability threshold), else the margin of smallest gain."""


GAIN_BUDGET = 1e3
"""Largest default gain of the internal-force loop relative to the plant's own,
``‖U G Rᵀ‖ ‖B_τ‖ / ‖A‖`` (the whole ``‖F‖ ‖B_τ‖ / ‖A‖`` is 1–25 on the shipped scenes and batch
families)."""


def _within_budget(gain: Array, B: Array, norm_A: float) -> bool:
    """``‖gain‖ ‖B‖ ≤ GAIN_BUDGET ‖A‖`` (2-norms), decided by the Frobenius norms (an upper
    bound, a microsecond) when they already satisfy it, else by the 2-norms (two SVDs)."""
    bound = GAIN_BUDGET * norm_A
    if np.linalg.norm(gain) * np.linalg.norm(B) <= bound:
        return True
    return float(np.linalg.norm(gain, 2) * np.linalg.norm(B, 2)) <= bound


@dataclass(frozen=True)
class _Outer:
    """The internal-force loop's design on ``R_S × R^r``: its gain ``G`` (inputs ``B U``, then
    the integrators), the eigenvalues requested (None: the LQR default), the time scale of the
    integrator states, and the augmented closed loop whose spectrum :attr:`placed` is (computed
    on first use: where R_S is the whole space the formed loop's is the one needed)."""

    G: Array
    p_in: Array | None
    t_scale: float
    closed: ss.Closed = field(repr=False)
    shift: float = 0.0
    """``closed`` is the augmented loop shifted by this (the LQR's margin)."""

    @cached_property
    def placed(self) -> Array:
        """Eigenvalues of the augmented closed loop (sorted)."""
        return _sorted(self.closed.eigenvalues() - self.shift)


def _outer_loop(
    fr: ss.Friend,
    R: Array,
    U: Array,
    T: Array,
    dc: DesignCoordinates,
    p_in: Array | None,
    margin: float | None,
) -> _Outer:
    """The outer loop on ``R_S × R^r`` through ``B U`` (design coordinates), on the loop
    ``A_R = Rᵀ(A + B F₀)R`` the friend ``fr`` leaves: the tracked output normalized and measured
    in the loop's own time scale ω (``z_design = ω/‖T‖ z``), so that the units of the internal
    forces and of time drop out of the integrator's weights; the LQR default of
    :func:`synthesize` or the eigenvalues ``p_in`` placed.

    Raises:
        SolverError: no LQR design (the error names what blocks it).
    """
    A, B = dc.A, dc.B
    r = T.shape[0]
    A_R = R.T @ fr.A_cl @ R  # A + B F0, as the friend formed it
    B_R = R.T @ B @ U
    # the augmented matrix's nonzero eigenvalues are those of A_R, which is Â itself where S is
    # the whole space and the friend zero (the power grasps): their eigenvalues are known
    same = A_R.shape == A.shape and np.array_equal(A_R, A)
    omega = ss.time_scale(A_R, dc.eigenvalues if same else None)
    t_scale = (float(np.linalg.norm(T, 2)) or 1.0) / omega
    C_R = (T / t_scale) @ R
    nR = R.shape[1]
    A_aug = np.block([[A_R, np.zeros((nR, r))], [-C_R, np.zeros((r, r))]])
    B_aug = np.vstack([B_R, np.zeros((r, U.shape[1]))])
    if p_in is None:
        margins = (margin,) if margin is not None else MARGINS
        reg = ss.lqr(
            A_aug,
            B_aug,
            margin=[m * omega for m in margins],
            omega=omega,
            # the outer loop's own gain: F0 (the friend's) does not depend on the margin
            accept=lambda G: _within_budget(U @ G[:, :nR] @ R.T, B, dc.norm_A),
            balance=False,  # unit-free coordinates: Q = I, the same for any basis of R_S
            budget=margin is None,  # a margin the user gives is met as given, whatever the gain
        )
        return _Outer(reg.G, None, t_scale, reg.closed, reg.margin)
    G = ss.place(A_aug, B_aug, p_in)
    return _Outer(G, p_in, t_scale, ss.Closed(A_aug + B_aug @ G))


@single_threaded
def synthesize(
    lin: LinearModel,
    analysis: GraspAnalysis | None = None,
    poles: Array | None = None,
    allow_repair: bool = False,
    margin: float | None = None,
    sizes: list[int] | None = None,
) -> Controller:
    """The decoupling internal-force controller (route chosen as in the module docstring).

    Args:
        lin: linear model of eq. (1).
        analysis: its analysis (computed when None).
        poles: eigenvalues: ``dim R_S + r`` for the augmented internal-force loop, then the
            assignable ones of X/S (see the error message for the counts); default: the
            model's own time scale.
        allow_repair: use the repaired stiffness when neither H2 nor V* allows decoupling.
        margin: default design: LQR (:func:`geograsp.subspace.lqr_gain`) on each block with
            every eigenvalue left of ``−margin ω`` (``ω`` the block's RMS frequency). None
            (default): the largest of :data:`MARGINS` (or below them) whose loop gain stays within
            :data:`GAIN_BUDGET`, ``‖U G Rᵀ‖ ‖B_τ‖ / ‖A‖ ≤ 1e3`` (a margin tied to the fastest
            modes can demand gains 1e5 times the plant's own where the spectrum spans decades,
            e.g. stiffer contacts; such a design loses the nonlinear plant at a 0.01 N squeeze).
        sizes: rows per contact (for the repair); default the model's own (``lin.blocks``).

    Raises:
        SolverError: decoupled control impossible (and no repair allowed or possible).
        InputError: a pole list of the wrong length.
    """
    a = checked_analysis(lin, analysis) or analyze(lin, sizes, repair=allow_repair)
    route: str
    vstar = False  # S is the V* test's own subspace (its design basis is taken as it is)
    note: str | None = None
    if a.by_H2:
        route = "theorem1"
        S = theorem1_subspace(lin, a.rigid.Gamma_uc)
    elif a.by_Vstar:
        route, S, vstar = "vstar", a.vstar.Vstar, True
        if a.hypotheses_hold:  # Theorem 1's subspace broken by the geometric terms
            note = f"{THEOREM1_BROKEN}: V* decouples it"
    elif allow_repair and a.repair is not None and a.repair.K is not None:
        lin = repaired_model(lin, a.repair.K, sizes or lin.blocks)
        a = analyze(lin, sizes, repair=False)
        route = "repaired"
        if a.by_H2:
            S = theorem1_subspace(lin, a.rigid.Gamma_uc)
        elif a.by_Vstar:  # the repair restores H2, but B ≠ βK: V* of the repaired model
            S, vstar = a.vstar.Vstar, True
        else:
            raise SolverError(
                "decoupled internal-force control is not possible: the stiffness repair "
                f"restores H2 but {why_not(a, lin.design.norm_A)}"
            )
    else:
        hint = (
            "; synthesize(allow_repair=True) (the command line's --repair) applies the nearest "
            "admissible stiffness, with which it is"
            if not allow_repair and _repair_decouples(lin, a, sizes)
            else ""
        )
        why = why_not(a, lin.design.norm_A)
        raise SolverError(f"decoupled internal-force control is not possible: {why}{hint}")
    E_ti = a.internal.E_ti
    assert E_ti is not None
    W = _tracked_basis(a)
    r = W.shape[1]
    # the design runs in unit-free coordinates (see _design_coordinates); rank and
    # reachability are coordinate-free, so the analysis' V* test answers for S = V*
    dc = lin.design
    A, B = dc.A, dc.B
    # V* itself is taken in the basis its friend was computed on: mapped out to the model's
    # coordinates and back, a micrometre model's V* moved by 5e-9, the friend was computed
    # again on the moved subspace and its gain changed by 2 % (another closed loop)
    Sh = a.vstar.Vstar_design if vstar else dc.subspace(S)
    reuse = vstar or _same_subspace(Sh, a.vstar.Vstar_design)
    if reuse:
        Sh = a.vstar.Vstar_design  # the basis the V* friend was computed on
    try:
        probe = a.vstar.friend if reuse else ss.friend(A, B, Sh, assign=False)
    except InputError:
        # Theorem 1's subspace (V*'s friend is reused): the analysis tests it on models with
        # geometric terms, but a basis at its tolerance can still fail the friend's check
        if not a.by_Vstar:
            raise SolverError(
                "decoupled internal-force control is not possible: Theorem 1's subspace is not "
                f"controlled invariant on this model to the tolerance, and {why_not(a)}"
            ) from None
        note = "H2 holds, but Theorem 1's subspace is not controlled invariant: V* decouples it"
        route, S, Sh, reuse = "vstar", a.vstar.Vstar, a.vstar.Vstar_design, True
        probe = a.vstar.friend
    # the outer-loop design weights coordinates of R_S: take the basis the subspace defines
    R = ss.canonical_basis(probe.R)
    if reuse:
        got, target = a.vstar.output_rank, a.vstar.target_rank
    else:
        got, target, _ = output_reachable_rank(
            E_ti, dc.subspace_out(R), image=a.internal.output_basis
        )
    rank_ok = bool(got == target)
    U = probe.U
    if U.shape[1] < r:
        raise SolverError(
            f"the decoupling subspace leaves {U.shape[1]} inputs for {r} "
            "internal-force coordinates: zero steady-state error is impossible"
        )
    n_ext = probe.external_assigned.size
    p_in, p_ext = _split_poles(poles, R.shape[1] + r, n_ext)
    # the tracked coordinates y = Y_W e_ti re-expressed in a basis of im W orthonormal in the
    # compliance metric K⁻¹ (y_c = M y): W is orthonormal in t, whose force and moment rows
    # have different units; K⁻¹ makes the integrator's weights unit-free
    KiW = np.linalg.solve(lin.K, W)
    ew, ev_ = np.linalg.eigh(W.T @ KiW)
    M = (ev_ / np.sqrt(ew)[None, :]).T @ (KiW.T @ W)  # (WᵀK⁻¹W)^(-1/2) WᵀK⁻¹W
    Y_ti = tracked_map(lin.K, W) @ E_ti  # y = Y_W e_ti (a K⁻¹-orthogonal projection)
    T = M @ Y_ti * dc.D[None, :]

    # friend: X/S's eigenvalues, and R_S's by an LQR within the gain budget (the outer loop
    # places them again); where the loop left cannot be met, the friend's blocks by the LQR's
    # older rule (the last listed margin whatever its gain, R_S's then dropped when over the
    # budget), then R_S pre-placed whatever its gain too: the two designs of the code before
    def placing(budget: float | None, within: bool = True) -> ss.Friend:
        return ss.friend(A, B, Sh, external=p_ext, method="lqr", lqr_balance=False,
                         internal_budget=budget, lqr_budget=within)  # fmt: skip

    fr = placing(ss.LQR_GAIN_BUDGET) if n_ext else probe
    fallbacks = iter(((ss.LQR_GAIN_BUDGET, False), (None, False)) if n_ext else ())
    while True:
        try:
            outer = _outer_loop(fr, R, U, T, dc, p_in, margin)
            break
        except SolverError:
            alt = (placing(*f) for f in fallbacks)  # a friend that differs: another loop
            fr_ = next((f for f in alt if not np.array_equal(f.F, fr.F)), None)
            if fr_ is None:
                raise
            fr = fr_
    F0, nR, t_scale, Gaug = fr.F, R.shape[1], outer.t_scale, outer.G
    norm_A = dc.norm_A
    F_h = F0 + U @ (Gaug[:, :nR] @ R.T)
    # back to the model's coordinates: x = D x̂, τ = τ̂ / c (c the input column norms), and the
    # integrator of Y_W e_ti instead of its normalized copy
    F = dc.gain_out(F_h)
    K_z = dc.input_out(U @ Gaug[:, nR:]) @ M / t_scale
    resid = invariance_residual(lin, F, S)
    miss = ss.spectrum_error(outer.placed, outer.p_in) if outer.p_in is not None else 0.0
    err = max(miss, fr.spectrum_error)
    fixed = np.concatenate([fr.internal_fixed, fr.external_fixed])
    # the closed loop actually formed decides, and its spectrum is the one reported: the
    # structure's below (R_S × R^r invariant under the augmented loop, since feedback acts
    # through B U and im B U ⊆ R_S: the placed spectrum plus that of A + B F on X / R_S) assumes
    # R_S exactly invariant, and was more than 10 % of max |λ| off the formed loop's on 20 of
    # 358 fuzzed designs (on the shipped scenes they agree to 1e-12); a mode the inputs reach
    # only at round-off (a PBH distance of 1e-17) can be counted reachable, "placed", and left
    # unstable (+162 s⁻¹ on a soft-contact gripper reported as −6.3)
    true_ev = _loop_eigenvalues(lin, F, K_z, Y_ti)
    if nR < lin.n:
        Zq = ss.complement(R)
        comp = np.linalg.eigvals(Zq.T @ (A + B @ F_h) @ Zq)
        ev = _sorted(np.concatenate([outer.placed, comp]))
    else:  # the augmented loop is the whole loop, in other coordinates: one spectrum
        ev = true_ev
    if not (ss.is_stable(ev, norm_A) and ss.is_stable(true_ev, norm_A)):
        reach = ss.invariance_residual(fr.A_cl, R, norm_A)
        gain = norm2(U @ Gaug[:, :nR]) * norm2(B) / norm_A
        bad = unstable_loop(ev, true_ev, norm_A)
        raise SolverError(not_stable(bad, norm_A, a.vstar.unmovable, reach, gain))
    return Controller(
        "decoupled",
        route,
        lin,
        F,
        K_z,
        Y_ti,
        W,
        ss.orth(dc.input_out(U)),
        S,
        dc.subspace_out(R),
        true_ev,  # the formed loop's: the structure's differs where R_S is invariant only roughly
        _sorted(fixed),
        resid,
        rank_ok,
        err,
        note,
    )


__all__ = [  # synthesize, and the names importable from here before the split
    "GAIN_BUDGET",
    "MARGINS",
    "Controller",
    "augmented_loop",
    "baseline",
    "invariance_residual",
    "reference_direction",
    "synthesize",
]
