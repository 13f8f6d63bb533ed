"""The nonlinear plant's contact law (issue #16): a block between two compliant fingers sticks
while its tangential load is below μ f_n, slips exactly at μ f_n (the anchor moves, and it
unloads elastically from there), and separates when pulled away; a soft finger's torsion is
limited at μ_t f_n on the elliptic surface; hand-derived values."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from geograsp.model import build_model, parse_scene
from geograsp.model.contact_law import SEPARATED, SLIP, STICK
from geograsp.model.plant import build_plant

ROOT = Path(__file__).resolve().parents[1]
K_T, K_N, MU, F_N = 100.0, 1000.0, 0.5, 1.0


def _pinch() -> Any:
    """Two planar fingers at (0, 2) and (2, 2) pressing along ±x on the object at (1, 2); no
    load, so the preload is the squeeze F_N on each normal (the smallest balance)."""
    import yaml

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    data = yaml.safe_load(path.read_text())
    data["squeeze"] = F_N
    for c, n in zip(data["contacts"], ([1.0, 0, 0], [-1.0, 0, 0]), strict=True):
        del c["axes"]
        c.update(normal=n, friction=MU, stiffness=[K_T, K_N], damping=0.0)
    gm = build_model(parse_scene(data, path))
    return gm, build_plant(gm)


def _moved(pl: Any, dx: float, dy: float) -> np.ndarray:
    step = np.zeros(pl.nv)
    step[pl.nv_r :] = [dx, dy, 0.0]  # the object's planar joint: x, y, θ (object axes)
    return pl.integrate(pl.x0, step)


def test_preload_is_the_squeeze() -> None:
    gm, _pl = _pinch()
    assert gm.forces.force_closure
    np.testing.assert_allclose(gm.t_o, [0.0, F_N, 0.0, F_N], atol=1e-6)


@pytest.mark.parametrize("frac", [0.2, 0.9, 1.1, 3.0])
def test_slips_exactly_at_mu_fn(frac: float) -> None:
    gm, pl = _pinch()
    delta = frac * MU * F_N / K_T  # tangential spring load frac · μ f_n
    x = _moved(pl, 0.0, delta)
    law = pl.contact_law(x, np.zeros(pl.nv))
    for i in range(2):
        ft, fn = law.t[2 * i], law.t[2 * i + 1]
        # sliding along y leaves the normal alone: the preload's (F_N to the program's 1e-8)
        assert fn == pytest.approx(gm.t_o[2 * i + 1], rel=1e-12)
        if frac < 1:
            assert law.state[i] == STICK and abs(ft) == pytest.approx(K_T * delta, rel=1e-9)
        else:
            assert law.state[i] == SLIP and abs(ft) == pytest.approx(MU * fn, rel=1e-12)
    if frac < 1:
        assert law.slip is None
        return
    # the anchor moved: at the same pose with the new offsets the force sits on the limit and
    # sticks; moving back by ε unloads it elastically by k_t ε
    assert law.slip is not None
    again = pl.contact_law(x, np.zeros(pl.nv), law.slip)
    assert np.all(again.state == STICK)
    np.testing.assert_allclose(np.abs(again.t[[0, 2]]), MU * again.t[[1, 3]], rtol=1e-12)
    eps = 0.1 * MU * F_N / K_T
    back = pl.contact_law(_moved(pl, 0.0, delta - eps), np.zeros(pl.nv), law.slip)
    np.testing.assert_allclose(np.abs(back.t[[0, 2]]), MU * back.t[[1, 3]] - K_T * eps, rtol=1e-9)


def test_separates_when_pulled_and_carries_no_tension() -> None:
    _gm, pl = _pinch()
    gap = F_N / K_N  # the preload's penetration
    for frac, apart in ((0.5, False), (1.5, True), (20.0, True)):
        law = pl.contact_law(_moved(pl, frac * gap, 0.0), np.zeros(pl.nv))
        # contact 0 (normal +x) is left behind; contact 1 (normal −x) is pressed harder
        assert law.t[3] == pytest.approx(F_N + K_N * frac * gap, rel=1e-9)
        if apart:
            assert law.state[0] == SEPARATED and np.all(law.t[:2] == 0.0)
        else:
            assert law.state[0] == STICK
            # the preload comes from an interior-point solve (tolerance 1e-8 of its scale)
            assert law.t[1] == pytest.approx(F_N - K_N * frac * gap, rel=1e-8)


@pytest.mark.parametrize("frac", [0.5, 0.99, 1.01, 2.0])
def test_torsion_limit_reached_at_the_stated_value(frac: float) -> None:
    """A soft-finger contact of the Baxter hug (torsional friction μ_t [m] as the scene states,
    μ = 0.8) loaded by pure torsion m = frac · μ_t f_n: it sticks below μ_t f_n with m
    unchanged and slips above it with m brought exactly to μ_t f_n (the elliptic surface
    λ = √(‖f_t‖² + (μ m / μ_t)²) / (μ f_n) at f_t = 0); with a tangential load as well it slips
    where the ellipse says, onto the ellipse, with the anchors moving along its normal
    (maximal dissipation: ``Δs ∥ W² t_F``, ``W = diag(1, 1, μ/μ_t)``) and the spring carrying
    the rest (``t_F = t_F^tr − K_FF Δs``). With the torsional stiffness ``k_θ`` unlike ``k_t
    (μ_t/μ)²`` that is not the radial scaling by 1/λ, which had moved the anchors along
    ``(f_t/k_t, m/k_θ)``, 43 times off the ellipse's normal on this contact."""
    import yaml

    path = ROOT / "urdf/scenes/baxter_hug.yaml"
    data = yaml.safe_load(path.read_text())
    mu_t = 0.01
    data["contacts"][0]["torsional_friction"] = mu_t
    gm = build_model(parse_scene(data, path))
    law = build_plant(gm).law
    c = gm.contacts[0]
    assert c.model == "soft_finger" and c.torsional_friction == mu_t
    rows = law.contact_rows[0]
    assert c.roles.normal is not None and c.roles.torsion is not None
    n, tor = rows[c.roles.normal], rows[c.roles.torsion]
    ta, tb = (rows[j] for j in c.roles.tangents)
    fn = 5.0
    t = gm.t_o.copy()
    t[rows] = 0.0
    t[n] = fn
    t[tor] = -frac * mu_t * fn
    out, state, _ = law.limit(t, t, None)
    assert out[n] == pytest.approx(fn)
    if frac < 1:
        assert state[0] == STICK and out[tor] == t[tor]
    else:
        assert state[0] == SLIP and out[tor] == pytest.approx(-mu_t * fn, rel=1e-12)
    assert np.all(state[1:] == STICK)  # the others keep the preload, inside their cones
    # tangential a μ f_n and torsion a μ_t f_n: λ = a √2
    mu = c.friction
    F = [ta, tb, tor]
    K_FF = gm.K[np.ix_(F, F)]
    w2 = np.array([1.0, 1.0, (mu / mu_t) ** 2])
    for a in (0.7, 0.75, 1.5):  # λ = 0.990 sticks, 1.061 and 2.12 slip
        t[ta], t[tb], t[tor] = a * mu * fn, 0.0, a * mu_t * fn
        out, state, slip = law.limit(t, t, None)
        lam = a * np.sqrt(2.0)
        assert state[0] == (SLIP if lam > 1 else STICK)
        if lam <= 1:
            np.testing.assert_array_equal(out[F], t[F])
            continue
        assert slip is not None and out[n] == pytest.approx(fn, rel=1e-12)
        # on the ellipse, the spring carrying the rest, the slip along the ellipse's normal
        on = np.sqrt(out[ta] ** 2 + out[tb] ** 2 + (mu * out[tor] / mu_t) ** 2)
        assert on == pytest.approx(mu * fn, rel=1e-12)
        np.testing.assert_allclose(t[F] - K_FF @ slip[F], out[F], atol=1e-12 * fn)
        normal = w2 * out[F]
        ds = slip[F]
        assert ds @ normal > 0
        np.testing.assert_allclose(
            ds / np.linalg.norm(ds), normal / np.linalg.norm(normal), atol=1e-9
        )


def test_compiled_contact_kinematics_equal_pinocchio_frame_jacobians() -> None:
    """The plant's per-step contact kinematics (the compiled kernels of
    ``geograsp.model.plant_kernel``: one world Jacobian through each body's support columns)
    against ``getFrameJacobian(LOCAL_WORLD_ALIGNED)`` of every contact frame, at
    seeded random states of every shipped scene: the generalized contact force equals
    ``−Σ J_rel,iᵀ D_i(q)ᵀ t_i`` and the damping force ``t(v) − t(0)`` equals ``B D(q) J_rel v``
    (near the reference, so every contact sticks; 1e-9 relative)."""
    import yaml

    from geograsp.model import load_scene

    # and the row layouts no shipped scene has: a complete contact (6 rows, torsion and two
    # rolling moments) and a frictionless one (the normal only) on the Baxter hug
    hug = ROOT / "urdf/scenes/baxter_hug.yaml"
    data = yaml.safe_load(hug.read_text())
    data["contacts"][1].update(model="complete", stiffness=[3000.0, 3000.0, 8000.0, 5, 5, 5])
    data["contacts"][3].update(model="frictionless", stiffness=8000.0)
    del data["contacts"][3]["friction"]
    rng = np.random.default_rng(3)
    scenes = [load_scene(p) for p in sorted((ROOT / "urdf" / "scenes").glob("*.yaml"))]
    for scene in [*scenes, parse_scene(data, hug)]:
        gm = build_model(scene)
        pl = build_plant(gm)
        pl = getattr(pl, "base", pl)  # the full joints (a coupled robot's plant wraps them)
        nc = len(gm.contacts)
        for _ in range(3):
            x = pl.integrate(pl.x0, 1e-5 * rng.standard_normal(pl.nv))
            v = 1e-4 * rng.standard_normal(pl.nv)
            cf = pl.contact_law(x, v)
            still = pl.contact_law(x, np.zeros(pl.nv))
            assert np.all(cf.state == STICK) and np.all(still.state == STICK)
            ref = np.vstack([pl._jrel(i) for i in range(nc)])  # 6 nc × nv
            gen = -ref.T @ cf.world_wrenches(pl.law.row_sum).ravel()
            scale = float(np.abs(gen).max()) or 1.0
            np.testing.assert_allclose(cf.generalized, gen, rtol=0, atol=1e-9 * scale)
            rdot = np.einsum("ra,ra->r", cf.rows, (ref @ v).reshape(nc, 6)[pl.law.row_contact])
            damp = gm.B @ rdot
            np.testing.assert_allclose(
                cf.t - still.t, damp, rtol=0, atol=1e-9 * (float(np.abs(damp).max()) or 1.0)
            )


def test_the_smallest_margin_is_where_it_is_first_reached() -> None:
    """Two contacts that slip (relative margin 0 up to rounding) from samples 1 and 2: the
    run's smallest margin is named at the first of them, sample 1 and contact 1, not where
    the most negative rounding falls (contact 0 at the last sample, -3e-16 against -1e-16)."""
    from geograsp.pipeline.metrics import _Holding, _metrics

    n = 4
    time = np.arange(n) * 0.1
    rel = np.array([[0.5, 0.4], [0.3, -1e-16], [2e-17, -1e-16], [-3e-16, 0.1]])
    state = (rel < 1e-12).astype(np.int8)
    hold = _Holding(state, rel.copy(), rel, np.zeros(n), np.zeros(n))
    z = np.zeros((n, 1))
    m = _metrics(time, z + 1, np.ones(1), z, z, z, None, hold, ("a", "b"))
    assert (m.friction_margin_min_contact, m.friction_margin_min_time) == (1, 0.1)
    assert m.friction_margin_min_relative == -3e-16 and m.first_loss is not None
    assert (m.first_loss.contact, m.first_loss.time) == (1, 0.1)


@pytest.mark.parametrize("model", ["frictionless", "hard_finger"])
def test_a_contact_lifting_off_faster_than_it_relaxes_is_apart(model: str) -> None:
    """A pinch whose object moves away from contact 0 at 0.02 m/s: the contact still
    penetrates (its elastic normal force is the preload) but its damper pulls the normal force
    below zero, so it carries nothing and is counted separated, frictionless or not (it had
    been counted slipping with friction, so a pure lift-off read "slipped", and sticking
    without, while it carried no force); contact 1, pressed harder, sticks."""
    import yaml

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    data = yaml.safe_load(path.read_text())
    data["squeeze"] = 1.0
    for c, n in zip(data["contacts"], ([1.0, 0, 0], [-1.0, 0, 0]), strict=True):
        del c["axes"]
        c.update(normal=n, model=model, damping=0.1)
        c["stiffness"] = [1000.0] if model == "frictionless" else [100.0, 1000.0]
        if model != "frictionless":
            c["friction"] = 0.5
    gm = build_model(parse_scene(data, path))
    pl = build_plant(gm)
    v = np.zeros(pl.nv)
    v[pl.nv_r] = 0.02  # the object along +x, away from contact 0
    law = pl.contact_law(pl.x0, v, None, 1e-3)
    rows0 = law.t[: gm.contacts[0].rows]
    assert gm.t_o[gm.contacts[0].roles.normal] > 0  # penetrating at the pose
    assert np.all(rows0 == 0.0) and law.state[0] == SEPARATED
    assert law.state[1] == STICK


def test_friction_opposes_the_slip_with_unlike_tangential_stiffnesses() -> None:
    """A hard finger of the Baxter hug with tangential stiffnesses 3000 and 1000 N/m, its link
    dragged steadily along (1, 1)/√2: at every slipping step the anchors move along the
    friction force (Coulomb's maximal dissipation: it opposes the relative slip), and once the
    slide is steady the force is along the drag, on the cone. The radial scaling of the trial
    force had left it along K e, atan(3) − 45° = 26.6° off."""
    import yaml

    path = ROOT / "urdf/scenes/baxter_hug.yaml"
    data = yaml.safe_load(path.read_text())
    data["contacts"][1]["stiffness"] = [3000.0, 1000.0, 8000.0]
    gm = build_model(parse_scene(data, path))
    law = build_plant(gm).law
    c = gm.contacts[1]
    rows = law.contact_rows[1]
    ta, tb = (rows[j] for j in c.roles.tangents)
    n = rows[c.roles.normal]
    e = np.array([1.0, 1.0]) / np.sqrt(2.0)
    r, s = np.zeros(gm.t), np.zeros(gm.t)
    for _ in range(6000):  # 0.1 mm a step: 0.6 m, the springs' 60 mm many times over
        r[[ta, tb]] += 1e-4 * e
        el = gm.t_o + gm.K @ (r - s)
        out, state, new = law.limit(el, el, s)
        if new is not None and state[1] == SLIP:
            ds, f = (new - s)[[ta, tb]], out[[ta, tb]]
            assert abs(ds[0] * f[1] - ds[1] * f[0]) <= 1e-9 * np.linalg.norm(ds) * np.linalg.norm(f)
            assert ds @ f > 0
        if new is not None:
            s = new
    assert state[1] == SLIP
    f = out[[ta, tb]]
    assert np.linalg.norm(f) == pytest.approx(c.friction * out[n], rel=1e-12)
    # (the approach to the steady direction is geometric, 1e-3 off after 0.3 m, 3e-6 at 0.6)
    np.testing.assert_allclose(f / np.linalg.norm(f), e, atol=1e-4)
