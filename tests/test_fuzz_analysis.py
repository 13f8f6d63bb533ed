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


def test_an_ambiguous_vstar_verdict_is_reported_not_refused() -> None:
    """Fuzz seed 129 (the Panda's link1 complete and link2 frictionless): the V* computed at a
    rank decision a fraction of a decade from its threshold is controlled invariant only to
    5e-5, so its verdict is withheld as ambiguous (the verdicts at rtol/10, rtol and 10 rtol
    had differed through R_V*, until R_V* was made invariant); the analysis is returned (it
    refused the whole grasp on the friend's check) and agrees with the oracle elsewhere."""
    data, path = fuzz_analysis.random_scene(129)
    lin, a = _analyze(data, path)
    assert a.vstar.ambiguity is not None and "ambiguous" in a.vstar.ambiguity
    assert not a.by_Vstar
    assert all(c.ok for c in a.checks)
    assert not any(c.name.startswith("V* friend") for c in a.checks)
    assert fuzz_analysis.oracle_violations(lin, a) == []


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


def test_a_fuzzed_batch_table_obeys_the_identities(tmp_path: Path) -> None:
    """A batch over 40 fuzzed grasps: every analysed row's columns obey the identities between
    the kernel dimensions (``t`` force rows, ``d`` = 3 or 6 object coordinates), and
    its dimensions equal the oracle's for the same grasp; refused grasps are rows with a
    typed cause, not internal errors."""
    pq = pytest.importorskip("pyarrow.parquet")
    from geograsp.model import build_model, parse_scene
    from geograsp.pipeline.batch import load_spec, run_batch

    paths, meta = [], {}
    for seed in range(40):
        data, origin = fuzz_analysis.random_scene(seed)
        urdf = data["robot"].get("urdf")
        if urdf and not Path(urdf).is_absolute() and (origin.parent / urdf).exists():
            data["robot"]["urdf"] = str((origin.parent / urdf).resolve())
        p = tmp_path / f"grasp{seed:03d}.yaml"
        p.write_text(yaml.safe_dump(data, sort_keys=False))
        paths.append(p)
        meta[str(p)] = (data, origin, 3 if "plane" in data else 6)
    spec = tmp_path / "fuzz.yaml"
    spec.write_text(yaml.safe_dump({"scenes": [str(p) for p in paths]}))
    run_batch(load_spec(spec), tmp_path / "fuzz.parquet", quiet=True)
    table = pq.read_table(tmp_path / "fuzz.parquet").to_pylist()
    assert len(table) == 40
    for r in table:
        assert r["status"] == "ok" or "internal error" not in r["error"], r["error"]
    # rows whose analysis ran (a grasp may still fail later, in synthesis)
    analysed = [r for r in table if r["dim_ker_G"] is not None]
    assert len(analysed) >= 20
    for r in analysed:
        data, origin, d = meta[r["scene"]]
        gm = build_model(parse_scene(data, origin))
        lin = gm.linearize()
        J, G = lin.J, lin.G
        t, nv = J.shape  # force rows and joints, as the model built them
        kj, kjt, kg, kgt = r["dim_ker_J"], r["dim_ker_JT"], r["dim_ker_G"], r["dim_ker_GT"]
        rank_J, rank_G = t - kjt, t - kg
        assert rank_G == d - kgt, r  # one rank of G, seen from both sides
        assert kg - kjt <= r["dim_internal_forces"] <= kg, r  # R_ti ⊆ ker G, ker Jᵀ∩ker G ⊆ ker Jᵀ
        assert max(0, rank_J + rank_G - t) <= r["dim_coordinated"] <= min(rank_J, rank_G), r
        assert r["H1"] == (kgt == 0), r
        assert r["defective"] == (kjt > 0), r
        assert not r["hyperstatic"] or (kg > 0 and kjt > 0), r
        assert kj + rank_J == nv, r
        # the same numbers as the independent oracle on the same grasp
        oJ = fuzz_analysis._rank(J, float(np.linalg.norm(J, 2)))
        oG = fuzz_analysis._rank(G, float(np.linalg.norm(G, 2)))
        both = fuzz_analysis._rank(
            np.hstack([fuzz_analysis._orth(J), fuzz_analysis._orth(G.T)]), 1.0
        )
        assert (rank_J, rank_G) == (oJ, oG), r
        assert r["dim_internal_forces"] == both - oG, r
        assert r["dim_coordinated"] == oJ + oG - both, r


def test_a_vstar_verdict_rounding_could_flip_is_flagged() -> None:
    """Fuzz grasp 1 (Baxter, stiffnesses from 4e-3 to 8e4 N/m): R_V*'s rank decisions fall
    within a factor 4 of their threshold; one BLAS thread, or a model built after other tests
    (A differing by 1e-14 relative), found the fixed eigenvalue +1.19 (unstable) where the
    other found none, and the synthesis then failed inside the friend with 'V: expected an
    (A, im B)-controlled invariant' (the repaired route used Theorem 1 although B ≠ βK).
    Now the verdict is either ambiguous (tolerance probes disagree) or flagged fragile (its
    rank margin under FRAGILE_DECADES), and the synthesis designs through the repair."""
    from threadpoolctl import threadpool_limits

    from geograsp.analysis.analyze import analyze, format_analysis
    from geograsp.analysis.decoupling import FRAGILE_DECADES
    from geograsp.analysis.synthesis import synthesize
    from geograsp.model import build_model, parse_scene

    data, origin = fuzz_analysis.random_scene(1)
    gm = build_model(parse_scene(data, origin))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    for threads in (1, 2):
        with threadpool_limits(threads):
            a = analyze(lin, sizes, repair=True)
            assert a.vstar.rank_margin < FRAGILE_DECADES
            text = format_analysis(a)
            if a.vstar.ambiguity is not None:
                assert "numerically ambiguous" in text and not a.by_Vstar
            else:
                assert "rounding may change this verdict" in text
            ctrl = synthesize(lin, a, allow_repair=True, sizes=sizes)
            assert ctrl.route in ("repaired", "vstar")
            assert ctrl.invariance_residual < 1e-6


def test_an_ill_conditioned_reachable_subspace_is_reported() -> None:
    """Fuzz seed 124 (stiffnesses over many decades): the V* test finds it solvable, but its
    R_V* is invariant under A + B F₀ only to ~5e-5, and the PBH split of V*'s modes cannot
    replace it (a reached and an unreached mode coincide). The analysis reports that residual
    (recomputed here from the friend), the text report warns, and a synthesis that fails on it
    says why (the loop's gain multiplies the error) instead of only 'not stable'. Seed 4 had
    such a residual (1.6e-5) and a refused synthesis until the PBH split: now its R_V* is
    invariant and its loop holds. The shipped scenes' residuals stay below 1e-10."""
    from geograsp.analysis.decoupling import REACH_RTOL
    from geograsp.analysis.report import analysis_to_json, format_analysis
    from geograsp.analysis.synthesis import synthesize
    from geograsp.errors import SolverError

    def residual(lin, a) -> float:  # type: ignore[no-untyped-def]
        dc, fr = lin.design, a.vstar.friend
        if fr.R.shape[1] in (0, lin.n):
            return 0.0
        R = np.linalg.qr(fr.R)[0]
        AR = (dc.A + dc.B @ fr.F) @ R
        return float(np.linalg.norm(AR - R @ (R.T @ AR), 2) / np.linalg.norm(dc.A, 2))

    data, path = fuzz_analysis.random_scene(4)
    lin, a = _analyze(data, path)
    assert a.by_Vstar and a.vstar.reachable_residual <= 1e-10
    assert synthesize(lin, a).check()
    data, path = fuzz_analysis.random_scene(124)
    lin, a = _analyze(data, path)
    assert a.by_Vstar and not a.by_H2
    assert a.vstar.reachable_residual > REACH_RTOL
    assert a.vstar.reachable_residual == pytest.approx(residual(lin, a), rel=1e-6)
    assert analysis_to_json(a)["decoupling"]["vstar_reachable_residual"] > REACH_RTOL
    assert "R_V* is invariant only to" in format_analysis(a)
    try:
        ctrl = synthesize(lin, a)
    except SolverError as e:
        assert "invariant only to" in str(e) and "times the plant's" in str(e)
    else:  # rounding elsewhere may let it through: then the loop it formed must hold
        assert ctrl.check()
    for p in sorted((ROOT / "urdf/scenes").glob("*.yaml")):
        lin, a = _analyze(yaml.safe_load(p.read_text()), p)
        assert a.vstar.reachable_residual <= 1e-10, p.stem
