"""The analysis against an independent oracle on seeded random grasps (``fuzz_analysis``):
every accepted grasp's dimensions and bases agree with plain SVDs, or the grasp is refused
with a typed error (an ambiguous rank, a preload the cones cannot give). Regression cases of
wrong answers found before are checked by their own tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from tests import fuzz_analysis

ROOT = Path(__file__).resolve().parents[1]


def test_random_grasps_agree_with_the_oracle() -> None:
    out = fuzz_analysis.run(0, 200)
    assert out.violations == [], out.violations[:5]
    assert out.accepted >= 100  # the fuzz must exercise the analysis, not only its refusals


@pytest.mark.slow
def test_ten_thousand_random_grasps_agree_with_the_oracle() -> None:
    out = fuzz_analysis.run(0, 10_000)
    assert out.violations == [], out.violations[:5]


def _analyze(data: dict, path: Path):  # type: ignore[no-untyped-def, type-arg]
    from geograsp.analysis.analyze import analyze
    from geograsp.model import build_model, parse_scene

    gm = build_model(parse_scene(data, path))
    lin = gm.linearize()
    return lin, analyze(lin, [c.rows for c in gm.contacts], repair=False)


def test_one_planar_contact_has_no_internal_force() -> None:
    """planar_squeeze with only its link2 contact: ker G = 0, so dim R_ti = 0 (it printed
    'dim 1 of 0' with a basis of noise, ‖G B‖ ≈ 1)."""
    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    data = yaml.safe_load(path.read_text())
    data["contacts"] = [c for c in data["contacts"] if c["link"] == "link2"]
    lin, a = _analyze(data, path)
    assert a.classification.dim_ker_G == 0 and a.internal.dim == 0
    assert fuzz_analysis.oracle_violations(lin, a) == []


def test_four_allegro_contacts_have_no_coordinated_motion() -> None:
    """allegro_cylinder with the palm, link_1.0, link_6.0 and link_7.0 contacts: rank J ∩ im
    Gᵀ is 0, so no coordinated rigid-body motion (it printed 'coordinated 4', residual 0.62)."""
    path = ROOT / "urdf/scenes/allegro_cylinder.yaml"
    data = yaml.safe_load(path.read_text())
    keep = {"palm_link", "link_1.0", "link_6.0", "link_7.0"}
    data["contacts"] = [c for c in data["contacts"] if c["link"] in keep]
    lin, a = _analyze(data, path)
    assert a.rigid.dim_coordinated == 0
    assert fuzz_analysis.oracle_violations(lin, a) == []


def test_non_proportional_damping_takes_the_vstar_route() -> None:
    """One planar contact with damping 2 (B ≠ βK): Theorem 1 does not apply (its subspace is
    not controlled invariant), the analysis says so and the synthesis takes the V* route and
    keeps the object still (it failed with 'expected an (A, im B)-controlled invariant')."""
    from geograsp.analysis.synthesis import synthesize

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    data = yaml.safe_load(path.read_text())
    data["contacts"][1]["damping"] = 2.0
    lin, a = _analyze(data, path)
    assert a.H1.holds and a.H2.holds and not a.damping.holds
    assert not a.by_H2 and a.by_Vstar
    ctrl = synthesize(lin, a)
    assert ctrl.route == "vstar" and ctrl.check()


def test_h1_and_the_kernel_of_g_transpose_are_one_decision() -> None:
    """H1 holds exactly when dim ker Gᵀ = 0, whatever the margin (one rank per operator)."""
    for seed in range(40):
        data, path = fuzz_analysis.random_scene(seed)
        try:
            _, a = _analyze(data, path)
        except Exception:
            continue
        assert a.H1.holds == (a.classification.dim_ker_GT == 0)


def test_an_ambiguous_rank_is_a_typed_error_naming_both_singular_values() -> None:
    from geograsp import subspace as ss
    from geograsp.errors import NumericalError

    s = np.array([1.0, 0.5, 1e-8, 1e-17])
    with pytest.raises(NumericalError, match=r"ambiguous rank of J: σ_3 = 1e-08 .*σ_4 = 1e-17"):
        ss.decide_rank(s, 1.0, 1e-9, "J")
    assert ss.decide_rank(s[[0, 1, 3]], 1.0, 1e-9, "J").rank == 2
