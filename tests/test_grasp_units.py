"""Unit invariance of the grasp pipeline: the same grasp written in millimetres (and in
milliseconds) gives the same classification, dimensions, verdicts and route, and the closed-loop
spectrum up to the time scale (relative 1e-6; the designs agree to ~1e-13 here).

A change of units with length factor ℓ (1e3: metres → millimetres) and time factor τ (1e3:
seconds → milliseconds), mass in kg throughout, scales each quantity by its dimension
(derived here, independently of the library):

* joint coordinates: revolute ×1, prismatic ×ℓ; object translation ×ℓ, rotation ×1;
* contact rows: a force row's displacement ×ℓ and force ×ℓ/τ², a torsion row's rotation ×1
  and moment ×ℓ²/τ²;
* ``J' = D_c J D_q⁻¹``, ``G' = D_w G D_t⁻¹`` (``D_w``: object force ×ℓ/τ², moment ×ℓ²/τ²),
  passive joints' ``K_q' = ℓ²/τ² D_q⁻¹ K_q D_q⁻¹`` and damping ``ℓ²/τ D_q⁻¹ D D_q⁻¹``,
  ``K' = D_t K D_c⁻¹``, ``B' = τ D_t B D_c⁻¹``, ``M' = ℓ² D⁻¹ M D⁻¹`` (kinetic energy
  ×ℓ²/τ², velocities ×1/τ), so eigenvalues [1/s] scale by 1/τ.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from geograsp import subspace as ss
from geograsp.analysis.analyze import analyze
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.synthesis import synthesize
from geograsp.model import build_model, load_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "urdf" / "scenes").glob("*.yaml"))


def rescaled(lin: LinearModel, gm, ell: float, tau: float) -> LinearModel:  # type: ignore[no-untyped-def]
    model = gm.robot.model
    prismatic = np.zeros(model.nv, dtype=bool)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nv == 1 and "P" in joint.shortname().replace("Planar", ""):
            prismatic[joint.idx_v] = True
    if gm.actuation is not None:  # a model coordinate moves joints of one kind (mimic pairs)
        prismatic = np.array([prismatic[np.abs(c) > 0].any() for c in gm.actuation.T.T])
    Dq = np.where(prismatic, ell, 1.0)
    planar = lin.d == 3
    # object coordinates: translations first (x, y[, z]), then rotations
    n_tr = 2 if planar else 3
    Du = np.array([ell] * n_tr + [1.0] * (lin.d - n_tr))
    Dw = np.array([ell / tau**2] * n_tr + [ell**2 / tau**2] * (lin.d - n_tr))
    Dc, Dt = [], []
    for c in gm.contacts:
        for row in c.directions:  # a twist/wrench direction: a torsion row has no linear part
            torsion = bool(np.allclose(row[:3], 0.0))
            Dc.append(1.0 if torsion else ell)
            Dt.append(ell**2 / tau**2 if torsion else ell / tau**2)
    Dc_, Dt_ = np.array(Dc), np.array(Dt)
    D = lambda v: np.diag(v)  # noqa: E731
    iD = lambda v: np.diag(1.0 / v)  # noqa: E731
    return LinearModel.from_matrices(
        J=D(Dc_) @ lin.J @ iD(Dq),
        G=D(Dw) @ lin.G @ iD(Dt_),
        K=D(Dt_) @ lin.K @ iD(Dc_),
        B=tau * D(Dt_) @ lin.B @ iD(Dc_),
        Mh=ell**2 * iD(Dq) @ lin.Mh @ iD(Dq),
        Mo=ell**2 * iD(Du) @ lin.Mo @ iD(Du),
        # passive joints: potential energy ×ℓ²/τ², dissipated power ×ℓ²/τ³
        K_q=None if lin.K_q is None else ell**2 / tau**2 * iD(Dq) @ lin.K_q @ iD(Dq),
        D_q=None if lin.D_q is None else ell**2 / tau * iD(Dq) @ lin.D_q @ iD(Dq),
        B_in=lin.B_in,
        prismatic=lin.prismatic,
        length=None if lin.length is None else ell * lin.length,
    )


def _summary(lin: LinearModel, sizes: list[int]):  # type: ignore[no-untyped-def]
    a = analyze(lin, sizes, repair=True)
    cl = a.classification
    dims = (
        cl.dim_ker_J,
        cl.dim_ker_JT,
        cl.dim_ker_G,
        cl.dim_ker_GT,
        cl.dim_ker_JT_cap_ker_G,
        a.internal.dim,
        a.rigid.dim_coordinated,
        a.rigid.Gamma_r.shape[1],
        a.rigid.Gamma_i.shape[1],
    )
    verdicts = (a.H1.holds, a.H2.holds, a.damping.holds, a.by_H2, a.by_Vstar, a.solvable)
    ctrl = synthesize(lin, a, allow_repair=True, sizes=sizes)
    return dims, verdicts, ctrl.route, ctrl.eigenvalues


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
@pytest.mark.parametrize(
    ("ell", "tau"),
    [(1e3, 1.0), (1e3, 1e3), (1e-3, 1.0), (1e6, 1.0)],
    ids=["mm", "mm-ms", "km", "um"],
)
def test_same_grasp_in_other_units(path: Path, ell: float, tau: float) -> None:
    """In kilometres and in micrometres too (the rank decisions are made on J and G scaled to
    one unit: on J and G as they are, the Baxter hug's soft fingers, torsion rows in rad beside
    force rows in m, had an ambiguous rank of J in km and µm, the paper's robot in µm). In µm
    ``panda_soft_roll``'s closed loop had been another (11 % away): its V*, mapped out to the
    model's coordinates and back, moved by 5e-9 and the friend computed again on it changed by
    2 %; the synthesis now takes V* in its own design basis."""
    gm = build_model(load_scene(path))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    d1, v1, r1, ev1 = _summary(lin, sizes)
    d2, v2, r2, ev2 = _summary(rescaled(lin, gm, ell, tau), sizes)
    assert d2 == d1
    assert v2 == v1
    assert r2 == r1
    # eigenvalues [1/time]: ×1/τ; compared relative to the spectrum's own size
    scale = float(np.max(np.abs(ev1)))
    assert ss.spectrum_error(ev2 * tau / scale, ev1 / scale) < 1e-6


@pytest.mark.parametrize(("scene", "ell"), [("panda_embrace", 1e6), ("allegro_fingertips", 1e-3)])
def test_the_formed_loop_check_is_unit_free(scene: str, ell: float) -> None:
    """The synthesis' check of the loop it forms measures stability against the design
    coordinates' ‖Â‖: in micrometres (or kilometres) the model's ‖A‖ is 1e6–1e7 times that, and
    a loop at −15.5 s⁻¹ had been refused as "not left of −1e-8 ‖A‖". The design and its
    spectrum are those of SI units."""

    gm = build_model(load_scene(ROOT / "urdf/scenes" / f"{scene}.yaml"))
    sizes = [c.rows for c in gm.contacts]
    si = gm.linearize()
    c_si = synthesize(si, analyze(si, sizes), sizes=sizes)
    lin = rescaled(si, gm, ell, 1.0)
    c = synthesize(lin, analyze(lin, sizes), sizes=sizes)
    assert c.spectral_abscissa() == pytest.approx(c_si.spectral_abscissa(), rel=1e-6)
    formed = np.linalg.eigvals(c.augmented()[0])
    assert float(formed.real.max()) == pytest.approx(c.spectral_abscissa(), rel=1e-6)
    # and the controller's own check agrees with the synthesis in every unit (it had measured
    # against the model's ‖A‖ and refused the micrometre design)
    assert c.check() and c_si.check()


@pytest.mark.parametrize("ell", [1e3, 1e-2])
def test_a_newton_of_squeeze_does_not_depend_on_the_length_unit(ell: float) -> None:
    """The default squeeze direction of the Baxter hug (soft fingers: torsion rows in N·m) is
    of unit size with moments counted over the grasp's stated length ``ℓ_s``; in millimetres
    (or hectometres) it is the same physical internal force of one newton, written
    in that unit system: force rows ×ℓ/ℓ (N → kg·mm/s², then per new newton-unit), moment rows
    ×ℓ²/ℓ. Normalizing the rows as they are (N beside N·m) had made the direction depend on
    the unit: in mm its moment rows weigh 1e3 times more."""
    from geograsp.analysis.controller import reference_direction
    from geograsp.analysis.forces import internal_forces
    from geograsp.analysis.ranks import UnitScales

    gm = build_model(load_scene(ROOT / "urdf/scenes/baxter_hug.yaml"))
    lin = gm.linearize()
    mom = gm.moment_rows()
    assert mom.any()
    Dt = np.where(mom, ell**2, ell)
    out = []
    for scale, model in ((1.0, lin), (ell, rescaled(lin, gm, ell, 1.0))):
        metric = UnitScales.of(model.J, model.G, model.prismatic, length=model.length)
        W = internal_forces(model.J, model.G, model.K, metric=metric).basis
        w = np.where(mom, 1.0 / (gm.forces.length * scale), 1.0)
        inward = gm.inward() * np.where(mom, scale**2, scale)
        y = reference_direction(model, W, inward, weights=w)
        d = W @ y
        assert np.linalg.norm(w * d) == pytest.approx(1.0, rel=1e-12)
        out.append(d)
    np.testing.assert_allclose(out[1], Dt / ell * out[0], rtol=0, atol=1e-8)


@pytest.mark.parametrize("arm", [0.0, 1e-17, 1e-12, 1e-6, 1e-3])
def test_forces_through_the_object_origin_do_not_set_the_length(arm: float) -> None:
    """A grasp whose only contact sits (almost) at the object origin: its moment arms about
    the origin are rounding noise, and a length read from them alone (1e-16) erased the moment
    rows of J̃ and the rotations of G̃: dims 3/3 at an arm of 1e-17, "ambiguous rank of J" at
    1e-6. The length is the larger of G's and J's arms, and the answer is the unscaled one."""
    from geograsp.analysis.ranks import UnitScales, classify, kernels

    rng = np.random.default_rng(0)
    J = rng.standard_normal((6, 6)) * np.array([0.3] * 3 + [1.0] * 3)[:, None]
    p = arm * np.array([1.0, -0.5, 0.3])
    px = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    G = np.block([[np.eye(3), np.zeros((3, 3))], [px, np.eye(3)]])
    m = UnitScales.of(J, G, None)
    assert m.length > 0.1
    assert classify(J, G, ker=kernels(J, G, metric=m)) == classify(J, G)


def test_an_actuator_of_a_prismatic_coordinate_has_its_scale() -> None:
    """``q_in``: each actuator takes the scale of the coordinates it drives (ℓ for a
    prismatic one), whatever ℓ is (zeros of ``B_in`` had counted as 1, so below ℓ = 1 every
    actuator read 1)."""
    from geograsp.analysis.ranks import UnitScales

    J = np.ones((3, 3))
    G = np.vstack([np.eye(3), np.zeros((3, 3))])  # three force rows on a free object
    B_in = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])  # coordinate 1 passive
    for ell in (0.05, 20.0):
        m = UnitScales.of(J, G, np.array([False, False, True]), B_in, ell)
        np.testing.assert_array_equal(m.q_in, [1.0, ell])


def _verdicts(lin: LinearModel, sizes: list[int]):  # type: ignore[no-untyped-def]
    a = analyze(lin, sizes, repair=False)
    cl = a.classification
    dims = (cl.dim_ker_J, cl.dim_ker_JT, cl.dim_ker_G, cl.dim_ker_GT, a.internal.dim)
    return dims, (a.H1.holds, a.H2.holds, a.damping.holds, a.by_H2, a.by_Vstar), a


@pytest.mark.parametrize("seed", [22, 29, 92, 125])
def test_fuzzed_grasp_verdicts_do_not_depend_on_the_length_unit(seed: int) -> None:
    """Fuzzed grasps (``tests/fuzz_analysis.py``) in millimetres keep their dimensions and
    verdicts. Seeds 22 and 29 (planar, one contact) fail H1 (``ker Gᵀ ≠ 0``): Γ_uc, defined
    only modulo ``ker Gᵀ``, had been taken Euclidean-orthogonal to it, which mixes metres and
    radians, and H2 held in metres (residual 1e-16) and failed in millimetres (0.5); it is now
    ``Mo``-orthogonal (the kinetic-energy metric), checked here in millimetres, where ``Mo =
    diag(1, 1, 1e6)`` (in metres it is I). Seeds 92 and 125 have soft fingers whose torsion
    damping alone is not proportional: ``‖B − βK‖_F`` weighed torsion entries 1e-6 of force
    entries in millimetres, and proportional damping (so Theorem 1) held there, not in
    metres."""
    from fuzz_analysis import random_scene

    from geograsp.model.scene import parse_scene

    data, path = random_scene(seed)
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    mm = rescaled(lin, gm, 1e3, 1.0)
    d1, v1, _ = _verdicts(lin, sizes)
    d2, v2, a2 = _verdicts(mm, sizes)
    assert d2 == d1
    assert v2 == v1
    Gi, Gu = a2.rigid.Gamma_i, a2.rigid.Gamma_uc
    if Gi.shape[1] and Gu.shape[1]:
        assert np.linalg.norm(Gi.T @ mm.Mo @ Gu) <= 1e-12 * np.linalg.norm(mm.Mo, 2)


def test_tracked_coordinates_are_a_projection_free_of_units() -> None:
    """``Y = (WᵀK⁻¹W)⁻¹WᵀK⁻¹`` projects onto ``im W`` orthogonally in the compliance metric:
    ``Y W = I``, and under a change of units (forces ``D_t``, displacements ``D_c``, with
    ``D_t D_c`` one factor on every row: work) the projector ``W Y`` maps covariantly,
    ``P' = D_t P D_t⁻¹``; the Euclidean one ``W Wᵀ`` does not (derived here on a random SPD
    stiffness and a 3-dimensional subspace of 8 rows, seeded)."""
    from geograsp.analysis.controller import tracked_map

    rng = np.random.default_rng(3)
    X = rng.normal(size=(8, 8))
    K = X @ X.T + 8 * np.eye(8)
    W = np.linalg.qr(rng.normal(size=(8, 3)))[0]
    Y = tracked_map(K, W)
    assert np.allclose(Y @ W, np.eye(3), atol=1e-12)
    ell = 1e3
    Dt = np.where(np.arange(8) % 4 == 3, ell**2, ell)  # every fourth row a moment
    Dc = ell**2 / Dt
    K2 = Dt[:, None] * K / Dc[None, :]
    W2 = np.linalg.qr(Dt[:, None] * W)[0]
    P, P2 = W @ Y, W2 @ tracked_map(K2, W2)
    mapped = Dt[:, None] * P / Dt[None, :]
    assert np.linalg.norm(P2 - mapped) <= 1e-9 * np.linalg.norm(mapped)
    euclid = Dt[:, None] * (W @ W.T) / Dt[None, :]
    assert np.linalg.norm(W2 @ W2.T - euclid) > 1e-2 * np.linalg.norm(euclid)


@pytest.mark.parametrize("seed", [81, 204, 228])
def test_fuzzed_grasp_design_does_not_depend_on_the_length_unit(seed: int) -> None:
    """Fuzzed grasps whose damping is not proportional, so that their internal forces leave
    the reachable ones while the grasp moves, get the same closed loop in millimetres
    (spectrum relative 1e-6; measured 4e-13–5e-9). The integrator had weighed the tracked
    coordinates by the Euclidean projection ``Wᵀ e_ti``: abscissas −1.55 against −236 s⁻¹
    (81), −34.8 against −1.39 (228), and no design at all in millimetres (204); they are now
    the compliance-metric projection (:func:`~geograsp.analysis.controller.tracked_map`)."""
    from fuzz_analysis import random_scene

    from geograsp.model.scene import parse_scene

    data, path = random_scene(seed)
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    _, _, _, ev1 = _summary(lin, sizes)
    _, _, _, ev2 = _summary(rescaled(lin, gm, 1e3, 1.0), sizes)
    scale = float(np.max(np.abs(ev1)))
    assert ss.spectrum_error(ev2 / scale, ev1 / scale) < 1e-6


def test_the_stiffness_repair_is_the_same_grasp_in_millimetres() -> None:
    """A fuzzed Panda grasp with complete and soft-finger contacts (seed 268) whose H2 fails:
    its repaired stiffness, written in millimetres, is the metre one (the objective and floors
    are measured with moment rows over the grasp's length). It had been a 50 % change in
    metres and 0.01 % in millimetres, 45 times apart once mapped back."""
    import fuzz_analysis

    from geograsp.model import parse_scene

    data, path = fuzz_analysis.random_scene(268)
    gm = build_model(parse_scene(data, path))
    si = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    mm = rescaled(si, gm, 1e3, 1.0)
    r_si = analyze(si, sizes, repair=True).repair
    r_mm = analyze(mm, sizes, repair=True).repair
    assert r_si is not None and r_mm is not None and r_si.K is not None and r_mm.K is not None
    assert r_mm.relative_change == pytest.approx(r_si.relative_change, rel=1e-6)
    # K maps as the original does (rescaled: K_mm = diag(Dt) K diag(1/Dc))
    tor = np.array([np.allclose(r[:3], 0.0) for c in gm.contacts for r in c.directions])
    Dc, Dt = np.where(tor, 1.0, 1e3), np.where(tor, 1e6, 1e3)
    np.testing.assert_allclose(mm.K, Dt[:, None] * si.K / Dc[None, :], rtol=1e-12)
    back = r_mm.K / Dt[:, None] * Dc[None, :]
    np.testing.assert_allclose(back, r_si.K, atol=1e-6 * np.abs(r_si.K).max())


def test_no_feedback_verdict_is_the_same_in_any_time_unit() -> None:
    """The PBH test behind "no feedback stabilizes the grasp" on a fuzzed Allegro grasp
    (tests/fuzz_analysis.py seed 176) in ks, s, 0.1 s and ms: the same verdict, no mode called
    unmovable, and the V* route's design stable, with the same spectrum, in each. The inputs
    of the design coordinates are unit-free while ``Â`` is in 1/s, so against ``[Â − λI, B̂]``
    the distance of a slow mode grew with the time unit (7e-11 in ks, 2.4e-9 in s: "unmovable",
    refused; 1e-6 in ms); ``B̂`` is now taken at the size of ``Â`` (1e-3 in every unit). Before,
    10 of the 300 fuzzed grasps had changed verdict between s and ms; 1 does now (seed 84, which
    also changes between m and mm)."""
    from fuzz_analysis import random_scene

    from geograsp.model import parse_scene

    data, path = random_scene(176)
    gm = build_model(parse_scene(data, path))
    si = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    verdicts, abscissae = [], []
    for tau in (1e-3, 1.0, 10.0, 1e3):
        lin = rescaled(si, gm, 1.0, tau)
        a = analyze(lin, sizes)
        verdicts.append((a.by_H2, a.by_Vstar, a.vstar.unmovable.size))
        ctrl = synthesize(lin, a, sizes=sizes)
        assert ctrl.route == "vstar" and ctrl.check()
        abscissae.append(ctrl.spectral_abscissa() * tau)  # [1/s]
    assert verdicts == [(False, True, 0)] * 4, verdicts
    # the same loop in every unit (the LQR's Riccati equation solved in the loop's own time
    # unit: in the model's, the margin search had met other margins, −4.9 s⁻¹ in seconds
    # against −78.9 in tenths of a second and none at all in ks)
    np.testing.assert_allclose(abscissae, abscissae[0], rtol=1e-6)


def test_a_lighter_fully_actuated_robot_keeps_its_v_star_verdict() -> None:
    """The Panda embrace with the arm's inertia 1e-6 of its own: a fully actuated robot's mass
    matrix is a feedback and input transformation away, so V* and what the inputs reach do not
    change. It had called four modes at 0 unmovable and refused the V* route (then repaired
    the stiffness); the test now measures the same distances as for the real arm."""
    gm = build_model(load_scene(ROOT / "urdf/scenes/panda_embrace.yaml"))
    L0 = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    L1 = LinearModel.from_matrices(
        J=L0.J,
        G=L0.G,
        K=L0.K,
        B=L0.B,
        Mh=L0.Mh * 1e-6,
        Mo=L0.Mo,
        prismatic=L0.prismatic,
        length=L0.length,
        contact_rows=L0.contact_rows,
    )
    a0, a1 = analyze(L0, sizes), analyze(L1, sizes)
    assert a0.by_Vstar and a1.by_Vstar and not a1.vstar.unmovable.size
    assert synthesize(L1, a1, sizes=sizes).route == "vstar"


def test_a_controllers_invariance_residual_does_not_depend_on_the_time_unit() -> None:
    """One controller of the Panda embrace, its gain perturbed off S (a residual of 5e-9 in
    seconds, below the 1e-8 of ``Controller.check``), written in ms and in ks: the same closed
    loop, so the same residual (to 1 %: the residual is itself 5e-9 of the loop). In the
    model's coordinates, whose ``‖A‖`` mixes 1/s² and 1/s blocks, it had read 3e-5 in ms
    (failing the check) and 4e-12 in ks."""
    from geograsp.analysis.controller import invariance_residual

    gm = build_model(load_scene(ROOT / "urdf/scenes/panda_embrace.yaml"))
    si = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    ctrl = synthesize(si, analyze(si, sizes), sizes=sizes)
    m = si.nv + si.d
    dF = np.random.default_rng(0).standard_normal(ctrl.F.shape)
    F = ctrl.F + 5e-9 / invariance_residual(si, ctrl.F + dF, ctrl.S) * dF
    r_si = invariance_residual(si, F, ctrl.S)
    assert 1e-9 < r_si < 1e-8
    for tau in (1e3, 1e-3):  # times in ms, ks: velocities over tau, torques over tau²
        lin = rescaled(si, gm, 1.0, tau)
        Dx = np.concatenate([np.ones(m), np.full(m, 1 / tau)])
        F_t = F / Dx[None, :] / tau**2
        S_t = np.linalg.qr(Dx[:, None] * ctrl.S)[0]
        loop = np.sort_complex(np.linalg.eigvals(lin.A + lin.B_tau @ F_t) * tau)
        same = np.sort_complex(np.linalg.eigvals(si.A + si.B_tau @ F))
        assert np.abs(loop - same).max() <= 1e-9 * np.abs(same).max()
        assert invariance_residual(lin, F_t, S_t) == pytest.approx(r_si, rel=1e-2)


@pytest.mark.parametrize("ell", [1e-3, 1e6])
def test_moment_rows_are_found_through_rounding_in_g(ell: float) -> None:
    """The Baxter hug in km and in µm with its torsion rows' force part in G at 1e-16 of
    ``max |G|`` instead of exactly zero (a change of G of 7e-17): the same two moment rows, the
    same classification and H2 verdict as the exact G. Found by exact zeros, they had been
    missed and the analysis raised 'ambiguous rank of J'."""
    from geograsp.analysis.ranks import UnitScales

    gm = build_model(load_scene(ROOT / "urdf/scenes/baxter_hug.yaml"))
    sizes = [c.rows for c in gm.contacts]
    L = rescaled(gm.linearize(), gm, ell, 1.0)
    torsion = np.array([bool(np.allclose(r[:3], 0.0)) for c in gm.contacts for r in c.directions])
    G = L.G.copy()
    G[:3, torsion] += 1e-16 * np.abs(G).max()
    Ln = LinearModel.from_matrices(
        J=L.J,
        G=G,
        K=L.K,
        B=L.B,
        Mh=L.Mh,
        Mo=L.Mo,
        prismatic=L.prismatic,
        length=L.length,
        contact_rows=L.contact_rows,
    )
    exact = UnitScales.of(L.J, L.G, L.prismatic, length=L.length)
    near = UnitScales.of(Ln.J, Ln.G, Ln.prismatic, length=Ln.length)
    assert np.array_equal(exact.c, near.c) and int((near.c != 1).sum()) == 2
    a0, a1 = analyze(L, sizes), analyze(Ln, sizes)
    assert a0.classification == a1.classification and a0.by_H2 == a1.by_H2
