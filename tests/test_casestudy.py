"""The paper's case study (sections 5, 7, 8) through the subspace core and the analysis."""

from __future__ import annotations

import numpy as np

from geograsp import subspace as ss
from geograsp.analysis import classify, hypothesis_h1, hypothesis_h2, internal_forces, rigid_body
from geograsp.pipeline.casestudy import (
    PAPER_EIGENVALUES,
    PAPER_F,
    PAPER_U,
    paper_linear_model,
    run_case_study,
)
from geograsp.pipeline.cli import main


def test_structure_as_printed() -> None:
    lin = paper_linear_model()
    cl = classify(lin.J, lin.G)
    assert cl.defective and not cl.indeterminate and cl.graspable
    itf = internal_forces(lin.J, lin.G, lin.K, lin.C_t)
    assert ss.subspace_distance(itf.basis, np.array([[1.0, 0, -1, 0]]).T) < 1e-12
    rb = rigid_body(lin.J, lin.G)
    # the paper prints [-0.76 0.38 0.38]: the u-part of the normalized Γ, ∝ [-2 1 1]
    assert ss.subspace_distance(rb.Gamma_uc, np.array([[-2.0, 1, 1]]).T) < 1e-12
    assert rb.residual(lin.J, lin.G) < 1e-14
    assert hypothesis_h1(lin.G).holds
    assert hypothesis_h2(lin.G, lin.K, lin.Mo, rb.Gamma_uc).holds


def test_section7_subspace_and_input_selection() -> None:
    lin = paper_linear_model()
    cs = run_case_study()
    # S is a controlled invariant inside ker E_uc
    assert ss.is_controlled_invariant(lin.A, lin.B_tau, cs.S)
    rb = rigid_body(lin.J, lin.G)
    assert rb.E_uc is not None
    assert np.linalg.norm(rb.E_uc @ cs.S) < 1e-12
    # U ∝ [-0.16, 0.99]
    assert cs.U.shape == (2, 1)
    u = cs.U[:, 0] * np.sign(cs.U[1, 0])
    np.testing.assert_allclose(u, PAPER_U, atol=0.006)


def test_paper_F_leaves_S_invariant_with_printed_spectrum() -> None:
    cs = run_case_study()
    assert cs.paper_F_residual < 1e-9
    assert ss.spectrum_error(cs.paper_F_eigenvalues, PAPER_EIGENVALUES) < 1e-6
    lin = paper_linear_model()
    ev = np.linalg.eigvals(lin.A + lin.B_tau @ PAPER_F)
    assert ss.spectrum_error(ev, PAPER_EIGENVALUES) < 1e-6


def test_our_friend_reaches_the_paper_spectrum() -> None:
    cs = run_case_study()
    fr = cs.friend
    assert fr.invariance_residual < 1e-12
    # −1 ± j is fixed on S / R_S: the paper's F could not move it either
    assert ss.spectrum_error(fr.internal_fixed, [-1 + 1j, -1 - 1j]) < 1e-9
    assert ss.spectrum_error(fr.eigenvalues, PAPER_EIGENVALUES) < 1e-6


def test_cli_paper_prints_report(capsys: object) -> None:
    assert main(["paper"]) == 0
    out = capsys.readouterr().out  # type: ignore[attr-defined]
    for word in ("R_ti", "Gamma_uc", "S (section 7", "U (im B_tau U", "invariance residual"):
        assert word in out


def test_format_spectrum_hand_cases() -> None:
    """Round-off imaginary parts vanish, pairs print once, repeats are counted."""
    from geograsp._text import format_spectrum

    assert format_spectrum([-4 - 0j, -4 + 0j, -1 - 1j, -1 + 1j, -0.5]) == "-4 (×2), -1 ± 1j, -0.5"
    assert format_spectrum([-100] * 4 + [-100 - 1.2e-12j, -100 + 1.2e-12j]) == "-100 (×6)"
    assert format_spectrum([1 - 2j]) == "1 - 2j"  # an unpaired value keeps its sign
    assert format_spectrum([1 + 2j, 1 - 2j, 1 - 2j]) == "1 ± 2j, 1 - 2j"
    assert format_spectrum([-0.0]) == "0"
    assert format_spectrum([]) == "none"
    # a repeated pole split by round-off is one value; a small but visible pair is kept
    assert format_spectrum([-4 + 2e-7j, -4 - 2e-7j]) == "-4 (×2)"
    assert format_spectrum([-1 + 1e-4j, -1 - 1e-4j]) == "-1 ± 0.0001j"


def test_percent_has_no_negative_zero() -> None:
    """A margin on the friction-cone boundary to rounding (-1e-16) prints as 0.0%, not -0.0%;
    values that do not round to zero keep their sign and digits as ``:.1%`` gives them."""
    from geograsp._text import percent

    assert percent(-1e-16) == "0.0%"
    assert percent(-4e-4) == "0.0%"
    for x in (0.3617, -0.0006, -0.25, 1.0, 0.1234):
        assert percent(x) == f"{x:.1%}"
