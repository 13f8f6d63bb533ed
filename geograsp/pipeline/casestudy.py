"""The paper's planar case study (sections 5 and 8) run through the subspace core.

Matrices as printed in the paper: contacts at (0, 2) and (2, 2), prismatic joint at (2, 1),
world-aligned contact axes, ``K = B = Mh = Mo = I``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geograsp import subspace as ss
from geograsp._arrays import norm2
from geograsp._text import format_spectrum
from geograsp.analysis import LinearModel, internal_forces, rigid_body, theorem1_subspace

Array = np.ndarray

PAPER_J = np.array([[-2.0, 0.0], [0.0, 0.0], [-2.0, -1.0], [2.0, 0.0]])
"""J of section 5 (rows fx1, fy1, fx2, fy2; columns θ, d)."""
PAPER_G = np.array([[1.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 1.0], [0.0, -1.0, 0.0, 1.0]])
"""G of section 5 (rows fx, fy, mz of the object wrench)."""
PAPER_F = np.array(
    [[5, 2, 4, -4.5, -4.5, 4, 2, 4, -4.5, -4.5], [2, -6, 11, 10, 10, 2, -7, 11, 10, 10]],
    dtype=float,
)
"""The state feedback printed in section 8."""
PAPER_U = np.array([-0.16, 0.99])
"""The input selection printed in section 8 (two digits)."""
PAPER_EIGENVALUES = np.array([-1 + 1j, -1 - 1j, -1, -1, -2, -2, -3, -3, -4, -4], dtype=complex)
"""eig(A + B_tau F) of the paper's F."""


def paper_linear_model() -> LinearModel:
    """Eq. (1) for the case study with identity stiffness, damping and inertias (joint 1
    revolute, joint 2 prismatic)."""
    return LinearModel.from_matrices(
        PAPER_J, PAPER_G, np.eye(4), np.eye(4), np.eye(2), np.eye(3), prismatic=[False, True]
    )


@dataclass(frozen=True)
class CaseStudy:
    """What the subspace core computes on the case study."""

    R_ti: Array
    Gamma_uc: Array
    S: Array
    U: Array
    friend: ss.Friend
    paper_F_residual: float
    paper_F_eigenvalues: Array


def run_case_study(poles: Array | None = None) -> CaseStudy:
    """Compute R_ti, Γ_uc, S (section 7), U (eq. 8) and a friend F of S.

    ``poles``: eigenvalues for the friend, first ``dim R_S`` on R_S, the rest on X/S; default
    the paper's spectrum minus the fixed pair ``−1 ± j``.
    """
    lin = paper_linear_model()
    itf = internal_forces(lin.J, lin.G, lin.K, lin.C_t)
    rb = rigid_body(lin.J, lin.G)
    S = theorem1_subspace(lin, rb.Gamma_uc)
    U = ss.input_selection(lin.B_tau, S)
    R = ss.controllability_subspace(lin.A, lin.B_tau, S)
    p = np.array([-1, -1, -2, -2, -3, -3, -4, -4], dtype=complex) if poles is None else poles
    r = R.shape[1]
    fr = ss.friend(lin.A, lin.B_tau, S, internal=p[:r], external=p[r:])
    Acl = lin.A + lin.B_tau @ PAPER_F
    AS = Acl @ S
    res = float(norm2(AS - S @ (S.T @ AS)) / lin.norm_A)
    ev = np.linalg.eigvals(Acl)
    return CaseStudy(
        R_ti=itf.basis,
        Gamma_uc=rb.Gamma_uc,
        S=S,
        U=U,
        friend=fr,
        paper_F_residual=res,
        paper_F_eigenvalues=ev[np.lexsort((ev.imag, ev.real))],
    )


def _fmt(M: Array) -> str:
    return np.array2string(np.asarray(M), precision=4, suppress_small=True, max_line_width=100)


def format_case_study(cs: CaseStudy) -> str:
    """A readable report of :func:`run_case_study`."""
    fr = cs.friend
    lines = [
        "geograsp: the paper's planar case study (sections 5 and 8)",
        f"R_ti (reachable internal forces, dim {cs.R_ti.shape[1]}), basis:\n{_fmt(cs.R_ti.T)}",
        f"Gamma_uc (rigid-body object motion, dim {cs.Gamma_uc.shape[1]}), basis:"
        f"\n{_fmt(cs.Gamma_uc.T)}",
        f"S (section 7, dim {cs.S.shape[1]} of {cs.S.shape[0]}), basis columns as rows:"
        f"\n{_fmt(cs.S.T)}",
        f"U (im B_tau U = im B_tau ∩ S):\n{_fmt(cs.U.T)}",
        f"F (friend of S):\n{_fmt(fr.F)}",
        f"  invariance residual ‖(I−P_S)(A+B_tau F)S‖/‖A‖ = {fr.invariance_residual:.2e}",
        f"  eigenvalues: {format_spectrum(fr.eigenvalues)}",
        f"  fixed internal (on S/R_S): {format_spectrum(fr.internal_fixed)}",
        f"  spectrum error {fr.spectrum_error:.1e}, gain norm {fr.gain_norm:.3g}",
        f"paper's F: invariance residual {cs.paper_F_residual:.2e}, eigenvalues "
        f"{format_spectrum(cs.paper_F_eigenvalues)}",
    ]
    return "\n".join(lines)


__all__ = ["CaseStudy", "format_case_study", "paper_linear_model", "run_case_study"]
