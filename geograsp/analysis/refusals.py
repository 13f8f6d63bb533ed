"""Why a synthesis refuses: the messages of :func:`geograsp.analysis.synthesis.synthesize`
when neither route decouples or the loop it forms is not stable, each naming the cause it
can tell (failed hypotheses, unmovable modes, an object its contacts do not hold, an
ill-conditioned R_S)."""

from __future__ import annotations

import numpy as np

from geograsp import subspace as ss
from geograsp.analysis.analyze import GraspAnalysis
from geograsp.analysis.decoupling import REACH_RTOL

Array = np.ndarray


def not_stable(
    ev: Array, norm_A: float, stuck: Array, reach: float = 0.0, gain: float = 0.0
) -> str:
    """Why the formed closed loop is unstable: its unstable eigenvalues, and the open-loop
    modes the inputs cannot move (``stuck``: the V* test's
    :attr:`~geograsp.analysis.decoupling.VstarTest.unmovable`, PBH distance
    ``σ_min([λI − A, B]) ≤ 1e-8 ‖[A B]‖``); ``norm_A``: the design coordinates' ``‖Â‖`` the
    stability margin is measured against (the model's own ‖A‖ can be 1e7 times it on a grasp
    in micrometres); ``reach``: the invariance residual of the R_S the loop was designed on
    (named above :data:`~geograsp.analysis.decoupling.REACH_RTOL`, with ``gain``, the outer
    loop's ``‖U G Rᵀ‖ ‖B‖ / ‖A‖``, which multiplies it)."""
    why = (
        f"; the open-loop eigenvalue(s) {ss.format_eigs(stuck)} cannot be moved by the inputs "
        "(PBH distance ≤ 1e-8 of ‖[A B]‖): no stabilizing design"
        if stuck.size
        else ""
    )
    if reach > REACH_RTOL:
        why += (
            f"; the subspace R_S it was designed on is invariant only to {reach:.1g} on this "
            f"grasp (ill-conditioned rank decisions), and the internal-force loop's gain, "
            f"{gain:.2g} times the plant's, multiplies that error"
        )
    return (
        f"synthesis: the closed loop is not stable (spectral abscissa {float(ev.real.max()):.4g} "
        f"s⁻¹; eigenvalues {ss.format_eigs(ss.unstable(ev, norm_A))} not left of "
        f"-{ss.STAB_RTOL:g} ‖Â‖){why}"
    )


def unstable_loop(ev: Array, true_ev: Array, norm_A: float) -> Array:
    """The spectrum that failed: the loop the gains form when it has an unstable eigenvalue,
    else the one its structure predicts (a fuzzed grasp's error had listed no eigenvalue at
    all beside a negative spectral abscissa)."""
    return true_ev if ss.unstable(true_ev, norm_A).size or not ev.size else ev


def why_not(a: GraspAnalysis, norm_A: float = 0.0) -> str:
    """Why neither route decouples: the failed hypotheses of Theorem 1 and the V* verdict;
    ``norm_A``: ``‖Â‖`` of the design coordinates, against which unmovable eigenvalues are
    told to be zero (the free motions of an object too few contacts hold)."""
    failed = [
        n
        for n, h in (
            ("H1", a.H1),
            ("H2", a.H2),
            ("proportional damping", a.damping),
            ("full actuation", a.actuated),
            ("Theorem 1's subspace with the geometric-stiffness terms", a.theorem1),
        )
        if not h.holds
    ]
    if a.vstar.ambiguity is not None:
        vstar = a.vstar.ambiguity
    elif not a.vstar.solvable:
        vstar = "E_ti R_V* ≠ im E_ti (V* test)"
    elif a.vstar.unmovable.size and not a.H1.holds and _all_zero(a.vstar.unmovable, norm_A):
        # an object the contacts do not hold: its free motions (ker Gᵀ) are double
        # integrators, eigenvalues 0 up to rounding (a list of ±1e-7 said nothing)
        vstar = (
            f"the object moves freely in {a.classification.dim_ker_GT} direction(s) no contact "
            "resists (ker Gᵀ): eigenvalues 0 that no input moves, so no feedback stabilizes "
            "the grasp"
        )
    elif a.vstar.unmovable.size:
        vstar = (
            f"the eigenvalue(s) {ss.format_eigs(a.vstar.unmovable)} cannot be moved by the "
            "inputs (PBH test): no feedback stabilizes the grasp"
        )
    else:
        vstar = "the fixed internal eigenvalues of V* are unstable (V* test)"
    verb = "fails" if len(failed) == 1 else "fail"
    return f"{' and '.join(failed)} {verb} (Theorem 1) and {vstar}"


def _all_zero(ev: Array, norm_A: float) -> bool:
    """Every eigenvalue is 0 up to rounding: ``|λ| ≤ 1e-6 ‖Â‖`` (``norm_A`` 0: never)."""
    return bool(norm_A > 0 and np.all(np.abs(ev) <= 1e-6 * norm_A))


__all__ = ["not_stable", "unstable_loop", "why_not"]
