"""Controller synthesis and simulation: the paper's case (sections 5 and 8), user poles, every
shipped whole-arm scene on the linear and nonlinear plants, and the CLI contract."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from geograsp import subspace as ss
from geograsp.analysis import theorem1_subspace
from geograsp.analysis.analyze import analyze
from geograsp.analysis.synthesis import augmented_loop, baseline, invariance_residual, synthesize
from geograsp.errors import InputError, SolverError
from geograsp.model import build_model, load_scene
from geograsp.pipeline.casestudy import PAPER_F
from geograsp.pipeline.cli import main
from geograsp.pipeline.run import format_run, run_scene
from geograsp.pipeline.simulate import simulate_linear

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "urdf/scenes/planar_squeeze.yaml"


@pytest.fixture(scope="module")
def paper():  # type: ignore[no-untyped-def]
    gm = build_model(load_scene(PAPER))
    lin = gm.linearize()
    return gm, lin, analyze(lin, [2, 2])


def test_paper_decoupled_squeezes_without_moving(paper) -> None:  # type: ignore[no-untyped-def]
    gm, lin, a = paper
    c = synthesize(lin, a)
    assert c.route == "theorem1" and c.rank_condition and c.check()
    # ten time constants of the slowest closed-loop mode
    sim = simulate_linear(c, gm, 1.0, max(20.0, 10.0 / -c.spectral_abscissa()))
    assert abs(sim.metrics.e_ti_final_norm - 1.0) < 1e-3
    assert sim.metrics.e_uc_max < 1e-9


def test_paper_baseline_drifts_along_gamma_uc(paper) -> None:  # type: ignore[no-untyped-def]
    """Fig. 5/6: the baseline reaches the unit squeeze but the object settles ≈ 0.58 away,
    along im Γ_uc (1/√3 of the unit reference, whatever the PD gains)."""
    gm, lin, a = paper
    for kp in (None, 1.0, 5.0):
        b = baseline(lin, a, kp=kp, kd=None if kp is None else 2 * np.sqrt(kp))
        sim = simulate_linear(b, gm, 1.0, 80.0, dt=1e-2)
        assert abs(sim.metrics.e_ti_final_norm - 1.0) < 1e-3
        assert abs(sim.metrics.e_uc_final - 0.58) < 0.01
        drift = sim.e_uc[-1]
        assert ss.subspace_distance(drift[:, None], a.rigid.Gamma_uc) < 1e-6


def test_paper_F_passes_the_invariance_check(paper) -> None:  # type: ignore[no-untyped-def]
    _, lin, a = paper
    S = theorem1_subspace(lin, a.rigid.Gamma_uc)
    assert invariance_residual(lin, PAPER_F, S) < 1e-9
    assert invariance_residual(lin, np.zeros_like(PAPER_F), S) > 1e-3  # the check can fail


def test_user_poles_give_that_spectrum(paper) -> None:  # type: ignore[no-untyped-def]
    _, lin, a = paper
    probe = synthesize(lin, a)
    n_assignable = probe.eigenvalues.size - probe.fixed.size
    poles = -np.arange(1, n_assignable + 1, dtype=float) * 0.5
    c = synthesize(lin, a, poles=poles)
    want = np.concatenate([poles, probe.fixed])
    assert ss.spectrum_error(c.eigenvalues, want) < 1e-6
    assert c.invariance_residual is not None and c.invariance_residual < 1e-12
    with pytest.raises(InputError, match="poles: got 3 eigenvalues, expected 9"):
        synthesize(lin, a, poles=poles[:3])


WHOLE_ARM = [
    ("allegro_cylinder", 1e-3),
    ("panda_embrace", 0.5),
    ("panda_embrace_auto", 0.5),
    ("baxter_hug", 0.5),
    ("panda_soft_roll", 0.5),
]


@pytest.mark.parametrize("scene,small", WHOLE_ARM)
def test_whole_arm_scenes_decouple(scene: str, small: float) -> None:
    """Every shipped whole-arm grasp gets a decoupling controller; on the linear plant its
    object leakage is orders of magnitude below the baseline's (or both vanish when the grasp
    has no coordinated rigid motion); on the nonlinear plant, for a small squeeze, it stays
    small and the squeeze is tracked."""
    gm = build_model(load_scene(ROOT / "urdf/scenes" / f"{scene}.yaml"))
    dec = run_scene(gm, "decoupled", "linear", reference=1.0, duration=3.0)
    base = run_scene(gm, "baseline", "linear", reference=1.0, duration=3.0)
    assert dec.controller.check()
    # the reported spectrum (placed block + quotient) is the augmented loop's, computed directly
    c = dec.controller
    direct = np.linalg.eigvals(c.augmented()[0])
    assert ss.spectrum_error(direct, c.eigenvalues) < 1e-6
    assert dec.simulation.metrics.e_uc_max < 1e-9
    if dec.analysis.rigid.dim_coordinated:
        assert base.simulation.metrics.e_uc_max > 1e3 * dec.simulation.metrics.e_uc_max
    nl = run_scene(gm, "decoupled", "nonlinear", reference=small, duration=3.0)
    nlb = run_scene(gm, "baseline", "nonlinear", reference=small, duration=3.0)
    m = nl.simulation.metrics
    assert np.isfinite(m.e_ti_final_norm) and m.tracking_error < 0.05
    assert m.e_uc_max <= max(1e-3 * small, nlb.simulation.metrics.e_uc_max)


def test_cli_simulate_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["simulate", str(PAPER), "--controller", "decoupled", "--duration", "2", "--json"])
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    c = doc["controller"]
    assert set(c) >= {"kind", "F", "U", "closed_loop_eigenvalues", "invariance_residual"}
    assert np.array(c["F"]).shape == (2, 10) and np.array(c["U"]).shape == (2, 1)
    assert all(len(z) == 2 for z in c["closed_loop_eigenvalues"])
    assert set(doc["metrics"]) >= {
        "e_ti_final_norm",
        "e_uc_max",
        "e_uc_final",
        "settling_time",
        "tau_peak",
    }
    assert (
        main(
            [
                "simulate",
                str(PAPER),
                "--controller",
                "baseline",
                "--duration",
                "2",
                "--json",
                "--plant",
                "nonlinear",
                "--reference",
                "0.05",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["controller"]["F"] is None and doc["controller"]["U"] is None
    assert doc["controller"]["invariance_residual"] is None
    assert main(["simulate", str(PAPER), "--controller", "naive"]) == 2
    assert "--controller: got 'naive'" in capsys.readouterr().err
    assert main(["simulate", str(PAPER), "--poles=-1,abc"]) == 2
    assert "--poles: got 'abc'" in capsys.readouterr().err


def test_disturbance_wrench_moves_the_object_on_both_plants() -> None:
    """A constant object wrench is a disturbance the decoupled squeeze does not reject: the
    object moves (statically, as K allows) on both plants, consistently."""
    gm = build_model(load_scene(ROOT / "urdf/scenes/panda_embrace.yaml"))
    w = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    lin = run_scene(
        gm, "decoupled", "linear", reference=0.0, duration=2.0, wrench=w, geometric=True
    )
    nl = run_scene(gm, "decoupled", "nonlinear", reference=0.0, duration=2.0, wrench=w)
    a, b = lin.simulation.metrics.e_uc_final, nl.simulation.metrics.e_uc_final
    assert a > 1e-6 and abs(a - b) < 0.05 * a
    with pytest.raises(InputError, match=r"wrench: got \[1.0, 2.0\], expected 6 finite"):
        run_scene(gm, "decoupled", "linear", duration=0.1, wrench=np.array([1.0, 2.0]))


def test_a_squeeze_beyond_the_linear_region_is_reported_as_diverged(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A 6 N squeeze on the soft Allegro contacts (300 N/m) drives the joints away from the
    grasp (about 0.27 rad of joint deflection; the default 1 N settles, 3 N already leaves);
    the run stops at the divergence with finite series and says so (it reported NaN metrics),
    and the JSON stays valid JSON."""
    scene = str(ROOT / "urdf/scenes/allegro_cylinder.yaml")
    run = run_scene(scene, "decoupled", "nonlinear", reference=6.0, duration=0.5)
    s, m = run.simulation, run.simulation.metrics
    assert m.diverged_at is not None and 0 < m.diverged_at < 0.5
    assert s.time[-1] < m.diverged_at and np.all(np.isfinite(s.e_ti)) and np.all(np.isfinite(s.q))
    assert "DIVERGED at t =" in format_run(run)
    argv = ["simulate", scene, "--plant", "nonlinear", "--duration", "0.5", "--reference", "6"]
    assert main([*argv, "--json"]) == 3
    text = capsys.readouterr().out
    doc = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert doc["metrics"]["diverged_at"] == pytest.approx(m.diverged_at)
    calm = run_scene(run.model, "decoupled", "nonlinear", reference=1.0, duration=0.5)
    assert calm.simulation.metrics.diverged_at is None


def _stiffer_allegro():  # type: ignore[no-untyped-def]
    """The Allegro scene with every contact ten times stiffer, linearized with the geometric
    terms: ``(model, linear model, rows per contact)``."""
    import yaml

    from geograsp.model import parse_scene

    path = ROOT / "urdf/scenes/allegro_cylinder.yaml"
    data = yaml.safe_load(path.read_text())
    for c in data["contacts"]:
        c["stiffness"] = [10 * k for k in c["stiffness"]]
    gm = build_model(parse_scene(data, path))
    return gm, gm.linearize(geometric=True), [c.rows for c in gm.contacts]


@pytest.mark.xfail(
    strict=True,
    reason="open (#18, synthesis): on 10x stiffer Allegro contacts the default theorem1 design "
    "(loop gain 6e2 of the plant's own in the design coordinates, within the 1e3 budget; 2.5e4 "
    "in the model's SI units, a unit-dependent figure) jerks the fingers at the 1 N step: "
    "contact 7 slips for about 1 ms at t = 1 ms, then the grasp holds",
)
def test_stiffer_contacts_keep_the_default_gain_of_the_plants_own_size() -> None:
    """Ten times stiffer Allegro contacts: the default design stays within the gain budget
    (measured as the synthesis does, ‖F̂‖‖B̂‖/‖Â‖ in the unit-free design coordinates; the
    fixed 5 % margin asked ‖F‖‖B‖/‖A‖ = 5e5 there, and that controller lost the nonlinear
    plant at a 0.01 N squeeze); the design holds a 1 N squeeze on the nonlinear plant, which
    at these stiffnesses is well inside the small-motion regime, without a slip."""
    from geograsp.analysis.synthesis import GAIN_BUDGET
    from geograsp.pipeline.simulate import simulate_nonlinear

    gm, lin, sizes = _stiffer_allegro()
    ctrl = synthesize(lin, analyze(lin, sizes), sizes=sizes)
    dc = lin.design
    F_hat = ctrl.F * dc.c[:, None] * dc.D[None, :]  # gain_out inverted
    assert np.linalg.norm(F_hat, 2) * np.linalg.norm(dc.B, 2) / dc.norm_A <= GAIN_BUDGET
    assert ctrl.spectral_abscissa() < 0
    # (an explicit margin is the user's, whatever its gain: the next test)
    sim = simulate_nonlinear(ctrl, gm, 1.0, 0.3, 1e-4)
    assert sim.metrics.diverged_at is None and sim.metrics.tracking_error < 1e-3
    assert sim.metrics.outcome == "held", sim.metrics.first_loss


def test_an_explicit_margin_is_met_as_given_whatever_its_gain() -> None:
    """``synthesize(margin=m)`` is the user's margin: the budget's search below a listed margin
    met over the budget does not apply to it (it had lowered a 5 % margin on ten times stiffer
    Allegro contacts to a loop gain 16 times smaller, abscissa −437 → −155 s⁻¹). The forced
    design keeps its gain, 19 times the default's (which meets 0.02 within the budget), and
    its loop twice as fast (−437 against −144 s⁻¹)."""
    _, lin, sizes = _stiffer_allegro()
    a = analyze(lin, sizes)
    default = synthesize(lin, a, sizes=sizes)
    forced = synthesize(lin, a, sizes=sizes, margin=0.05)
    assert np.linalg.norm(forced.F, 2) > 10 * np.linalg.norm(default.F, 2)
    assert forced.spectral_abscissa() < 2 * default.spectral_abscissa() < 0


def test_stiffer_whole_arm_contacts_keep_a_moderate_stable_design() -> None:
    """The Panda's automatic contacts ten times stiffer: the external blocks' LQR (inside the
    friend) backs its margin off instead of asking ‖F‖‖B‖/‖A‖ = 9e3, and the design is stable."""
    import yaml

    from geograsp.analysis.synthesis import GAIN_BUDGET
    from geograsp.model import parse_scene

    path = ROOT / "urdf/scenes/panda_embrace_auto.yaml"
    data = yaml.safe_load(path.read_text())
    auto = data["contacts"]["auto"]
    k = auto["stiffness"]
    auto["stiffness"] = [10 * x for x in k] if isinstance(k, list) else 10 * k
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    ctrl = synthesize(lin, analyze(lin, sizes, repair=True), allow_repair=True, sizes=sizes)
    rel = np.linalg.norm(ctrl.F, 2) * np.linalg.norm(lin.B_tau, 2) / lin.norm_A
    # the budget holds in the design's unit-free coordinates (LinearModel.design); in the
    # model's own (m, rad, N) the ratio is 513 here (48-171 when the design weighted the
    # model's coordinates), far below the 9e3 it backs off from
    assert rel <= GAIN_BUDGET and ctrl.spectral_abscissa() < 0


def test_poles_a_stable_loop_cannot_have_are_refused(paper, capsys) -> None:  # type: ignore[no-untyped-def]
    """Poles with Re λ ≥ 0 (one +0.01 among stable ones, or a pair on the imaginary axis) are
    a user mistake, one line and exit 2: placed, they gave a loop that ran away while the
    report said HELD (‖e_ti‖ 3.6e29 N with poles 1 … 9)."""
    _, lin, a = paper
    with pytest.raises(InputError, match=r"poles: got '0.01', expected eigenvalues with negative"):
        synthesize(lin, a, poles=np.r_[-np.arange(1.0, 9.0), 0.01])
    with pytest.raises(InputError, match=r"poles: got '0\+1j, 0-1j'"):
        synthesize(lin, a, poles=np.r_[-np.arange(1.0, 8.0), 1j, -1j])
    assert main(["simulate", str(PAPER), "--poles", ",".join(map(str, range(1, 10)))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "negative real parts" in err[0]


def test_a_loop_that_runs_away_on_the_linear_plant_is_diverged(paper) -> None:  # type: ignore[no-untyped-def]
    """The linear plant stops a run as the nonlinear one does, when a configuration deviation
    passes π: the design with its state feedback reversed (unstable) is reported diverged
    with finite series up to then and the unstable loop named as the cause; the design itself
    is not."""
    import dataclasses

    gm, lin, a = paper
    good = synthesize(lin, a)
    flipped = dataclasses.replace(good, F=-good.F)
    bad = dataclasses.replace(flipped, eigenvalues=np.linalg.eigvals(flipped.augmented()[0]))
    assert bad.spectral_abscissa() > 0
    sim = simulate_linear(bad, gm, 1.0, 20.0)
    m = sim.metrics
    assert m.outcome == "diverged" and m.diverged_at is not None
    assert sim.time[-1] < m.diverged_at <= 20.0
    assert np.all(np.isfinite(sim.e_ti)) and np.all(np.isfinite(sim.q))
    assert simulate_linear(good, gm, 1.0, 20.0).metrics.diverged_at is None


def _gripper(scale: float):  # type: ignore[no-untyped-def]
    """The shipped adaptive gripper with every contact stiffness times ``scale``, its model with
    geometric stiffness (as ``simulate --plant nonlinear`` designs on) and analysis."""
    import yaml

    from geograsp.model import parse_scene

    path = ROOT / "urdf/scenes/adaptive_gripper_cylinder.yaml"
    data = yaml.safe_load(path.read_text())
    for c in data["contacts"]:
        c["stiffness"] = [s * scale for s in c["stiffness"]]
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize(geometric=True)
    return gm, lin, analyze(lin, [c.rows for c in gm.contacts], repair=True)


@pytest.mark.parametrize("scale", [100.0, 1600.0])
def test_a_margin_bounded_by_practically_fixed_modes_is_still_met(scale: float) -> None:
    """Stiffer gripper contacts leave modes near -50 s⁻¹ that the single actuator moves only
    through gains of 1e7 and more (PBH distance ≤ 1e-7 of ‖[A B]‖); the Krylov rank decision
    counts them reachable, so every margin of the default list (89 s⁻¹ and up) failed and the
    synthesis said "not stabilizable". The PBH test bounds the margin, and a stable design
    within it is found."""
    from geograsp.subspace.invariants import _unmovable

    gm, lin, a = _gripper(scale)
    ctrl = synthesize(lin, a, sizes=[c.rows for c in gm.contacts])
    assert ss.is_stable(ctrl.eigenvalues, lin.norm_A)
    # the bound is real: modes at about -50 s⁻¹ that no feedback moves stay in the spectrum
    fixed, _ = _unmovable(lin.A, lin.B_tau, -60.0)
    assert fixed.size and np.all(fixed.real < 0)
    assert ctrl.spectral_abscissa() >= float(fixed.real.max()) - 1e-6 * abs(fixed.real.max())


@pytest.mark.parametrize("seed", [5, 48, 110, 507])
def test_fuzzed_grasps_whose_lqr_failed_get_a_stable_decoupling_design(seed: int) -> None:
    """Fuzzed grasps (``tests/fuzz_analysis.py``: stiffnesses over eight decades) whose
    synthesis said "lqr: the pair is not stabilizable" although V* decouples them. Two causes:
    the friend pre-placed the eigenvalues on R_S with an LQR that took its last margin
    whatever the gain (6.6e11 on seed 5, ‖A_R‖ 3.8e11 against ‖Â‖ 1.5e6), which the outer loop
    then re-places anyway: a pre-placement over the gain budget is now left out; and the outer
    loop's margin list ended above the margins the pair can meet (seed 48): the search goes
    on below it, within the budget. Seed 507's outer loop meets no margin after the friend
    designed within the budget, and the synthesis falls back to the friend's older rule (the
    only one of seeds 0–599 that does). Now the design is stable with the margin, commands
    every reachable internal force and keeps V* invariant to 1e-8 (measured: 2e-12, 0,
    6e-11)."""
    import fuzz_analysis

    from geograsp.model import parse_scene

    data, path = fuzz_analysis.random_scene(seed)
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    a = analyze(lin, sizes, repair=True)
    ctrl = synthesize(lin, a, allow_repair=True, sizes=sizes)
    assert ctrl.route == "vstar" and ctrl.rank_condition
    assert ss.is_stable(ctrl.eigenvalues, lin.design.norm_A)
    assert ss.is_stable(
        np.linalg.eigvals(augmented_loop(lin.A, lin.B_tau, ctrl.F, ctrl.K_z, ctrl.T)[0]), lin.norm_A
    )
    assert ctrl.invariance_residual is not None and ctrl.invariance_residual < 1e-8


def test_an_unstable_mode_no_input_moves_is_named() -> None:
    """Softer gripper contacts (×0.04) under gravity with the geometric terms: modes at +40 to
    +53 s⁻¹ the actuator cannot move. No design exists; the error names them."""
    gm, lin, a = _gripper(0.04)
    with pytest.raises(SolverError, match=r"eigenvalue\(s\) .*40\.5.*cannot be moved"):
        synthesize(lin, a, sizes=[c.rows for c in gm.contacts])


def test_the_repair_hint_only_where_the_repair_decouples() -> None:
    """``simulate`` without ``--repair`` names the repair only when it would give a design: on
    a grasp whose H1 fails too (two world-axis contacts on the paper's robot holding a ball) the
    hint sent the user to a second refusal ("the stiffness repair restores H2 but H1 fails")."""
    from geograsp.model import parse_scene

    data: dict[str, object] = {
        "robot": {"urdf": str(ROOT / "urdf/planar_squeeze.urdf")},
        "object": {
            "mass": 1,
            "shape": {"type": "sphere", "radius": 1.0},  # the contacts lie on it
            "pose": {"position": [1, 2, 0]},
        },
    }
    data["contacts"] = [
        {
            "link": link,
            "point": p,
            "axes": "world",
            "model": "hard_finger",
            "stiffness": 1.0,
            "damping": 1.0,
        }
        for link, p in (("link1", [0.0, 2.0, 0.0]), ("link2", [2.0, 2.0, 0.0]))
    ]
    gm = build_model(parse_scene(data, PAPER))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    a = analyze(lin, sizes, repair=True)
    assert not a.H1.holds and a.repair is not None and a.repair.K is not None
    with pytest.raises(SolverError) as e:
        synthesize(lin, a, sizes=sizes)
    assert "--repair" not in str(e.value)
    with pytest.raises(SolverError, match="the stiffness repair restores H2 but"):
        synthesize(lin, a, allow_repair=True, sizes=sizes)


@pytest.mark.parametrize(
    "scene", ["allegro_cylinder", "panda_embrace", "baxter_hug", "adaptive_gripper_cylinder"]
)
def test_the_reported_spectrum_is_the_formed_loops(scene: str) -> None:
    """The closed-loop spectrum a decoupled design reports (from the loop's structure) is the
    spectrum of the augmented loop its gains form, to 1e-6 of ‖A‖: a design had reported
    −6.3 s⁻¹ for a loop at +162 s⁻¹."""
    gm = build_model(load_scene(ROOT / "urdf/scenes" / f"{scene}.yaml"))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    c = synthesize(lin, analyze(lin, sizes), sizes=sizes)
    formed = np.linalg.eigvals(c.augmented()[0])
    assert abs(float(formed.real.max()) - c.spectral_abscissa()) <= 1e-6 * lin.norm_A


def test_a_fuzzed_design_reports_the_spectrum_of_the_loop_it_forms() -> None:
    """A fuzzed grasp whose R_S is invariant only roughly (ill-conditioned rank decisions,
    seed 479): the spectrum from the loop's structure (placed on R_S × R^r, plus X/R_S) assumes
    R_S exactly invariant, and it reported an abscissa of −1.95 s⁻¹ for a loop at −0.31 (a
    spectrum error of 7). The design reports the formed loop's spectrum, stable with the
    margin. (Seed 9, another, is left out: in a process that built other grasps first its
    design comes out unstable and is refused, the process-history sensitivity of fragile
    verdicts the docs describe.)"""
    seed = 479
    import fuzz_analysis

    from geograsp.model import parse_scene

    data, path = fuzz_analysis.random_scene(seed)
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    c = synthesize(lin, analyze(lin, sizes, repair=True), allow_repair=True, sizes=sizes)
    formed = np.linalg.eigvals(augmented_loop(lin.A, lin.B_tau, c.F, c.K_z, c.T)[0])
    assert ss.spectrum_error(c.eigenvalues, formed) < 1e-9
    assert ss.is_stable(c.eigenvalues, lin.design.norm_A)


def test_the_analysis_says_when_no_feedback_can_stabilize() -> None:
    """The soft-contact gripper's modes at +40.5 and +40.7 s⁻¹ that no input moves (PBH) make
    every design unstable: the V* verdict says so (it had said "by V* yes", and the synthesis
    reported a stable loop that diverged), in the report and the JSON; the shipped gripper has
    none."""
    from geograsp.analysis.report import analysis_to_json, format_analysis

    _, _, a = _gripper(0.04)
    assert not a.vstar.stable and not a.solvable
    assert np.all(a.vstar.unmovable.real > 40.0) and a.vstar.unmovable.size >= 2
    assert "unstable and unmovable by the inputs" in format_analysis(a)
    doc = analysis_to_json(a)["decoupling"]
    assert len(doc["unmovable_eigenvalues"]) == a.vstar.unmovable.size
    _, _, ok = _gripper(1.0)
    assert ok.vstar.unmovable.size == 0 and ok.solvable


def test_an_object_the_contacts_do_not_hold_is_named_as_such() -> None:
    """Two Panda contacts that cannot hold the cylinder (no forces balance its weight: ker Gᵀ
    ≠ 0, H1 fails): the synthesis says the object moves freely in the directions no contact
    resists, instead of listing two dozen eigenvalues of ±1e-7 'no input moves'."""
    import yaml

    from geograsp.model import parse_scene

    path = ROOT / "urdf/scenes/panda_embrace.yaml"
    data = yaml.safe_load(path.read_text())
    data["contacts"] = data["contacts"][:1]
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize()
    a = analyze(lin, [c.rows for c in gm.contacts])
    assert not a.H1.holds and a.classification.dim_ker_GT > 0 and not gm.forces.balanced
    with pytest.raises(SolverError, match=r"the object moves freely in \d+ direction\(s\)"):
        synthesize(lin, a)


def test_a_route_the_verdicts_do_not_suggest_says_why() -> None:
    """The Baxter hug with the geometric-stiffness terms (as simulate designs for the nonlinear
    plant): H2 holds, yet Theorem 1's subspace is not controlled invariant; the analysis says
    so itself (by H2 no, with the residual: it had promised decoupling by H2, and a grasp
    whose V* test failed was then refused with an internal check's message), and the synthesis
    takes V*: the controller's note (text and JSON ``route_note``) says so; on the model
    without those terms the route is Theorem 1's and there is no note."""
    from geograsp.analysis.report import format_analysis

    gm = build_model(load_scene(ROOT / "urdf/scenes/baxter_hug.yaml"))
    for geometric in (True, False):
        lin = gm.linearize(geometric=geometric)
        a = analyze(lin, [c.rows for c in gm.contacts])
        assert a.hypotheses_hold and a.by_H2 == (not geometric)
        assert (a.theorem1.value > a.theorem1.tol) == geometric
        assert ("only the V* route can decouple" in format_analysis(a)) == geometric
        c = synthesize(lin, a)
        if geometric:
            assert c.route == "vstar" and c.note is not None and "H2 holds" in c.note
        else:
            assert c.route == "theorem1" and c.note is None


def test_a_squeezed_box_whose_theorem1_subspace_breaks_is_refused_with_the_reason() -> None:
    """The paper's box held by two point fingers with friction (normals ±x) and squeezed 1 N:
    on the model with geometric stiffness H2 holds, Theorem 1's subspace is not controlled
    invariant and V* cannot be stabilized (the box's roll, eigenvalues 0 up to rounding):
    the refusal says so in the analysis' words (it had been an internal check's "V: got a
    subspace ..." given as a user mistake, after analyze had promised decoupling by H2)."""
    import yaml

    from geograsp.model import parse_scene

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    data = yaml.safe_load(path.read_text())
    data["squeeze"] = 1.0
    for c, n in zip(data["contacts"], ([1, 0, 0], [-1, 0, 0]), strict=True):
        del c["axes"]
        c.update(normal=n, friction=0.5)
    gm = build_model(parse_scene(data, path))
    lin = gm.linearize(geometric=True)
    a = analyze(lin, [c.rows for c in gm.contacts])
    assert a.hypotheses_hold and not a.theorem1.holds and not a.solvable
    with pytest.raises(SolverError, match="Theorem 1's subspace with the geometric-stiffness"):
        synthesize(lin, a)
    # the baseline cannot hold it either, and does not point at the decoupled controller
    with pytest.raises(SolverError, match="finds no route for the decoupled controller"):
        baseline(lin, a)
    assert synthesize(gm.linearize(), None, sizes=[c.rows for c in gm.contacts]).route == (
        "theorem1"
    )


def test_an_unstable_loop_message_lists_the_unstable_eigenvalues() -> None:
    """When the loop the gains form is stable but the structure's predicted spectrum is not,
    the refusal lists the predicted unstable eigenvalues (a fuzzed grasp's message listed none
    beside a negative spectral abscissa)."""
    from geograsp.analysis.refusals import not_stable, unstable_loop

    ev = np.array([-3.0, 2.5 + 0j])
    true_ev = np.array([-3.0, -1.0 + 0j])
    bad = unstable_loop(ev, true_ev, 10.0)
    assert bad is ev
    msg = not_stable(bad, 10.0, np.zeros(0, dtype=complex))
    assert "spectral abscissa 2.5" in msg and "eigenvalues 2.5 not left" in msg
    # the formed loop unstable: it is the one listed, whatever the structure predicts
    assert unstable_loop(true_ev, ev, 10.0) is ev


def _paper_with_doubled_stiff_contact() -> dict:  # type: ignore[type-arg]
    """The paper's planar grasp with the link-1 contact doubled and contacts stiffness 1605
    and 0.252 N/m (damping 0.0047 and 0.42 N·s/m): H2 fails (B ≠ βK), the V* route; inside
    the 7-dimensional V* one input reaches modes from −208 to −0.05 s⁻¹, so the staircase's
    Krylov directions shrink over four decades (a fuzzed grasp, seed 7)."""
    import yaml

    data = yaml.safe_load(PAPER.read_text())
    c1 = {"link": "link1", "point": [0.0, 2.0, 0.0], "model": "hard_finger", "axes": "world"}
    c2 = {"link": "link2", "point": [2.0, 2.0, 0.0], "model": "hard_finger", "axes": "world"}
    stiff = {"stiffness": 1605.038750163788, "damping": 0.004738289262714034}
    soft = {"stiffness": 0.2519592339657155, "damping": 0.41750370725703795}
    data["contacts"] = [c1 | stiff, c2 | soft, c1 | stiff]
    return data


def test_an_ill_conditioned_reachable_subspace_is_invariant_and_decouples() -> None:
    """R_V* is the reachable subspace of the pair restricted to V* (under the friend F₀), so it
    is invariant and holds the modes the inputs reach: derived here from plain PBH tests on
    that restricted pair. The staircase alone had left a 4-dimensional R_V* (the modes are one
    real and three conjugate pairs) invariant only to 9e-5, and the loop designed on it was
    unstable (+0.233 s⁻¹); now every mode clearly reached (PBH distance above 10 rtol) is in
    R_V*, none clearly unreached (below rtol/10), and the synthesis gives a stable loop that
    keeps V* invariant."""
    from geograsp.model import parse_scene

    gm = build_model(parse_scene(_paper_with_doubled_stiff_contact(), PAPER))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]
    a = analyze(lin, sizes)
    assert not a.by_H2 and a.by_Vstar
    vt, dc = a.vstar, lin.design
    V, fr = vt.Vstar_design, vt.friend
    M = dc.A + dc.B @ fr.F
    assert vt.reachable_residual <= 1e-10
    # the restricted pair and its PBH distances, relative to ‖[A_V B_V]‖
    AV = V.T @ M @ V
    BV = V.T @ (dc.B @ fr.U)
    BV = np.linalg.qr(BV)[0]
    scale = np.linalg.norm(np.hstack([AV, BV]), 2)
    k = AV.shape[0]
    modes = np.linalg.eigvals(AV)
    pbh = [
        np.linalg.svd(np.hstack([AV - z * np.eye(k), BV]), compute_uv=False)[-1] / scale
        for z in modes
    ]
    R = V.T @ fr.R  # R_V* in V's coordinates (R_V* ⊆ V*)
    on_R = np.linalg.eigvals(R.T @ AV @ R)
    for z, d in zip(modes, pbh, strict=True):
        near = float(np.min(np.abs(on_R - z))) <= 1e-6 * scale if on_R.size else False
        if d > 10 * ss.RTOL:
            assert near, (z, d)
        elif d < ss.RTOL / 10:
            assert not near, (z, d)
    assert np.linalg.norm(BV - R @ (R.T @ BV)) <= 1e-8  # the inputs act inside R_V*
    # the public R_V is the same subspace
    Rc = ss.controllability_subspace(dc.A, dc.B, V)
    assert ss.subspace_distance(Rc, fr.R) <= 1e-8
    c = synthesize(lin, a)
    assert c.route == "vstar" and c.check(1e-9)
    A_cl, _ = c.augmented()
    assert np.max(np.linalg.eigvals(A_cl).real) < 0


def test_a_controller_that_decouples_only_approximately_says_so() -> None:
    """Above Controller.check's 1e-8 the run's controller line says the decoupling holds only
    to the residual it prints (fuzzed grasps whose modes the inputs reach at 1e-8 of ‖[A B]‖
    gave 4e-6, printed beside the others without a word); the paper's 1e-15 says nothing."""
    from dataclasses import replace

    run = run_scene(str(PAPER), "decoupled", "linear", duration=0.2)
    assert "holds only to that level" not in format_run(run)
    leaky = replace(run, controller=replace(run.controller, invariance_residual=4.1e-6))
    line = next(s for s in format_run(leaky).splitlines() if "invariance residual" in s)
    assert "4.10e-06 (above 1e-8: the decoupling holds only to that level" in line


def test_a_refusal_for_the_nonlinear_plant_names_the_model_it_was_designed_on() -> None:
    """The nonlinear plant's design reads eq. (1) with the preload's geometric-stiffness terms
    (any plant's with --geometric), analyze by default the model without them: a refusal
    designed on that model says so (a UR5 trial read "by V* yes" in analyze and "not possible"
    from simulate)."""
    from geograsp.model import parse_scene

    data: dict[str, object] = {
        "robot": {"urdf": str(ROOT / "urdf/planar_squeeze.urdf")},
        "object": {
            "mass": 1,
            "shape": {"type": "sphere", "radius": 1.0},
            "pose": {"position": [1, 2, 0]},
        },
        "contacts": [
            {"link": k, "point": p, "axes": "world", "model": "hard_finger", "stiffness": 1.0}
            for k, p in (("link1", [0.0, 2.0, 0.0]), ("link2", [2.0, 2.0, 0.0]))
        ],
    }
    gm = build_model(parse_scene(data, PAPER))
    for plant, geometric, said in (
        ("nonlinear", None, True),
        ("linear", None, False),
        ("linear", True, True),
    ):
        with pytest.raises(SolverError) as e:
            run_scene(gm, "decoupled", plant, duration=0.1, geometric=geometric)
        assert ("geometric-stiffness terms" in str(e.value)) == said


def test_the_vstar_verdict_does_not_depend_on_how_heavy_the_robot_is() -> None:
    """The paper's grasp with contact stiffnesses 4.4 decades apart, and the same grasp with a
    robot 1000 times lighter (every stiffness and the object's inertia ×1000): for a fully
    actuated robot V*, R_V* and the modes the inputs move do not depend on ``Mh``, and the
    verdict must not either. The rigid-body mode's PBH distance had been 5.5e-9 of ‖[Â B̂]‖
    for the light robot ("no feedback stabilizes the grasp", no design) against 8e-6; with the
    PBH rows equilibrated both are decoupled, by stable designs (a fuzz found 15 such flips in
    92 grasps whose rank decisions are robust; 6 remain, at a 1000-fold lighter robot)."""
    import yaml

    from geograsp.model import parse_scene

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    base = yaml.safe_load(path.read_text())
    base["contacts"][0].update(stiffness=0.0019636752891864988, damping=0.0608305422527381)
    base["contacts"][1].update(stiffness=48.49636027657379, damping=0.004697910850108569)
    verdicts = []
    for heavy in (1.0, 1000.0):
        data = yaml.safe_load(yaml.safe_dump(base))
        for c in data["contacts"]:
            c["stiffness"] *= heavy
        data["object"].update(mass=heavy, inertia=[heavy] * 3)
        gm = build_model(parse_scene(data, path))
        lin = gm.linearize()
        sizes = [c.rows for c in gm.contacts]
        a = analyze(lin, sizes)
        c = synthesize(lin, a, sizes=sizes)
        assert c.check() and c.route == "vstar"
        verdicts.append((a.by_Vstar, a.vstar.Vstar.shape[1], a.vstar.unmovable.size))
    assert verdicts[0] == verdicts[1] == (True, verdicts[0][1], 0)


def test_a_library_warning_names_the_callers_line() -> None:
    """Nine coincident poles on the paper's case cannot be placed exactly: the warning is
    attributed to the caller's own line, outside the package (it had named the library's
    thread-policy wrapper, ``threads.py``)."""
    from geograsp.errors import GeograspWarning

    with pytest.warns(GeograspWarning, match="place: the closed loop misses") as said:
        run_scene(str(ROOT / "urdf/scenes/planar_squeeze.yaml"), "decoupled", "linear",
                  duration=0.05, poles=np.full(9, -1.0))  # fmt: skip
    assert {w.filename for w in said} == {__file__}
