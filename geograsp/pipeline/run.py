"""Single-scene runs: model → analysis → controller → simulation, and their JSON and figures."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geograsp._text import percent
from geograsp.analysis.analyze import GraspAnalysis, analyze
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.observer import Observer
from geograsp.analysis.sensors import Sensors
from geograsp.analysis.squeeze import Squeeze, grasp_squeeze
from geograsp.analysis.synthesis import Controller, baseline, synthesize
from geograsp.errors import InputError, SolverError, described
from geograsp.model import GraspModel, build_model, load_scene
from geograsp.model.fields import MAGNITUDES, in_magnitude
from geograsp.pipeline.estimation import Estimation
from geograsp.pipeline.seeds import seed_value
from geograsp.pipeline.simulate import DIVERGED, Simulation, simulate_linear, simulate_nonlinear
from geograsp.threads import single_threaded

Array = np.ndarray


@dataclass(frozen=True)
class Run:
    """One controller simulated on one scene."""

    model: GraspModel
    analysis: GraspAnalysis
    controller: Controller
    simulation: Simulation
    reference: float | None = None
    """The squeeze asked for [N], signed as given (positive: inwards), when known (for
    ``reference="auto"``: the magnitude of the optimal squeeze)."""
    squeeze: Squeeze | None = None
    """The optimal squeeze the run tracked (``reference="auto"``), else None."""
    observer: Observer | None = None
    """The observer the controller acted through (sensors other than ``full``), else None."""
    repair_asked: bool = False
    """``--repair`` was given (the report says when the route did not need it)."""
    wrench: Array | None = None
    """The constant object wrench applied (``--wrench``) [N, N·m], object axes, else None."""


@single_threaded
def run_scene(
    scene: str | Path | GraspModel,
    controller: str = "decoupled",
    plant: str = "linear",
    reference: float | str = 1.0,
    duration: float = 10.0,
    poles: Array | None = None,
    repair: bool = False,
    geometric: bool | None = None,
    dt: float = 1e-3,
    wrench: Array | None = None,
    progress: bool = False,
    sensors: str | None = None,
    observer_poles: Array | None = None,
    noise: bool = False,
    estimate_error: float = 0.0,
    seed: int = 0,
) -> Run:
    """Build, analyse, synthesize and simulate.

    ``reference``: the squeeze [N] along the default direction (signed), or ``"auto"``: the
    optimal squeeze of :mod:`geograsp.analysis.squeeze` (largest smallest friction margin within
    1 N). ``geometric`` (default: True for the nonlinear plant, False for the linear one) designs
    on eq. (1) with the geometric-stiffness terms, the plant's exact Jacobian at the preload: a
    design on the paper's simplified model has another spectrum there (its abscissa moves from
    −6.4 to −2.7 s⁻¹ on ``panda_soft_roll``).

    ``sensors`` (default: the scene's ``sensors``, else ``full``): with a set other than
    ``full`` the controller acts on a Kalman filter's estimate (or, with ``observer_poles``, a
    Luenberger observer's) from those sensors (:mod:`geograsp.analysis.observer`);
    ``estimate_error`` [m]: the estimate starts with the object's position off by that much;
    ``noise``: sensor noise at the set's levels, drawn from ``seed``.
    """
    if controller not in ("decoupled", "baseline"):
        raise InputError("controller", controller, "'decoupled' or 'baseline'")
    if plant not in ("linear", "nonlinear"):
        raise InputError("plant", plant, "'linear' or 'nonlinear'")
    seed = seed_value(seed, "seed")
    if isinstance(reference, str):
        if reference != "auto":
            raise InputError("reference", reference, "a finite internal force [N] or 'auto'")
    elif not in_magnitude(reference):
        raise InputError("reference", reference, f"an internal force [N] ({MAGNITUDES}) or 'auto'")
    gm = scene if isinstance(scene, GraspModel) else build_model(load_scene(scene))
    geo = (plant == "nonlinear") if geometric is None else geometric
    lin = gm.linearize(geometric=geo)
    sizes = [c.rows for c in gm.contacts]
    a = analyze(lin, sizes, repair=True)
    if controller == "decoupled":
        try:
            ctrl = synthesize(lin, a, poles=poles, allow_repair=repair, sizes=sizes)
        except SolverError as e:
            if not geo:
                raise
            # analyze reads the model without these terms by default, and can say "by V*
            # yes" of a grasp this design (the nonlinear plant's default) refuses
            raise type(e)(
                f"{e} (designed on the model with the preload's geometric-stiffness terms; "
                "analyze reads the model without them unless it is given "
                "gm.linearize(geometric=True), --geometric on the command line)"
            ) from None
    else:
        if poles is not None:
            raise InputError(
                "poles", described("a pole list"), "no poles for the baseline (PD + integral)"
            )
        ctrl = baseline(lin, a)
    est = _estimation(gm, ctrl, sensors, observer_poles, noise, estimate_error, seed)
    sq = grasp_squeeze(gm, lin, a) if reference == "auto" else None
    value: float | Array = sq.reference if sq is not None else float(reference)
    if plant == "linear":
        sim = simulate_linear(ctrl, gm, value, duration, dt, wrench, estimation=est)
    else:  # progress: a bar on stderr once the run has taken a second
        sim = simulate_nonlinear(
            ctrl, gm, value, duration, dt, wrench, progress=progress, estimation=est
        )
    size = float(np.linalg.norm(sq.reference)) if sq is not None else float(reference)
    w = None if wrench is None else np.asarray(wrench, dtype=float).ravel()
    return Run(gm, a, ctrl, sim, size, sq, est.observer if est is not None else None, repair, w)


def scene_sensors(gm: GraspModel, lin: LinearModel, name: str | None = None) -> Sensors:
    """The sensor set ``name`` (default: the scene's) on ``lin``, with the scene's noise."""
    from geograsp.analysis.sensors import NoiseLevels, sensor_model

    noise = NoiseLevels.of(dict(gm.scene.sensor_noise))
    chosen = name if name is not None else gm.scene.sensors
    return sensor_model(lin, chosen, noise, gm.moment_rows())


def _estimation(
    gm: GraspModel,
    ctrl: Controller,
    sensors: str | None,
    poles: Array | None,
    noise: bool,
    error: float,
    seed: int,
) -> Estimation | None:
    """The observer of the run, or None when the controller measures the whole state."""
    from geograsp.analysis.observer import design_observer, with_controller
    from geograsp.pipeline.estimation import Estimation, object_position_error

    if not (error >= 0 and in_magnitude(error)):
        raise InputError("estimate_error", error, f"a non-negative distance [m] ({MAGNITUDES})")
    se = scene_sensors(gm, ctrl.linear, sensors)
    if se.name == "full":
        for flag, given in (
            ("observer_poles", poles is not None),
            ("noise", noise),
            ("estimate_error", error > 0),
        ):
            if given:
                raise InputError(
                    flag,
                    described("a full-state run (sensors full), which needs no estimate"),
                    "a sensor set other than full (sensors, --sensors): joints, joints+forces or "
                    "joints+object_pose",
                )
        return None
    with _renamed("observer poles", "observer_poles"):
        obs = with_controller(ctrl, design_observer(ctrl.linear, se, poles))
    lin = ctrl.linear
    return Estimation(obs, object_position_error(lin.d, lin.nv, lin.n, error), noise, seed)


@contextmanager
def _renamed(field: str, name: str) -> Iterator[None]:
    """A mistake the observer names by its own argument (``observer poles``) named by
    :func:`run_scene`'s (``observer_poles``), which is what the caller gave."""
    try:
        yield
    except InputError as e:
        if e.field != field:
            raise
        raise InputError(name, e.value, e.expected) from None


def format_run(run: Run) -> str:
    """A readable summary."""
    c, m = run.controller, run.simulation.metrics
    lines = [
        _outcome_line(run),
        f"{c.kind} controller (route {c.route}) on the {run.simulation.plant} plant"
        + (
            f" (--repair not applied: route {c.route} decouples with the grasp's own stiffness)"
            if run.repair_asked and c.kind == "decoupled" and c.route != "repaired"
            else ""
        )
        + (f"; {c.note}" if c.note else ""),
        f"  closed loop: spectral abscissa {c.spectral_abscissa():.4g} s⁻¹, ‖F‖ = "
        f"{np.linalg.norm(c.F, 2):.4g}"
        + (
            f", invariance residual {c.invariance_residual:.2e}"
            + (
                # Controller.check's tolerance: beyond it the object's stillness is only
                # as good as this residual (fuzzed grasps with modes reached at 1e-8: 4e-6)
                " (above 1e-8: the decoupling holds only to that level on this grasp)"
                if c.invariance_residual > 1e-8
                else ""
            )
            if c.invariance_residual is not None
            else ""
        ),
        *(
            []
            if run.reference is None
            else [
                f"  squeeze reference {run.reference:+.4g} N"
                + (
                    f" (auto: the optimal squeeze, smallest friction margin at rest "
                    f"{percent(run.squeeze.margin_relative)})"
                    if run.squeeze is not None and math.isfinite(run.squeeze.margin_relative)
                    else " (auto: the optimal squeeze)"
                    if run.squeeze is not None
                    else ""
                )
                + (
                    " (negative: the contacts are asked to pull, which the linear model's "
                    "bonded contacts allow; the nonlinear plant's, like real ones, let go)"
                    if run.reference < 0
                    else ""
                )
            ]
        ),
        f"  internal force reached: ‖e_ti‖ = {m.e_ti_final_norm:.4g} N at the end, relative "
        f"tracking error {m.tracking_error:.2e}, "
        + (
            f"settling time {m.settling_time:.3g} s"
            if math.isfinite(m.settling_time)
            else "not settled (within 2 %) by the end"
        ),
        (
            f"  object leakage: max ‖e_uc‖ = {m.e_uc_max:.3e}, final {m.e_uc_final:.3e}; "
            if run.analysis.rigid.dim_coordinated
            else "  object leakage: none to measure (Γ_uc = 0: no coordinated rigid-body motion "
            "for any controller to cause); "
        )
        + f"whole object displacement: max {m.object_translation_max:.3e} m, "
        f"{m.object_rotation_max:.3e} rad",
        f"  peak joint torque departure {m.tau_peak:.4g} {tau_peak_unit(run)}",
        *(
            [f"  disturbance: object wrench {np.round(run.wrench, 6).tolist()} [N, N·m] (object)"]
            if run.wrench is not None and np.any(run.wrench)
            else []
        ),
        *_observer_lines(run),
    ]
    if m.diverged_at is not None:
        lines.insert(
            3,
            f"  DIVERGED at t = {m.diverged_at:.3g} s: a configuration deviation passed "
            f"{DIVERGED:.3g} rad (or m), and the run stopped there (the numbers below are up "
            f"to then); {_divergence_cause(run, m.diverged_at)}",
        )
    return "\n".join(lines)


def _newtons(f: float) -> str:
    """A force [N] to 3 digits, rounding-level values (below 1e-9 N) as 0: a slip's margin is
    -9e-16 N, on the cone to rounding."""
    return f"{f if abs(f) >= 1e-9 else 0.0:.3g} N"


def _divergence_cause(run: Run, at: float) -> str:
    """What the report can say of a run that diverged at ``at`` [s]: an unstable loop, a grasp
    lost before (the object then left it), or a squeeze too large for the design at the
    equilibrium."""
    c, m = run.controller, run.simulation.metrics
    if c.spectral_abscissa() >= 0:
        return f"the closed loop is unstable (spectral abscissa {c.spectral_abscissa():.4g} s⁻¹)"
    loss = m.first_loss
    if loss is not None and loss.time < at:
        return (
            f"the grasp was lost before (contact {loss.contact}, {loss.link}, {loss.state} at "
            f"t = {loss.time:.4g} s) and the object then left it"
        )
    return (
        "the squeeze is too large for the design at the equilibrium on this plant: try a "
        "smaller reference (--reference)"
    )


def _observer_lines(run: Run) -> list[str]:
    """What the controller saw: the observer and its estimation error (none for ``full``)."""
    o, m = run.observer, run.simulation.metrics
    if o is None:
        return ["  sensors: full state (no observer)"]
    ev = o.eigenvalues
    lines = [
        f"  sensors {o.sensors.name} ({o.sensors.outputs} channels) through a {o.kind} "
        f"observer: error eigenvalues from {-float(ev.real.max()):.4g} to "
        f"{float(np.abs(ev).max()):.4g} s⁻¹ ({o.detectability.unobservable_dim} unobservable "
        f"modes)"
    ]
    if m.estimation_error_max is not None:
        lines.append(
            f"  estimation error: object position max {m.estimation_error_max:.3e} m, final "
            f"{m.estimation_error_final:.3e} m; orientation max "
            f"{m.estimation_rotation_error_max:.3e} rad; joints max "
            f"{m.estimation_joint_error_max:.3e} rad (or m)"
        )
    return lines


def _outcome_line(run: Run) -> str:
    """The report's first line: did the grasp hold, and by what margin."""
    m = run.simulation.metrics
    where = (
        ""
        if m.first_loss is None
        else (
            f": contact {m.first_loss.contact} ({m.first_loss.link}) {m.first_loss.state} first, "
            f"at t = {m.first_loss.time:.4g} s"
        )
    )
    at = f" at {m.friction_margin_min_link}" if m.friction_margin_min_link else ""
    margin = (  # the link and time are the relative margin's; the newtons may be another's
        ""
        if not math.isfinite(m.friction_margin_min_relative)
        else f"; smallest friction margin {percent(m.friction_margin_min_relative)} of μ f_n"
        f"{at}, t = {m.friction_margin_min_time:.4g} s, "
        f"{percent(m.friction_margin_final_relative)} at the end (smallest in newtons "
        f"{_newtons(m.friction_margin_min)})"
    )
    linear = (
        " (the linear model's contacts cannot let go: this says where its forces leave the "
        "friction cones)"
        if run.simulation.plant == "linear" and m.outcome != "held"
        else ""
    )
    return f"outcome: {m.outcome.upper()}{where}{margin}{linear}"


from geograsp.pipeline.figures import E_UC_ZERO, comparison_figure  # noqa: E402
from geograsp.pipeline.run_json import controller_to_json, run_to_json, tau_peak_unit  # noqa: E402

__all__ = [
    "E_UC_ZERO",
    "Run",
    "comparison_figure",
    "controller_to_json",
    "format_run",
    "run_scene",
    "run_to_json",
]
