"""The squeeze chosen for the grasp: the optimal squeeze against a closed form and against random
admissible squeezes, the largest squeeze along a direction against bisection on the margins, the
default direction's properties, and the CLI contract (``analyze --json`` ``squeeze``,
``simulate --reference auto``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from corpus import pinch_model

from geograsp.analysis.analyze import analyze
from geograsp.analysis.controller import reference_direction, squeeze_reach
from geograsp.analysis.squeeze import grasp_squeeze, max_along
from geograsp.model import build_model, load_scene
from geograsp.model.grasp import GraspModel
from geograsp.pipeline.cli import main

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "urdf" / "scenes").glob("*.yaml"))


@pytest.fixture(scope="module")
def models() -> dict[str, GraspModel]:
    return {p.stem: build_model(load_scene(p)) for p in SCENES}


def test_pinch_squeeze_equals_its_closed_form() -> None:
    """The pinch's one reachable internal force presses both fingers equally: a squeeze of size
    s adds s/√2 to each normal force and leaves the tangential W/2, so the best margin within s
    is 1 − W / (2 μ (f̄ + s/√2)); inward it never leaves the cones (no limit); outward it
    does when a finger's normal force reaches W / (2 μ), at σ = √2 (f̄ − W / (2μ))."""
    W, mu, cap, s = 2.0, 0.5, 3.0, 0.8
    gm = pinch_model(W, mu, cap)
    lin = gm.linearize()
    a = analyze(lin, [c.rows for c in gm.contacts])
    assert a.internal.dim == 1
    sq = grasp_squeeze(gm, lin, a, bound=s)
    best = 1 - W / (2 * mu * (cap + s / math.sqrt(2)))
    assert sq.margin_relative == pytest.approx(best, abs=1e-6)
    assert np.linalg.norm(sq.reference) == pytest.approx(s, rel=1e-6)
    assert sq.preload_margin_relative == pytest.approx(1 - W / (2 * mu * cap), abs=1e-6)
    assert math.isinf(sq.max_along_reference) and sq.limiting_contact is None
    sigma, which = max_along(gm.cones(), gm.t_o, -sq.direction)
    assert sigma == pytest.approx(math.sqrt(2) * (cap - W / (2 * mu)), rel=1e-6)
    # exactly, from the preload's own rows (f_n, f_t of each finger; the polish leaves f_n a
    # hair below the cap): σ_i = √2 (f_n,i − |f_t,i| / μ)
    fn, ft = gm.t_o[[1, 3]], gm.t_o[[0, 2]]  # rows: (tangent, normal) per finger
    assert sigma == pytest.approx(float(np.min(math.sqrt(2) * (fn - np.abs(ft) / mu))), rel=1e-12)
    assert which in (0, 1)


@pytest.mark.parametrize("scene", [p.stem for p in SCENES])
def test_optimal_squeeze_is_internal_bounded_and_beats_random_ones(
    models: dict[str, GraspModel], scene: str
) -> None:
    """e* lies in R_ti (and so in ker G), within the magnitude and deflection bounds, and no
    admissible random squeeze (seeded, 300 of them, inside both bounds) has a larger smallest
    margin (tolerance 1e-6); it never does worse than the preload alone."""
    gm = models[scene]
    lin = gm.linearize()
    a = analyze(lin, [c.rows for c in gm.contacts])
    sq = grasp_squeeze(gm, lin, a, bound=1.0)
    Wb = a.internal.basis
    e = sq.reference
    assert np.linalg.norm(e - Wb @ (Wb.T @ e)) <= 1e-12 * max(1.0, float(np.linalg.norm(e)))
    assert sq.residual(gm.G) < 1e-12
    assert np.linalg.norm(e) <= 1.0 + 1e-6
    if not math.isfinite(sq.margin_relative):
        return  # no friction-limited contact (the paper's bonded springs)
    C = squeeze_reach(lin, Wb)
    Ci = np.linalg.pinv(C)
    yd = Wb.T @ sq.direction
    budget = float(yd @ Ci @ yd)
    y = Wb.T @ e
    assert y @ Ci @ y <= budget * (1 + 1e-5)
    assert sq.margin_relative >= sq.preload_margin_relative - 1e-7
    cones = gm.cones()
    rng = np.random.default_rng(7)
    fr = cones.contact[cones.frictional]
    for _ in range(300):
        z = rng.standard_normal(Wb.shape[1])
        z *= rng.uniform(0, 1) / max(np.linalg.norm(z), math.sqrt(z @ Ci @ z / budget))
        rel = cones.margins(gm.t_o + Wb @ z)[1][fr]
        assert rel.min() <= sq.margin_relative + 1e-6


@pytest.mark.parametrize("scene", [p.stem for p in SCENES])
def test_max_along_reference_agrees_with_bisection(
    models: dict[str, GraspModel], scene: str
) -> None:
    """The closed-form largest squeeze along the default direction: every contact inside its
    cone just below it, the limiting contact outside just above (or: inside at 1e4 N when it
    is unlimited); the same σ from bisection on the margins to 1e-9 relative."""
    gm = models[scene]
    cones = gm.cones()
    lin = gm.linearize()
    a = analyze(lin, [c.rows for c in gm.contacts])
    sq = grasp_squeeze(gm, lin, a)
    d, sig = sq.direction, sq.max_along_reference
    lim = cones.contact

    def inside(s: float) -> bool:
        rel = cones.margins(gm.t_o + s * d)[1][lim]
        return bool(np.all(rel >= -1e-12))

    if math.isinf(sig):
        assert inside(1e4)
        return
    assert inside(sig * (1 - 1e-9)) and not inside(sig * (1 + 1e-6))
    lo, hi = 0.0, 1.0
    while inside(hi):
        hi *= 2
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inside(mid) else (lo, mid)
    assert sig == pytest.approx(lo, rel=1e-9)


def test_default_direction_avoids_weak_levers(models: dict[str, GraspModel]) -> None:
    """The default direction y ∝ C Wᵀ f_in presses inwards (positive inward component) and,
    per newton, needs no more joint deflection than the plain projection Wᵀ f_in: on the
    Allegro grasp several times less (0.30 against 0.045 rad a newton, measured)."""
    for name, gm in models.items():
        lin = gm.linearize()
        a = analyze(lin, [c.rows for c in gm.contacts])
        Wb = a.internal.basis
        if not Wb.shape[1]:
            continue
        g = Wb.T @ gm.inward()
        y = reference_direction(lin, Wb, gm.inward())
        assert y @ g > 0, name
        Ci = np.linalg.pinv(squeeze_reach(lin, Wb))
        p = g / np.linalg.norm(g)
        assert y @ Ci @ y <= p @ Ci @ p * (1 + 1e-9), name
    gm = models["allegro_cylinder"]
    lin = gm.linearize()
    Wb = analyze(lin, [c.rows for c in gm.contacts]).internal.basis
    y = reference_direction(lin, Wb, gm.inward())
    g = Wb.T @ gm.inward()
    Ci = np.linalg.pinv(squeeze_reach(lin, Wb))
    assert (g @ Ci @ g) / (g @ g) > 4 * (y @ Ci @ y)


def test_cli_squeeze_contract(capsys: pytest.CaptureFixture[str]) -> None:
    """``analyze --json`` has ``squeeze`` with the contract keys; ``simulate --reference auto``
    tracks it (y_ref = Wᵀ e*) and says so; a word that is not ``auto`` is one line, exit 2."""
    scene = str(ROOT / "urdf/scenes/panda_embrace.yaml")
    assert main(["analyze", scene, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    sq = doc["squeeze"]
    assert {"reference", "margin_relative", "max_along_reference"} <= set(sq)
    assert len(sq["reference"]) == sum(len(f) for f in doc["grasp_forces"]["preload"])
    assert sq["margin_relative"] >= doc["grasp_forces"]["margin_relative"] - 1e-7
    assert main(["simulate", scene, "--reference", "auto", "--duration", "0.5", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["squeeze_mode"] == "auto"
    assert run["squeeze"] == pytest.approx(np.linalg.norm(sq["reference"]), rel=1e-9)
    with pytest.raises(SystemExit) as ex:
        main(["simulate", scene, "--reference", "hard"])
    assert ex.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'hard'" in err[0] and "auto" in err[0]


def test_a_grasp_with_nothing_to_squeeze_refuses_a_squeeze(tmp_path: Path) -> None:
    """The paper's case with one soft-finger contact left: no internal force is reachable
    (dim R_ti = 0). Asking for 1 N is one line naming --reference and what it can be (it was an
    IndexError, exit 1); 0 and auto run."""
    import yaml

    from geograsp.errors import InputError
    from geograsp.model import parse_scene
    from geograsp.pipeline.run import run_scene

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    data = yaml.safe_load(path.read_text())
    data["contacts"] = [{**data["contacts"][0], "model": "soft_finger"}]
    gm = build_model(parse_scene(data, path))
    with pytest.raises(InputError, match=r"value: got '1 N', expected 0 or auto"):
        run_scene(gm, "decoupled", "linear", reference=1.0, duration=0.1)
    for ref in (0.0, "auto"):
        run = run_scene(gm, "decoupled", "nonlinear", reference=ref, duration=0.1)
        assert run.simulation.y_ref.size == 0


def test_a_step_just_outside_a_ball_is_scaled_into_it_not_dropped() -> None:
    """Fuzz seed 130 (no squeeze puts every contact inside its cone): the first step landed
    1.3e-6 of its radius outside the deflection ball, was dropped, and the least-violating
    squeeze fell back to none at all (-22.044, the preload's own margin, against -22.024).
    Scaled into the ball, the step is kept: the squeeze improves on the preload, within the
    bounds (magnitude, deflection, internal)."""
    import fuzz_analysis

    from geograsp.model import parse_scene

    data, path = fuzz_analysis.random_scene(130)
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize()
    a = analyze(lin, [c.rows for c in gm.contacts])
    sq = grasp_squeeze(gm, lin, a)
    assert sq.status == "infeasible"
    assert sq.margin_relative > sq.preload_margin_relative + 1e-4 * abs(sq.preload_margin_relative)
    W = a.internal.basis
    assert np.linalg.norm(gm.row_weights() * sq.reference) <= 1.0 + 1e-9
    assert sq.residual(gm.G) < 1e-12
    C = squeeze_reach(lin, W)
    Ci = np.linalg.pinv(C)
    y, yd = W.T @ sq.reference, W.T @ sq.direction
    assert y @ Ci @ y <= (yd @ Ci @ yd) * (1 + 1e-5)


def test_a_zero_radius_ball_admits_its_centre() -> None:
    """``y_max = 0``: the only forces are ``c`` itself, a solved program at the preload's own
    margin (a 1e-6-relative ball test refused the solver's y ≈ 5e-9 and reported it
    infeasible)."""
    from geograsp.model.margin_program import maximize_margin

    gm = build_model(load_scene(ROOT / "urdf/scenes/allegro_cylinder.yaml"))
    lin = gm.linearize()
    a = analyze(lin, [c.rows for c in gm.contacts])
    cones = gm.cones()
    pre = float(np.min(cones.margins(gm.t_o)[1][cones.contact[cones.frictional]]))
    prog = maximize_margin(cones, gm.t_o, a.internal.basis, y_max=0.0)
    assert prog.status == "solved"
    assert prog.rho == pytest.approx(pre, abs=1e-6)
    assert np.linalg.norm(prog.y) <= 1e-6


def test_a_gain_below_the_printed_digits_is_not_printed_as_none() -> None:
    """A squeeze raising the margin by less than 4-decimal percents says by how much, not
    'from 10.0000% to 10.0000%'."""
    from geograsp.analysis.squeeze import Squeeze

    e = np.array([1e-3, 0.0])
    sq = Squeeze(e, 0.10000015, 0.1, 1.0, e, math.inf, None, "solved")
    line = sq.summary()
    assert "10.0000% to 10.0000%" not in line and "percentage points" in line
    # a gain at the program's own accuracy is no gain (it read "raises … by 1e-12 percentage
    # points, from -100.0%" where the squeeze least violating the cones was the preload's)
    sq = Squeeze(e, -1.0 + 1e-14, -1.0, 1.0, e, math.inf, None, "infeasible")
    assert "none within 1 N improves" in sq.summary()


def test_a_preload_outside_a_cone_is_said_so_not_up_to_0_n() -> None:
    """Where the preload is outside a cone already (negative margin, σ = 0), the summary says so
    and names the contact (a UR5 trial read "keeps every contact in its cone up to 0 N")."""
    from geograsp.analysis.squeeze import Squeeze

    z = np.zeros(3)
    out = Squeeze(z, -0.5, -0.5, 1.0, np.ones(3), 0.0, 1, "infeasible").summary(["a", "arm"])
    assert "the preload is already outside arm's friction cone" in out and "up to 0 N" not in out
    edge = Squeeze(z, 0.0, 0.0, 1.0, np.ones(3), 0.0, 1, "solved").summary(["a", "arm"])
    # on the boundary, no squeeze along d keeps it inside (it read "up to 0 N" here too)
    assert "leaves arm's friction cone at once" in edge and "up to 0 N" not in edge


def test_the_batch_squeeze_without_the_polish_has_the_same_margins() -> None:
    """The batch skips the squeeze's last program (the smallest forces that keep the optimal
    margin): its columns, the optimal margin and the largest squeeze along the default
    direction, are the same to the program's accuracy (1e-6), on the 12-contact hands."""
    for name in ("allegro_cylinder", "hand20_cylinder"):
        gm = build_model(load_scene(ROOT / f"urdf/scenes/{name}.yaml"))
        lin = gm.linearize()
        a = analyze(lin)
        full, quick = grasp_squeeze(gm, lin, a), grasp_squeeze(gm, lin, a, polish=False)
        assert full.status == quick.status == "solved"
        assert quick.margin_relative == pytest.approx(full.margin_relative, abs=1e-6)
        assert quick.max_along_reference == pytest.approx(full.max_along_reference, rel=1e-12)
        # both references are reachable internal forces within the magnitude bound
        w = gm.row_weights()
        for e in (full.reference, quick.reference):
            assert np.linalg.norm(w * e) <= full.magnitude * (1 + 1e-6)
            W = a.internal.basis
            assert np.linalg.norm(e - W @ (W.T @ e)) <= 1e-9 * np.linalg.norm(e)
