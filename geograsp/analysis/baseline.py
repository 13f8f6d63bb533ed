"""The paper's baseline controller (its fig. 4): joint PD plus an integral force loop through J^T,
gains from the grasp's own scales."""

from __future__ import annotations

import numpy as np

from geograsp import subspace as ss
from geograsp._arrays import norm2
from geograsp.analysis.analyze import GraspAnalysis, analyze
from geograsp.analysis.controller import (
    Controller,
    _loop_eigenvalues,
    _tracked_basis,
    tracked_map,
)
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.result import checked_analysis
from geograsp.errors import SolverError, positive_number
from geograsp.threads import single_threaded

Array = np.ndarray


@single_threaded
def baseline(
    lin: LinearModel,
    analysis: GraspAnalysis | None = None,
    kp: float | None = None,
    kd: float | None = None,
    ki: float | None = None,
) -> Controller:
    r"""The paper's baseline (fig. 4): joint PD plus integral force loop through ``Jᵀ``.

    Defaults: ``K_p = k_p I`` with ``k_p = ‖Jᵀ K J‖₂`` (the joints as stiff as the contacts),
    ``K_d = k_d I`` with ``k_d = 2 sqrt(k_p ‖M_h‖₂)``, and the integral gain ``k_i = k_p 2^j``
    (j = −40 … 4) that makes the augmented loop most stable (smallest spectral abscissa).
    """
    a = checked_analysis(lin, analysis) or analyze(lin, repair=False)
    for name, k in (("kp", kp), ("kd", kd), ("ki", ki)):
        if k is not None:
            positive_number(k, name, "a positive gain, or None for the default")
    E_ti = a.internal.E_ti
    assert E_ti is not None
    W = _tracked_basis(a)
    nv = lin.nv
    sl = lin.slices()
    # the actuated coordinates (all of them for the paper's robot): PD and the Jᵀ loop act
    # through the actuators only, passive joints keep their own springs
    Bi = np.eye(nv) if lin.B_in is None else lin.B_in
    JKJ = lin.J.T @ lin.K @ lin.J
    kp = kp if kp is not None else float(norm2(JKJ)) or 1.0
    kd = kd if kd is not None else 2.0 * float(np.sqrt(kp * norm2(lin.Mh)))
    F = np.zeros((Bi.shape[1], lin.n))
    F[:, sl["dq"]] = -kp * Bi.T
    F[:, sl["qdot"]] = -kd * Bi.T
    T = tracked_map(lin.K, W) @ E_ti
    # the force loop through Jᵀ, normalized by its DC gain so that every tracked coordinate has
    # loop gain k (for the paper's one-dimensional case this is a positive rescaling)
    A_pd = lin.A + lin.B_tau @ F
    JtW = Bi.T @ lin.J.T @ W
    H = -T @ np.linalg.lstsq(A_pd, lin.B_tau @ JtW, rcond=None)[0]
    base = JtW @ np.linalg.pinv(H)

    def make(k: float) -> Controller:
        K_z = k * base
        return Controller(
            "baseline",
            "baseline",
            lin,
            F,
            K_z,
            T,
            W,
            None,
            None,
            None,
            _loop_eigenvalues(lin, F, K_z, T),
            np.zeros(0),
            None,
            None,
            0.0,
        )

    if ki is None:
        # the integral gain that makes the augmented loop most stable (log grid)
        grid = [make(kp * 2.0**j) for j in range(-40, 5)]
        best = min(grid, key=lambda c: c.spectral_abscissa())
        if not ss.is_stable(best.eigenvalues, lin.design.norm_A):  # unit-free, as the synthesis
            raise SolverError(
                f"baseline: no integral gain k_i = k_p 2^j (j = -40 … 4, k_p = {kp:.4g}) "
                f"makes its loop stable (best spectral abscissa "
                f"{best.spectral_abscissa():.4g} s⁻¹): the paper's baseline cannot hold "
                "this grasp"
                + (
                    "; the decoupled controller (synthesize; --controller decoupled) may"
                    if a.solvable
                    else " (and the analysis finds no route for the decoupled controller)"
                )
            )
        return best
    return make(ki)
