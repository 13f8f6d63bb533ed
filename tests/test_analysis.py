"""Tests of the analysis stage: the paper's case, H2 failure and repair, random-grasp
properties, scale invariance, and the JSON contract."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from geograsp import subspace as ss
from geograsp.analysis import LinearModel, internal_forces, rigid_body
from geograsp.analysis.analyze import analyze, repaired_model
from geograsp.analysis.structure import internal_force_projector
from geograsp.errors import InputError
from geograsp.model import build_model, load_scene
from geograsp.pipeline.casestudy import PAPER_G, PAPER_J
from geograsp.pipeline.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_paper_case_from_scene() -> None:
    gm = build_model(load_scene(ROOT / "urdf/scenes/planar_squeeze.yaml"))
    a = analyze(gm.linearize(), [c.rows for c in gm.contacts])
    assert a.classification.defective and not a.classification.indeterminate
    assert ss.subspace_distance(a.internal.basis, np.array([[1.0, 0, -1, 0]]).T) < 1e-12
    assert ss.subspace_distance(a.rigid.Gamma_uc, np.array([[-2.0, 1, 1]]).T) < 1e-12
    assert a.H1.holds and a.H2.holds and a.by_H2 and a.by_Vstar
    assert a.repair is None


def _anisotropic() -> LinearModel:
    K = np.diag([1.0, 3.0, 2.0, 0.5])
    return LinearModel.from_matrices(PAPER_J, PAPER_G, K, 0.5 * K, np.eye(2), np.eye(3))


@pytest.mark.parametrize("diagonal", [False, True])
def test_h2_fails_and_repair_restores_it(diagonal: bool) -> None:
    """Anisotropic contact stiffness on the paper's asymmetric grasp breaks H2; V* still
    decouples (fixed internal eigenvalue at −1/β); the repair restores H2 with a small change."""
    lin = _anisotropic()
    a = analyze(lin, [2, 2], diagonal=diagonal)
    assert not a.H2.holds and a.H2.value > 1e-3
    assert a.by_Vstar and not a.by_H2
    assert np.min(np.abs(a.vstar.fixed_internal - (-1 / 0.5))) < 1e-8
    r = a.repair
    assert r is not None and r.K is not None
    assert r.relative_change < 0.5
    assert r.h2_after is not None and r.h2_after.holds
    again = analyze(repaired_model(lin, r.K, [2, 2]), [2, 2])
    assert again.H2.holds and again.repair is None
    if diagonal:
        assert np.count_nonzero(r.K - np.diag(np.diag(r.K))) == 0
    assert np.min(np.linalg.eigvalsh(r.K)) > 0


def test_a_grasp_models_linearization_knows_its_contact_blocks() -> None:
    """``analyze(lin)`` and ``synthesize(lin, a)`` take the repair's per-contact blocks from
    the model (a grasp model's ``linearize`` states them) instead of one block a row, which
    a call without ``sizes`` had silently used: the repair of ``panda_embrace`` without
    ``sizes`` is the one with them, and differs from the row-by-row one. Row counts that do
    not sum to t are refused."""
    gm = build_model(load_scene(ROOT / "urdf/scenes/panda_embrace.yaml"))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    assert lin.blocks == sizes and sizes != [1] * lin.t
    given_, default, rows = analyze(lin, sizes), analyze(lin), analyze(lin, [1] * lin.t)
    assert given_.repair is not None and default.repair is not None and rows.repair is not None
    assert given_.repair.K is not None and default.repair.K is not None
    np.testing.assert_allclose(default.repair.K, given_.repair.K, rtol=0, atol=0)
    assert rows.repair.K is not None
    assert not np.allclose(rows.repair.K, given_.repair.K, rtol=1e-3)
    assert repaired_model(lin, given_.repair.K, sizes).blocks == sizes  # kept by the repair
    assert _anisotropic().blocks == [1, 1, 1, 1]  # from matrices alone: unknown
    with pytest.raises(InputError, match=r"contact_rows: got \[3, 3\], expected positive row"):
        LinearModel.from_matrices(PAPER_J, PAPER_G, np.eye(4), 0 * np.eye(4), np.eye(2),
                                  np.eye(3), contact_rows=[3, 3])  # fmt: skip


def _random_grasp(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    nc = int(rng.integers(3, 7))
    nv = int(rng.integers(2, 3 * nc))
    pts = rng.standard_normal((nc, 3)) * 0.1
    Gcols = []
    for p in pts:
        S = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
        Gcols.append(np.vstack([np.eye(3), S]))
    G = np.hstack(Gcols)
    J = rng.standard_normal((3 * nc, nv)) * 0.3
    blocks = []
    for _ in range(nc):
        L = rng.standard_normal((3, 3))
        blocks.append(1e3 * (L @ L.T + 0.5 * np.eye(3)))
    import scipy.linalg as sla

    return J, G, sla.block_diag(*blocks)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 100_000))
def test_random_grasp_properties(seed: int) -> None:
    J, G, K = _random_grasp(seed)
    P = internal_force_projector(G, K)
    np.testing.assert_allclose(P @ P, P, atol=1e-9)
    assert np.linalg.norm(G @ P) < 1e-9 * np.linalg.norm(G)
    # P projects along im(K Gᵀ)
    assert np.linalg.norm(P @ K @ G.T) < 1e-9 * np.linalg.norm(K @ G.T)
    itf = internal_forces(J, G, K)
    assert itf.residual(G) < 1e-10
    kG = ss.kernel(G)
    assert ss.contains(kG, itf.basis)
    assert itf.dim + itf.unreachable.shape[1] == kG.shape[1]
    rb = rigid_body(J, G)
    assert rb.residual(J, G) < 1e-10


@pytest.mark.parametrize("k_scale,m_scale", [(1e4, 1e-2), (1e6, 1.0), (1e5, 0.05)])
def test_badly_scaled_grasp_same_answers(k_scale: float, m_scale: float) -> None:
    """SI stiffness 1e4–1e6 N/m and small masses: same dimensions and verdicts as normalized."""
    lin0 = _anisotropic()
    K = lin0.K * k_scale
    lin = LinearModel.from_matrices(
        PAPER_J, PAPER_G, K, 1e-3 * K, m_scale * np.eye(2), m_scale * np.eye(3)
    )
    a0 = analyze(lin0, [2, 2], repair=False)
    a = analyze(lin, [2, 2], repair=False)
    assert (a.classification, a.internal.dim, a.rigid.dim_coordinated) == (
        a0.classification,
        a0.internal.dim,
        a0.rigid.dim_coordinated,
    )
    assert a.H2.holds == a0.H2.holds
    assert a.vstar.Vstar.shape[1] == a0.vstar.Vstar.shape[1]
    assert a.vstar.R_Vstar.shape[1] == a0.vstar.R_Vstar.shape[1]
    assert a.by_Vstar == a0.by_Vstar


def test_allegro_power_grasp_structure() -> None:
    """Palm and phalanges on a cylinder: 36 force rows against 16 joints, so at least 20
    contact-force directions cannot be commanded (defective); 14 internal forces lie in
    ker Jᵀ (hyperstatic): a squeeze the joints cannot produce; the stiff hand leaves no
    coordinated rigid-body motion, so decoupling is trivial."""
    gm = build_model(load_scene(ROOT / "urdf/scenes/allegro_cylinder.yaml"))
    a = analyze(gm.linearize(), [c.rows for c in gm.contacts])
    cl = a.classification
    assert cl.defective and cl.dim_ker_JT == 36 - 16
    assert cl.hyperstatic
    assert a.internal.dim + a.internal.unreachable.shape[1] == cl.dim_ker_G
    assert a.rigid.dim_coordinated == 0 and a.solvable


def test_analyze_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", str(ROOT / "urdf/scenes/planar_squeeze.yaml"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["classification"]) >= {
        "redundant",
        "indeterminate",
        "graspable",
        "defective",
        "hyperstatic",
        "dims",
    }
    assert set(doc["classification"]["dims"]) == {
        "ker_J",
        "ker_GT",
        "ker_G",
        "ker_JT",
        "ker_JT_cap_ker_G",
    }
    assert doc["internal_forces"]["dim"] == 1
    assert np.array(doc["internal_forces"]["basis"]).shape == (4, 1)
    assert set(doc["rigid_body"]) >= {
        "Gamma_uc",
        "dim_coordinated",
        "dim_redundant",
        "dim_indeterminate",
    }
    assert doc["H1"]["holds"] and isinstance(doc["H1"]["margin"], float)
    assert doc["H2"]["holds"] and isinstance(doc["H2"]["residual"], float)
    assert doc["decoupling"] == doc["decoupling"] | {
        "solvable": True,
        "by_H2": True,
        "by_Vstar": True,
    }
    assert doc["stiffness_repair"] is None


def test_cli_repair_applies_stiffness(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = (ROOT / "urdf/scenes/planar_squeeze.yaml").read_text()
    src = src.replace("../planar_squeeze.urdf", str(ROOT / "urdf/planar_squeeze.urdf"))
    src = src.replace(
        "axes: world, model: hard_finger, stiffness: 1.0, damping: 1.0}\n  - {link: link2",
        "axes: world, model: hard_finger, stiffness: [1.0, 3.0], damping: 0.5}\n  - {link: link2",
    )
    src = src.replace(
        "point: [2.0, 2.0, 0.0], axes: world, model: hard_finger, stiffness: 1.0, damping: 1.0",
        "point: [2.0, 2.0, 0.0], axes: world, model: hard_finger, "
        "stiffness: [2.0, 0.5], damping: 0.5",
    )
    f = tmp_path / "aniso.yaml"
    f.write_text(src)
    assert main(["analyze", str(f), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert not doc["H2"]["holds"] and doc["stiffness_repair"]["status"] == "optimal"
    assert "repaired" not in doc
    assert main(["analyze", str(f), "--json", "--repair"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["repaired"]["H2"]["holds"] and doc["repaired"]["stiffness_repair"] is None


def _scene_analysis(name: str):  # type: ignore[no-untyped-def]
    gm = build_model(load_scene(ROOT / "urdf/scenes" / f"{name}.yaml"))
    return gm, analyze(gm.linearize(), [c.rows for c in gm.contacts])


def test_panda_embrace_structure() -> None:
    """Shoulder column, forearm and hand around a cylinder: 16 force rows against 7 arm joints
    (the finger pair, one coordinate through the URDF's mimic joint, touches nothing: ker J = 1,
    redundant). At least 9 force directions
    cannot be commanded (defective), and 4 of the 10 internal forces lie in ker Jᵀ
    (hyperstatic): squeezes along the cylinder between shoulder and forearm that no torque
    produces. One coordinated rigid motion remains (the cylinder rolling with the arm), H2
    fails on it, yet V* decouples with the fixed internal eigenvalue at −1/β = −100."""
    _, a = _scene_analysis("panda_embrace")
    cl = a.classification
    assert (cl.dim_ker_J, cl.dim_ker_JT) == (1, 9) and cl.defective and cl.hyperstatic
    assert a.internal.dim == cl.dim_ker_G - cl.dim_ker_JT_cap_ker_G
    assert a.rigid.dim_coordinated == 1
    assert not a.H2.holds and a.by_Vstar
    assert np.allclose(a.vstar.fixed_internal, -100.0, atol=1e-6)
    assert a.repair is not None and a.repair.h2_after is not None and a.repair.h2_after.holds


def test_panda_embrace_auto_finds_the_same_links() -> None:
    """Automatic contacts (5 mm) find the links of the hand-placed embrace, several times per
    link (each capsule and sphere); more rows make more forces uncommandable, not fewer
    reachable: the reachable internal forces keep the dimension of the hand-placed scene."""
    gm, a = _scene_analysis("panda_embrace_auto")
    hand, ah = _scene_analysis("panda_embrace")
    assert {c.link for c in gm.contacts} == {c.link for c in hand.contacts}
    assert a.internal.dim == ah.internal.dim
    assert a.rigid.dim_coordinated == ah.rigid.dim_coordinated
    assert a.by_Vstar


def test_baxter_hug_structure() -> None:
    """Forearms and wrists on the two sides of a box: 14 rows against 19 joints, not defective
    (ker Jᵀ = 0), so every internal force is reachable; the head and grippers touch nothing
    (redundant); with 19 joints the arms can carry the box along every direction (6
    coordinated motions), so ker Γ_ucᵀ = 0 and H2 holds trivially."""
    _, a = _scene_analysis("baxter_hug")
    cl = a.classification
    assert not cl.defective and cl.redundant
    assert a.internal.dim == cl.dim_ker_G and a.internal.unreachable.shape[1] == 0
    assert a.rigid.dim_coordinated == 6
    assert a.H2.holds and a.H2.value == 0.0 and a.by_H2


def test_diagonal_repair_equals_the_closed_form_projection() -> None:
    """With diagonal blocks whose floors stay inactive (checked), the repair is a weighted
    least-squares projection onto the affine set H2 defines: v = v0 − W⁻¹Mᵀ(M W⁻¹ Mᵀ)⁺ M v0
    (Lagrange), with M built here entry by entry (independently of the solver's Kronecker
    form). On the automatic Panda contacts: on the hand-placed ones the unconstrained projection
    of the kinetic-energy H2 goes negative, so floors are active there."""
    import yaml

    from geograsp.analysis.analyze import analyze, repair_stiffness
    from geograsp.model import parse_scene

    path = ROOT / "urdf/scenes/panda_embrace_auto.yaml"
    data = yaml.safe_load(path.read_text())
    data["contacts"]["auto"]["touch_tolerance"] = 0.01  # the two near gaps as contacts too
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    a = analyze(lin, sizes)
    r = repair_stiffness(lin, a.rigid.Gamma_uc, sizes, diagonal=True)
    assert r.K is not None
    # H2 in kinetic-energy coordinates ũ = Cᵀ u (Mo = C Cᵀ): Γ̃ᵀ C⁻¹GKGᵀC⁻ᵀ Ñ = 0
    C = np.linalg.cholesky(lin.Mo)
    Gt = ss.orth(C.T @ a.rigid.Gamma_uc)
    N = ss.complement(Gt)
    CL = Gt.T @ np.linalg.solve(C, lin.G)
    CR = np.linalg.solve(C, lin.G).T @ N
    M = np.column_stack([np.outer(CL[:, j], CR[j]).ravel() for j in range(lin.t)])
    v0 = np.diag(lin.K)
    starts = np.cumsum([0, *sizes])
    w = np.concatenate(
        [
            np.full(n, 1.0 / np.linalg.norm(lin.K[k : k + n, k : k + n]) ** 2)
            for k, n in zip(starts[:-1], sizes, strict=True)
        ]
    )
    Winv = np.diag(1.0 / w)
    v = v0 - Winv @ M.T @ np.linalg.pinv(M @ Winv @ M.T, rcond=1e-10) @ (M @ v0)
    floor = 1e-2 * np.min(v0)
    assert np.min(v) > 1.01 * floor  # floors inactive: the closed form is the optimum
    np.testing.assert_allclose(np.diag(r.K), v, rtol=1e-5, atol=1e-6 * np.max(v0))
    assert np.linalg.norm(M @ np.diag(r.K)) < 1e-6 * np.linalg.norm(M) * np.max(v0)


@pytest.mark.parametrize("solver", ["clarabel", "cvxpy"])
def test_repair_is_independent_of_what_was_solved_before(solver: str) -> None:
    """The compiled cvxpy program is reused across grasps of one block structure, and the direct
    one shares nothing; either way the result must be the grasp's alone (bitwise), whatever was
    solved in between."""
    from geograsp.analysis.analyze import repair_stiffness

    lin = _anisotropic()
    other = LinearModel.from_matrices(
        PAPER_J, PAPER_G, np.diag([2.0, 1.0, 0.7, 3.0]), np.eye(4), np.eye(2), np.eye(3)
    )
    G = analyze(lin, [2, 2], repair=False).rigid.Gamma_uc
    first = repair_stiffness(lin, G, [2, 2], solver=solver)
    repair_stiffness(other, G, [2, 2], solver=solver)
    again = repair_stiffness(lin, G, [2, 2], solver=solver)
    assert first.K is not None and again.K is not None
    assert np.array_equal(first.K, again.K)


@pytest.mark.parametrize(
    ("scene", "diagonal", "floor_ratio"),
    [
        ("panda_embrace", False, 1e-2),
        ("panda_embrace", True, 1e-2),
        ("panda_embrace", False, 0.5),  # floors active
        ("panda_embrace_auto", False, 1e-2),
        ("panda_embrace_auto", True, 1e-2),
        ("allegro_fingertips", False, 1e-2),
        ("allegro_fingertips", True, 1e-2),
        ("panda_soft_roll", False, 1e-2),
        ("panda_soft_roll", True, 1e-2),
    ],
)
def test_direct_repair_equals_the_cvxpy_program(
    scene: str, diagonal: bool, floor_ratio: float
) -> None:
    """The repair built for Clarabel by hand (quadratic objective, positive-semidefinite triangle
    cones in scaled upper-triangle order) and the same program stated in cvxpy reach the same
    optimum to the solver's tolerance, or are infeasible together (the fingertip grasp's
    diagonal repair); the result keeps every block's eigenvalues above its floor, is symmetric
    and makes H2 hold."""
    from geograsp.analysis.analyze import repair_stiffness

    gm, a = _scene_analysis(scene)
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    assert not a.H2.holds
    direct = repair_stiffness(lin, a.rigid.Gamma_uc, sizes, diagonal, floor_ratio)
    ref = repair_stiffness(lin, a.rigid.Gamma_uc, sizes, diagonal, floor_ratio, solver="cvxpy")
    assert (direct.K is None) == (ref.K is None)
    if ref.K is None:
        assert direct.status.startswith("infeasible") and ref.status.startswith("infeasible")
        assert "(infeasible)" not in direct.status  # said once
        return
    assert direct.K is not None and direct.h2_after is not None and direct.h2_after.holds
    assert np.linalg.norm(direct.K - ref.K) < 1e-4 * np.linalg.norm(ref.K)
    assert abs(direct.relative_change - ref.relative_change) < 1e-5
    assert np.array_equal(direct.K, direct.K.T)
    k = 0
    for r in sizes:
        K0 = lin.K[k : k + r, k : k + r]
        floor = floor_ratio * np.linalg.eigvalsh(K0)[0]
        assert np.linalg.eigvalsh(direct.K[k : k + r, k : k + r])[0] >= floor * (1 - 1e-3)
        if diagonal:
            Kd = direct.K[k : k + r, k : k + r]
            assert np.array_equal(Kd, np.diag(np.diag(Kd)))
        k += r


@pytest.mark.parametrize("solver", ["clarabel", "cvxpy"])
@pytest.mark.parametrize("diagonal", [False, True])
def test_repair_does_not_depend_on_the_stiffness_unit(solver: str, diagonal: bool) -> None:
    """The repair program is homogeneous in K: contacts 1e-4 to 1e6 times stiffer give the
    repaired stiffness scaled alike, the same relative change and status. Solved in N/m the
    unknowns and floors were 1e6 against an objective of order 1 and Clarabel stopped
    "optimal" 14 % away from the optimum at 1e3 (symmetric) or called it infeasible
    (diagonal)."""
    from geograsp.analysis.analyze import repair_stiffness

    gm, a = _scene_analysis("panda_embrace")
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    ref = repair_stiffness(lin, a.rigid.Gamma_uc, sizes, diagonal, solver=solver)
    assert ref.K is not None
    for s in (1e-4, 1e3, 1e6):
        scaled = lin.with_contacts(lin.K * s, lin.B * s)
        Gs = analyze(scaled, sizes).rigid.Gamma_uc
        got = repair_stiffness(scaled, Gs, sizes, diagonal, solver=solver)
        assert got.status == ref.status and got.K is not None
        assert np.linalg.norm(got.K / s - ref.K) < 1e-6 * np.linalg.norm(ref.K)
        assert abs(got.relative_change - ref.relative_change) < 1e-7


def test_a_repair_that_misses_its_constraints_is_not_returned() -> None:
    """Every repair returned keeps its floors and makes H2 hold; on congruence-perturbed
    fingertip stiffnesses whose diagonal repair is weakly infeasible the solver stops
    "solved" at a point a million times the stiffness with floors missed (seeds 0, 2, 3, 11
    of these draws; the independent cvxpy statement of a review called them infeasible):
    such a point is reported infeasible instead."""
    from scipy.linalg import block_diag, sqrtm

    from geograsp.analysis.analyze import repair_stiffness

    gm, a = _scene_analysis("allegro_fingertips")
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    starts = np.cumsum([0, *sizes[:-1]])
    missed = 0
    for seed in range(4):
        rng = np.random.default_rng(seed)
        blocks = []
        for k, r in zip(starts, sizes, strict=True):
            Q, _ = np.linalg.qr(rng.standard_normal((r, r)))
            A = sqrtm(Q @ np.diag(rng.uniform(0.3, 3.0, r)) @ Q.T).real
            Kb = A @ lin.K[k : k + r, k : k + r] @ A
            blocks.append((Kb + Kb.T) / 2)
        p = lin.with_contacts(block_diag(*blocks), lin.B)
        r_ = repair_stiffness(p, a.rigid.Gamma_uc, sizes, diagonal=True)
        if r_.K is None:
            missed += "misses the floors or H2" in r_.status
            continue
        assert r_.h2_after is not None and r_.h2_after.holds
        for k, r, Kb in zip(starts, sizes, blocks, strict=True):
            floor = 1e-2 * np.linalg.eigvalsh(Kb)[0]
            assert np.linalg.eigvalsh(r_.K[k : k + r, k : k + r])[0] >= floor * (1 - 1e-3)
    assert missed >= 1  # the case the check exists for is among these draws


def test_repair_refuses_an_unknown_solver() -> None:
    from geograsp.analysis.analyze import repair_stiffness

    lin = _anisotropic()
    with pytest.raises(InputError, match="solver"):
        repair_stiffness(lin, np.zeros((3, 0)), [2, 2], solver="mosek")


def test_repair_slots_group_by_size_and_pad() -> None:
    from geograsp.analysis.repair import _slots

    slots, where = _slots([3, 6, 3, 3, 3, 3, 6])
    assert slots == (3,) * 8 + (6,) * 4
    assert where == [0, 8, 1, 2, 3, 4, 9]


def test_repair_padding_does_not_change_the_optimum(monkeypatch: pytest.MonkeyPatch) -> None:
    """The padding slots decouple from the grasp's blocks (own objective terms and cones, no
    constraint columns): the repair without padding and padded to multiples of 5 slots agree
    to the solver's tolerance."""
    from geograsp.analysis import repair as an

    gm, a = _scene_analysis("panda_embrace")
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    got = {}
    for pad in (1, 5):
        monkeypatch.setattr(an, "_PAD", pad)
        slots = an._slots(sizes)[0]
        assert all(slots.count(r) % pad == 0 for r in set(sizes)) and len(slots) > len(sizes) - pad
        got[pad] = an.repair_stiffness(lin, a.rigid.Gamma_uc, sizes, solver="cvxpy")
    K1, K5 = got[1].K, got[5].K
    assert K1 is not None and K5 is not None
    assert np.linalg.norm(K1 - K5) < 1e-5 * np.linalg.norm(K1)
    assert abs(got[1].relative_change - got[5].relative_change) < 1e-5


def test_kernels_from_one_svd_equal_the_separate_ones() -> None:
    from geograsp.analysis.structure import kernels

    rng = np.random.default_rng(21)
    J = rng.standard_normal((9, 4)) @ rng.standard_normal((4, 6)) * 1e4  # rank 4, badly scaled
    G = rng.standard_normal((3, 9))
    k = kernels(J, G)
    for got, M in ((k.J, J), (k.JT, J.T), (k.G, G), (k.GT, G.T)):
        want = ss.kernel(M)
        assert got.shape == want.shape
        assert ss.subspace_distance(got, want) < 1e-10 if want.shape[1] else True
    assert (k.J.shape[1], k.JT.shape[1], k.G.shape[1], k.GT.shape[1]) == (2, 5, 6, 0)


def test_a_stiffness_that_overflows_the_model_is_one_clear_error() -> None:
    """Finite inputs whose products are not (K = 1e308 through J and G) stop at the linear
    model with one typed error, not an SVD that does not converge later (found by a fuzz of
    batch specs)."""
    from geograsp.analysis.linear import LinearModel
    from geograsp.errors import InputError

    J = np.array([[1.0, 0.5], [0.0, 1.0]])
    G = np.array([[1.0, -1.0]])
    with pytest.raises(InputError, match=r"^linear model: got non-finite A.*max \|K\| 1e\+308"):
        LinearModel.from_matrices(J, G, 1e308 * np.eye(2), np.eye(2), np.eye(2), np.eye(1))


@pytest.mark.parametrize("metric", [False, True])
def test_coordinated_motions_modulo_indeterminate_ones_are_mo_orthogonal(metric: bool) -> None:
    """Where ``ker Gᵀ ≠ 0`` the object part Γ_uc is taken ``Mo``-orthogonal to it (a random
    SPD inertia, ``dim ker Gᵀ = 2``, seeded), with and without the unit scales: ``J Γ_qc =
    Gᵀ Γ_uc`` still holds, ``Γ_iᵀ Mo Γ_uc = 0``, and both give one subspace, which is the
    Mo-orthogonal projection of the Euclidean (paper's) one along ``ker Gᵀ``."""
    from geograsp.analysis.ranks import UnitScales, kernels, rigid_body

    rng = np.random.default_rng(7)
    d, t = 6, 8
    G = rng.normal(size=(4, t))
    G = np.vstack([G, rng.normal(size=(2, 4)) @ G])  # rank 4: dim ker Gᵀ = 2
    J = np.hstack([G.T[:, :3] @ rng.normal(size=(3, 3)), rng.normal(size=(t, 2))])
    X = rng.normal(size=(d, d))
    Mo = X @ X.T + d * np.eye(d)
    ker = kernels(J, G, metric=UnitScales.of(J, G, None) if metric else None)
    rb = rigid_body(J, G, ker=ker, Mo=Mo)
    paper = rigid_body(J, G)
    Gi, Gu = rb.Gamma_i, rb.Gamma_uc
    assert Gi.shape[1] == 2 and Gu.shape[1] == paper.Gamma_uc.shape[1] > 0
    assert np.linalg.norm(J @ rb.Gamma_qc - G.T @ Gu) < 1e-12 * np.linalg.norm(G)
    assert np.linalg.norm(Gi.T @ Mo @ Gu) < 1e-12 * np.linalg.norm(Mo)
    P = paper.Gamma_uc
    moved = P - Gi @ np.linalg.solve(Gi.T @ Mo @ Gi, Gi.T @ Mo @ P)
    assert ss.subspace_distance(Gu, np.linalg.qr(moved)[0]) < 1e-12
