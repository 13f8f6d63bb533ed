"""The contact law's return mapping never creates energy, with damping, coupled stiffness and
separation; rolling moments are limited at ρ f_n and forgotten at separation (issue #16).

The law is driven directly: a displacement path ``r(t)`` on one contact's rows, the trial rows
``elastic = t_o + K (r − s)``, ``t = elastic + B ṙ`` and the limit with the step ``dt``, as the
plant does each step. The contact's stored energy is ``U = ½ elᵀ K⁻¹ el`` (convex in the elastic
displacement, gradient the elastic force; on a diagonal stiffness the normal row's is
``½ max(el_n, 0)² / k_n``: no energy once apart). For the law to be passive the work done on
the contact must cover the stored energy at every step, ``Σ f_k · Δr_k ≥ U_k − U_0``: the spring
and damper are stepped backward (implicitly), the slider dissipates ``f · Δs ≥ 0``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from geograsp.model import build_model, parse_scene
from geograsp.model.contact_law import SEPARATED, SLIP, STICK
from geograsp.model.plant import build_plant

ROOT = Path(__file__).resolve().parents[1]
DT = 1e-3


def _hug(coupled: bool, beta: float) -> Any:
    """The Baxter hug with damping ``B = β K``; contact 0 (soft finger: fx fy fz mz) with a
    coupled SPD stiffness when ``coupled``, contact 1 a complete contact (6 rows)."""
    import yaml

    path = ROOT / "urdf/scenes/baxter_hug.yaml"
    data = yaml.safe_load(path.read_text())
    for c in data["contacts"]:
        c["damping"] = beta
    if coupled:
        rng = np.random.default_rng(5)
        s = np.sqrt([3000.0, 3000.0, 8000.0, 5.0])
        Q = rng.standard_normal((4, 4))
        Q = 0.25 * (Q + Q.T) / np.linalg.norm(Q + Q.T, 2)  # ‖Q‖ = 0.25: SPD, well coupled
        data["contacts"][0]["stiffness"] = (s[:, None] * (np.eye(4) + Q) * s[None, :]).tolist()
    data["contacts"][1].update(model="complete", stiffness=[3000.0, 3000.0, 8000.0, 5, 5, 5])
    gm = build_model(parse_scene(data, path))
    return gm, build_plant(gm).law


def _drive(gm: Any, law: Any, i: int, path: np.ndarray, diagonal: bool) -> tuple[Any, ...]:
    """Step contact ``i``'s rows along ``path`` (steps × rows) from zero; the work done on it,
    its stored energy and its states at every step."""
    rows = law.contact_rows[i]
    Kc = gm.K[np.ix_(rows, rows)]
    Kinv = np.linalg.inv(Kc)
    n = gm.contacts[i].roles.normal

    def energy(el: np.ndarray) -> float:
        if diagonal:  # the normal spring stores nothing once apart
            e = el.copy()
            e[n] = max(e[n], 0.0)
            return 0.5 * float(e @ Kinv @ e)
        return 0.5 * float(el @ Kinv @ el)

    r = np.zeros(gm.t)
    slip: np.ndarray | None = None
    work, stored, states = [0.0], [energy(gm.t_o[rows])], []
    prev = np.zeros(len(rows))
    for p in path:
        r[rows] = p
        rdot = np.zeros(gm.t)
        rdot[rows] = (p - prev) / DT
        elastic = gm.t_o + gm.K @ (r - (0.0 if slip is None else slip))
        t = elastic + gm.B @ rdot
        out, state, new = law.limit(t, elastic, slip, DT)
        if new is not None:
            slip = new
        work.append(work[-1] + float(out[rows] @ (p - prev)))
        el = gm.t_o + gm.K @ (r - (0.0 if slip is None else slip))
        stored.append(energy(el[rows]))
        states.append(int(state[i]))
        prev = p
    return np.array(work), np.array(stored), np.array(states)


def _path(rng: np.random.Generator, amplitude: np.ndarray, steps: int) -> np.ndarray:
    """A smooth random path (steps × rows): three sines a row, 5–20 Hz (ω β ≈ 0.3–1.3 at
    β = 0.01)."""
    tt = np.arange(1, steps + 1) * DT
    out = np.zeros((steps, amplitude.size))
    for k in range(amplitude.size):
        for _ in range(3):
            f, ph = rng.uniform(5.0, 20.0), rng.uniform(0, 2 * np.pi)
            out[:, k] += amplitude[k] / 3 * (np.sin(2 * np.pi * f * tt + ph) - np.sin(ph))
    return out


def _amplitudes(gm: Any, law: Any, i: int, factor: float) -> tuple[np.ndarray, float, np.ndarray]:
    """Displacement amplitudes of contact ``i``'s rows that load its tangents and torsion to
    ``factor`` times their limits at the preload (zero on the normal), the preload's normal
    force [N] and the rows' diagonal stiffness."""
    c = gm.contacts[i]
    rows = law.contact_rows[i]
    k = np.diag(gm.K[np.ix_(rows, rows)])
    fn = float(gm.t_o[rows][c.roles.normal])
    amp = np.zeros(len(rows))
    tangents = list(c.roles.tangents)
    amp[tangents] = factor * c.friction * fn / k[tangents]
    amp[c.roles.torsion] = factor * c.torsional_friction * fn / k[c.roles.torsion]
    return amp, fn, k


@pytest.mark.parametrize("coupled", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_slipping_with_damping_creates_no_energy(coupled: bool, seed: int) -> None:
    """Contact 0 (soft finger) dragged and twisted to ~2 times its limits, its normal kept
    pressed, damping β = 0.01 s (the damper's force ~ the spring's at these rates): it slips
    often, and the work done on it always covers its stored energy (1e-9 of the work's scale)."""
    gm, law = _hug(coupled, 0.01)
    c = gm.contacts[0]
    amp, fn, k = _amplitudes(gm, law, 0, 2.0)
    amp[c.roles.normal] = 0.3 * fn / k[c.roles.normal]  # ±30 % of the preload: never apart
    path = _path(np.random.default_rng(seed), amp, 400)
    path[:, c.roles.normal] = np.abs(path[:, c.roles.normal])  # pressing harder only
    work, stored, states = _drive(gm, law, 0, path, diagonal=False)
    assert (states == SLIP).sum() > 50 and (states == STICK).sum() > 10
    scale = float(np.abs(np.diff(work)).sum())
    assert np.all(work - (stored - stored[0]) >= -1e-9 * scale)


@pytest.mark.parametrize("seed", [0, 1])
def test_separating_and_touching_again_creates_no_energy(seed: int) -> None:
    """Contact 2 (soft finger, diagonal stiffness) pulled apart and pressed again while it is
    dragged: it separates, slips and sticks, and stays passive (the normal spring stores
    nothing once apart, the friction springs are unloaded at separation)."""
    gm, law = _hug(False, 0.01)
    c = gm.contacts[2]
    amp, fn, k = _amplitudes(gm, law, 2, 2.0)
    path = _path(np.random.default_rng(seed), amp, 600)
    tt = np.arange(1, 601) * DT
    path[:, c.roles.normal] = -1.5 * fn / k[c.roles.normal] * np.sin(2 * np.pi * 5 * tt) ** 2
    work, stored, states = _drive(gm, law, 2, path, diagonal=True)
    assert {STICK, SLIP, SEPARATED} <= set(states.tolist())
    scale = float(np.abs(np.diff(work)).sum())
    assert np.all(work - (stored - stored[0]) >= -1e-9 * scale)


def test_coupled_stiffness_slip_lands_on_the_limit_surface() -> None:
    """With a stiffness that couples the normal row to the friction rows, a slip moves the
    normal force too; the limited force lies on the limit surface at the normal force it ends
    with (λ = 1), and the same pose with the new anchors sticks with that same force."""
    gm, law = _hug(True, 0.0)
    c = gm.contacts[0]
    rows = law.contact_rows[0]
    cn = law.cones
    fn0, k = float(gm.t_o[rows][c.roles.normal]), np.diag(gm.K[np.ix_(rows, rows)])
    mu, mu_t = c.friction, c.torsional_friction
    scale = np.array([2 * mu * fn0, 2 * mu * fn0, 0.3 * fn0, 2 * mu_t * fn0]) / k
    rng = np.random.default_rng(11)
    slips = 0
    for _ in range(20):
        r = np.zeros(gm.t)
        r[rows] = rng.standard_normal(4) * scale
        r[rows[c.roles.normal]] = abs(r[rows[c.roles.normal]])
        elastic = gm.t_o + gm.K @ r
        out, state, slip = law.limit(elastic, elastic, None)
        if state[0] != SLIP:
            continue
        slips += 1
        fn, ft = cn.parts(out)
        assert ft[0] == pytest.approx(c.friction * fn[0], rel=1e-12)
        again = gm.t_o + gm.K @ (r - slip)
        np.testing.assert_allclose(again, out, rtol=0, atol=1e-12 * np.abs(out).max())
        assert law.limit(again, again, slip)[1][0] == STICK
    assert slips >= 10


@pytest.mark.parametrize("frac", [0.5, 0.99, 1.01, 2.0])
def test_rolling_moment_limited_at_rho_fn(frac: float) -> None:
    """A complete contact loaded by a pure rolling moment ``m = frac · ρ f_n`` sticks below
    ``ρ f_n`` with ``m`` unchanged and slips (tips) above it, ``m`` brought exactly to ``ρ f_n``
    (the elliptic surface with weight μ / ρ on the rolling moments)."""
    gm, law = _hug(False, 0.0)
    c = gm.contacts[1]
    assert c.model == "complete" and len(c.roles.rolling) == 2
    rows = law.contact_rows[1]
    n, m0 = rows[c.roles.normal], rows[c.roles.rolling[0]]
    fn = 5.0
    t = gm.t_o.copy()
    t[rows] = 0.0
    t[n] = fn
    t[m0] = frac * c.rolling_limit * fn
    out, state, _ = law.limit(t, t, None)
    assert out[n] == pytest.approx(fn)
    if frac < 1:
        assert state[1] == STICK and out[m0] == t[m0]
    else:
        assert state[1] == SLIP and out[m0] == pytest.approx(c.rolling_limit * fn, rel=1e-12)


def test_rolling_moment_vanishes_with_the_normal_force_and_is_forgotten_apart() -> None:
    """A complete contact turned about a tangent axis, then unloaded: its rolling moment stays
    within ρ f_n, so it goes to zero with the normal force (no jump at separation); pulled
    apart and pressed back at the same turn, it carries no rolling moment (the anchors moved
    while apart: it does not remember the rotation)."""
    gm, law = _hug(False, 0.0)
    c = gm.contacts[1]
    rows = law.contact_rows[1]
    n, m0 = rows[c.roles.normal], rows[c.roles.rolling[0]]
    fn0 = float(gm.t_o[n])
    k_n, k_r = gm.K[n, n], gm.K[m0, m0]
    r = np.zeros(gm.t)
    r[m0] = 0.5 * c.rolling_limit * fn0 / k_r  # half the limit at the preload
    slip = None
    for depth in np.linspace(0.0, 1.2, 25):  # from the preload to apart
        r[n] = -depth * fn0 / k_n
        el = gm.t_o + gm.K @ (r - (0.0 if slip is None else slip))
        out, state, new = law.limit(el, el, slip)
        slip = new if new is not None else slip
        assert abs(out[m0]) <= c.rolling_limit * out[n] * (1 + 1e-12)
    assert state[1] == SEPARATED and np.all(out[rows] == 0.0)
    r[n] = 0.0  # pressed back to the preload, still turned
    el = gm.t_o + gm.K @ (r - slip)
    out, state, _ = law.limit(el, el, slip)
    assert state[1] == STICK and out[n] == pytest.approx(fn0)
    assert abs(out[m0]) <= 1e-12 * fn0 * c.rolling_limit


def _strongly_coupled() -> tuple[Any, Any, np.ndarray]:
    """The hug with contact 0's stiffness coupling its normal to its first tangent at 0.9 of
    the largest an SPD matrix allows (the limit surface can be left by the normal force's
    drop during a slip)."""
    from geograsp.model.contact_law import ContactLaw

    gm, _ = _hug(False, 0.0)
    rows = np.arange(4)  # contact 0's rows come first
    K = gm.K.copy()
    Kc = np.diag([3000.0, 3000.0, 8000.0, 5.0])
    Kc[0, 2] = Kc[2, 0] = 0.9 * np.sqrt(3000.0 * 8000.0)
    K[np.ix_(rows, rows)] = Kc
    return gm, ContactLaw.of(gm.contacts, gm.t_o, K, False), K


def test_a_strongly_coupled_slip_never_leaves_the_limit_surface() -> None:
    """Tangential loads either way along the coupled axis: the limited force is on or inside
    the surface with a pressing normal force, or zero (the slip that would unload the contact
    separates it); never a friction force beside no normal force (it had been (8, 0, 0, 0)
    for an elastic (20, 0, 10, 0), and λ = 1.015 for (8.1, 0, 10, 0))."""
    gm, law, _K = _strongly_coupled()
    c = gm.contacts[0]
    for ftx in np.linspace(-25.0, 25.0, 51):
        el = gm.t_o.copy()
        el[:4] = [ftx, 0.0, 10.0, 0.0]
        out, state, _ = law.limit(el, el, None)
        fn, ft = law.cones.parts(out)
        if state[0] == SEPARATED:
            assert np.all(out[:4] == 0.0)
        else:
            assert fn[0] > 0 and ft[0] <= c.friction * fn[0] * (1 + 1e-12)


def test_a_coupled_contact_pulled_apart_stays_apart() -> None:
    """Separated by its normal force with the friction springs unloaded: at the same pose with
    the moved anchors it is still apart and carries nothing (the anchors' move had lifted the
    normal force back to +1.07 N, with energy stored and no work done)."""
    gm, law = _hug(True, 0.0)
    rows = law.contact_rows[0]
    Kc = gm.K[np.ix_(rows, rows)]
    c = gm.contacts[0]
    fn0 = float(gm.t_o[rows][c.roles.normal])
    mu, mu_t = c.friction, c.torsional_friction
    scale = np.array([2 * mu * fn0, 2 * mu * fn0, 1.5 * fn0, 2 * mu_t * fn0]) / np.diag(Kc)
    rng = np.random.default_rng(4)
    apart = 0
    for _ in range(200):
        r = np.zeros(gm.t)
        r[rows] = rng.standard_normal(4) * scale
        el = gm.t_o + gm.K @ r
        _, state, slip = law.limit(el, el, None)
        if state[0] != SEPARATED:
            continue
        apart += 1
        again = gm.t_o + gm.K @ (r - slip)
        out2, state2, _ = law.limit(again, again, slip)
        assert state2[0] == SEPARATED and np.all(out2[rows] == 0.0)
    assert apart >= 20


def test_a_coupled_contact_open_by_its_unloaded_normal_does_not_stick() -> None:
    """Coupling 0.9 of the SPD limit (μ ‖K_FF⁻¹ K_Fn‖ = 1.18 > 1): an elastic force inside the
    cone with a positive elastic normal force but a negative one with the friction springs
    unloaded is apart, in the all-sticking shortcut as in the return mapping. The shortcut had
    let it stick and carry force, and a closed cycle (from apart, one step into the cone,
    unloading along the sticking region, back while apart) then returned to the same state
    having done −0.0014 J of work on the contact: energy from nothing, every cycle."""
    gm, _law = _hug(False, 0.0)
    from geograsp.model.contact_law import ContactLaw

    K = gm.K.copy()
    Kc = np.diag([3000.0, 3000.0, 8000.0, 5.0])
    Kc[0, 2] = Kc[2, 0] = 0.9 * np.sqrt(3000.0 * 8000.0)
    K[:4, :4] = Kc
    law = ContactLaw.of(gm.contacts, gm.t_o, K, False)
    mu = gm.contacts[0].friction

    r = np.zeros(gm.t)
    slip: np.ndarray | None = None
    states: list[int] = []

    def elastic() -> np.ndarray:
        return np.asarray(gm.t_o + K @ (r - (0.0 if slip is None else slip)))

    def go(p: np.ndarray) -> float:  # one step to contact 0's pose p: the work done on it
        nonlocal slip
        step = p - r[:4]
        r[:4] = p
        el = elastic()
        out, state, new = law.limit(el, el, slip)
        slip = new if new is not None else slip
        states.append(int(state[0]))
        return float(out[:4] @ step)

    rA = np.linalg.solve(Kc, np.array([10.0, 0.0, -5.0, 0.0]) - gm.t_o[:4])
    go(rA)  # apart
    el_B = np.array([0.95 * mu, 0.0, 1.0, 0.0])  # in the cone, unloaded normal < 0
    for cycle in range(3):
        start = len(states)
        work = go(r[:4] + np.linalg.solve(Kc, el_B - elastic()[:4]))  # one step into the cone
        base = r[:4].copy()
        for s_ in np.linspace(0, 1, 300)[1:]:  # unloading along the sticking region
            work += go(base + np.linalg.solve(Kc, (1 - s_) * el_B + [0, 0, 1e-9, 0] - el_B))
        base = r[:4].copy()
        for s_ in np.linspace(0, 1, 300)[1:]:  # back to A, pulled apart first
            p = base.copy()
            p[2] += s_ * (rA[2] - base[2])
            work += go(p)
        base = r[:4].copy()
        for s_ in np.linspace(0, 1, 300)[1:]:
            work += go(base + s_ * (rA - base))
        assert states[start] == SEPARATED  # the step into the cone finds it apart
        if cycle:
            assert work >= -1e-12
    # at B, unloading the tangential spring (0.95 μ N) takes K_nt / K_tt of it off the normal
    assert 1.0 - Kc[2, 0] / Kc[0, 0] * 0.95 * mu < 0


def test_a_damped_coupled_contact_inside_its_cone_sticks() -> None:
    """Its elastic normal force in tension, its normal force with the friction springs
    unloaded positive, and the damper pressing it: the trial force (5, 0, 12, 0), λ = 0.52, is
    inside the cone and is kept (the slip branch had removed its friction and reported a
    slip)."""
    from geograsp.model.contact_law import ContactLaw

    gm, _law = _hug(False, 0.0)
    K = gm.K.copy()
    Kc = np.diag([3000.0, 3000.0, 8000.0, 5.0])
    Kc[0, 2] = Kc[2, 0] = 0.9 * np.sqrt(3000.0 * 8000.0)
    K[:4, :4] = Kc
    law = ContactLaw.of(gm.contacts, gm.t_o, K, False, 0.01 * K)
    el, t = gm.t_o.copy(), gm.t_o.copy()
    el[:4] = [-1.0, 0.0, -0.1, 0.0]
    t[:4] = [5.0, 0.0, 12.0, 0.0]
    assert law.unloaded_normal(el)[0] > 0
    out, state, slip = law.limit(t, el, None, DT)
    assert state[0] == STICK and slip is None
    np.testing.assert_array_equal(out[:4], t[:4])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_robot_of_identity_inertia_moves_by_the_applied_forces_alone(seed: int) -> None:
    """``inertia: identity`` (the paper's planar pinch): the robot's mass matrix is the constant
    ``I``, so ``d/dt ½ vᵀ M v = vᵀ M v̇`` equals the power of the applied forces ``vᵀ Q``
    (no Christoffel terms; the object's own, a rigid body in its axes, do no work). The URDF
    links' Coriolis terms had been applied to it: 1 W from nowhere at v = (1, 0.5)."""
    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    gm = build_model(parse_scene(_yaml(path), path))
    pl = build_plant(gm)
    rng = np.random.default_rng(seed)
    x = pl.integrate(pl.x0, 1e-3 * rng.standard_normal(pl.nv))
    v = rng.standard_normal(pl.nv)
    acc = pl.acceleration(x, v, pl.tau_o)
    Q, _ = pl.generalized_force(x, v, pl.tau_o)
    power = float(v @ Q)
    assert abs(float(v @ pl.mass_matrix(x) @ acc) - power) <= 1e-12 * max(1.0, abs(power))


def _yaml(path: Path) -> Any:
    import yaml

    return yaml.safe_load(path.read_text())
