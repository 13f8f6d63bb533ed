"""Mistakes made from Python are one-line InputErrors naming the argument, as on the command
line: an argument of the wrong kind or in the wrong place, a value outside its range, an
analysis of another model. Each case here had failed deep inside (an AttributeError, a numpy
broadcast error, LAPACK's DLASCL message) or, worse, returned a result (a NaN tolerance
classified every direction as a kernel; a negative squeeze bound read 'unbounded'). Found by
a review of the Python API as a new user would use it."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from geograsp.analysis import LinearModel
from geograsp.analysis.analyze import analyze
from geograsp.analysis.observer import design_observer
from geograsp.analysis.squeeze import grasp_squeeze
from geograsp.analysis.synthesis import baseline, synthesize
from geograsp.errors import InputError
from geograsp.model import build_model, load_scene
from geograsp.pipeline.batch import run_batch
from geograsp.pipeline.casestudy import PAPER_G, PAPER_J
from geograsp.pipeline.estimation import Estimation
from geograsp.pipeline.record import write_recording
from geograsp.pipeline.simulate import simulate_linear

ROOT = Path(__file__).resolve().parents[1]
PLANAR = ROOT / "urdf/scenes/planar_squeeze.yaml"


@pytest.fixture(scope="module")
def grasp() -> tuple[Any, Any, Any, Any]:
    gm = build_model(load_scene(PLANAR))
    lin = gm.linearize()
    a = analyze(lin)
    return gm, lin, a, synthesize(lin, a)


def _cases(gm: Any, lin: Any, a: Any, ctrl: Any) -> list[tuple[Callable[[], Any], str]]:
    other = build_model(load_scene(ROOT / "urdf/scenes/panda_embrace.yaml"))
    K = np.eye(4)

    def matrices(**kw: Any) -> Any:
        args = dict(J=PAPER_J, G=PAPER_G, K=K, B=0.5 * K, Mh=np.eye(2), Mo=np.eye(3))
        return LinearModel.from_matrices(**{**args, **kw})

    return [
        (lambda: analyze(gm), r"lin: got a GraspModel, expected a LinearModel"),
        (lambda: analyze(lin, rtol=float("nan")), r"rtol: got nan"),
        (lambda: analyze(lin, rtol=-1.0), r"rtol: got -1.0"),
        (lambda: analyze(lin, [1, 1]), r"sizes: got \[1, 1\], expected positive row counts"),
        (lambda: analyze(lin, "22"), r"sizes: got '22'"),
        (lambda: synthesize(a, lin), r"lin: got a GraspAnalysis, expected a LinearModel"),
        (lambda: synthesize(lin, lin), r"analysis: got a LinearModel, expected a GraspAnalysis"),
        (  # the README's path: design for the nonlinear plant on the geometric model
            lambda: synthesize(other.linearize(geometric=True), analyze(other.linearize())),
            r"analysis: got an analysis of another linear model",
        ),
        (lambda: baseline(lin, a, kp=-1.0), r"kp: got -1.0, expected a positive gain"),
        (lambda: baseline(lin, a, kd=float("nan")), r"kd: got nan"),
        (lambda: grasp_squeeze(gm, lin, a, bound=-1.0), r"bound: got -1.0"),
        (lambda: grasp_squeeze(lin, gm, a), r"gm: got a LinearModel, expected a GraspModel"),
        (lambda: simulate_linear(lin, gm), r"ctrl: got a LinearModel, expected a Controller"),
        (lambda: simulate_linear(ctrl, other), r"gm: got a grasp of 16 contact rows"),
        (lambda: simulate_linear(ctrl, gm, value=float("nan")), r"value: got nan"),
        (lambda: simulate_linear(ctrl, gm, value=[1.0, 2.0]), r"value: got an array of shape"),
        (lambda: simulate_linear(ctrl, gm, duration=None), r"duration: got a NoneType"),
        (lambda: simulate_linear(ctrl, gm, dt="0.01"), r"dt: got a str"),
        (lambda: design_observer(lin, "full"), r"sensors: got 'full', expected a set other"),
        (lambda: design_observer(lin, 3), r"sensors: got an int"),
        (lambda: build_model(str(PLANAR)), r"scene: got a str, expected a Scene"),
        (lambda: load_scene({"robot": {}}), r"path: got a dict, expected a scene file's path"),
        (lambda: gm.linearize(geometric="yes"), r"geometric: got a str, expected True or False"),
        (lambda: run_batch(str(PLANAR), Path("x.parquet")), r"spec: got a str"),
        (lambda: matrices(B=-K), r"B: got a matrix with smallest eigenvalue -1"),
        (lambda: matrices(length=0.0), r"length: got 0.0"),
        (lambda: matrices(J=PAPER_J + 0j), r"J: got an array of complex128, expected a real"),
        (lambda: matrices(prismatic=[True]), r"prismatic: got an array of shape \(1,\)"),
    ]


def test_python_mistakes_are_one_line_input_errors(grasp) -> None:  # type: ignore[no-untyped-def]
    gm, lin, a, ctrl = grasp
    for call, message in _cases(gm, lin, a, ctrl):
        with pytest.raises(InputError, match=message) as e:
            call()
        assert "\n" not in str(e.value)


def test_the_right_calls_still_work(grasp) -> None:  # type: ignore[no-untyped-def]
    """The checks accept what the library documents: numpy scalars, a sensor set's name, a
    positive semidefinite damping, an initial error of the state's size."""
    gm, lin, _, ctrl = grasp
    assert simulate_linear(ctrl, gm, value=np.float64(0.5), duration=np.float64(0.2)).time.size
    assert simulate_linear(ctrl, gm, value=np.array(0.5), duration=0.2).time.size  # 0-d
    assert not np.any(gm.linearize(geometric=np.bool_(False)).K_geo)
    obs = design_observer(lin, "joints")
    assert obs.sensors.name == "joints"
    Estimation(obs, np.zeros(lin.n))
    with pytest.raises(InputError, match=r"initial_error: got an array of shape \(\)"):
        Estimation(obs, 0.1)  # type: ignore[arg-type]
    K = np.eye(4)
    LinearModel.from_matrices(PAPER_J, PAPER_G, K, 0 * K, np.eye(2), np.eye(3), length=0.1)


def test_a_failed_recording_keeps_the_file_it_would_have_replaced(
    grasp,  # type: ignore[no-untyped-def]
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A recording that fails half-way leaves an earlier file at its path as it was and no
    temporary (the partial file had replaced it); a writer stopped by SIGTERM still keeps
    what it logged (tests/test_record.py)."""
    import geograsp.pipeline.record.write as rec_write

    gm, _, a, _ = grasp
    path = tmp_path / "good.rrd"
    write_recording(path, gm, a)
    before = path.read_bytes()

    def broken(*args: Any, **kwargs: Any) -> None:
        raise RuntimeError("a bug while logging")

    monkeypatch.setattr(rec_write, "_log_series", broken)
    with pytest.raises(RuntimeError, match="a bug while logging"):
        write_recording(path, gm, a)
    assert path.read_bytes() == before
    assert list(tmp_path.iterdir()) == [path]
    with pytest.raises(InputError, match=r"analysis: got a LinearModel"):
        write_recording(path, gm, gm.linearize())
    with pytest.raises(InputError, match=r"path: got .*expected a recording path ending"):
        write_recording(tmp_path / "x.txt", gm, a)


def test_the_results_say_what_they_are_in_a_line(grasp) -> None:  # type: ignore[no-untyped-def]
    """The grasp model, its linear model, the analysis and the controller print as one line of
    their sizes and verdicts (their matrices had printed 4-30 thousand characters in a
    notebook); the fields are unchanged."""
    gm, lin, a, ctrl = grasp
    shown = {repr(x) for x in (gm, lin, a, ctrl)}
    assert all(len(s) < 200 and "\n" not in s for s in shown), shown
    assert repr(gm).startswith("GraspModel(planar_squeeze.yaml: 2 contacts, t 4 rows")
    assert "n = 10 states" in repr(lin)
    assert "(graspable defective; dim R_ti 1, dim Γ_uc 1; H1 holds, H2 holds; by H2 True" in repr(a)
    assert repr(ctrl).startswith("Controller(decoupled, route theorem1, 1 tracked")
    assert a.internal.basis.shape == (4, 1) and ctrl.F.shape == (2, 10)
    # an analysis checks itself on its model, as a controller does (and fails on another's)
    assert a.check(lin) and ctrl.check()
    other = build_model(load_scene(ROOT / "urdf/scenes/panda_embrace.yaml")).linearize()
    assert not a.check(other)


def test_a_scene_built_in_python_may_hold_numpy_values_and_paths() -> None:
    """``parse_scene`` of a mapping built in Python takes numpy numbers and arrays and path
    objects as YAML's numbers, lists and strings (an ``np.array`` position, an ``np.int64``
    mass and a ``Path`` URDF had each been refused): the model is the plain mapping's."""
    import yaml

    from geograsp.model import parse_scene

    path = ROOT / "urdf/scenes/hand20_cylinder.yaml"
    plain = yaml.safe_load(path.read_text())
    mixed = yaml.safe_load(path.read_text())
    mixed["robot"]["urdf"] = Path(mixed["robot"]["urdf"])
    mixed["object"]["pose"]["position"] = np.array(mixed["object"]["pose"]["position"])
    mixed["object"]["mass"] = np.float32(0.25)
    mixed["squeeze"] = np.int64(1)
    a, b = build_model(parse_scene(plain, path)), build_model(parse_scene(mixed, path))
    np.testing.assert_allclose(b.G, a.G, rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.t_o, a.t_o, rtol=1e-7)


def test_run_batch_takes_its_paths_as_strings(tmp_path: Path) -> None:
    """``out`` and ``record_dir`` may be strings, as ``out`` already could (a string
    ``record_dir`` had failed inside as "'str' object has no attribute 'mkdir'")."""
    from geograsp.pipeline.batch import load_spec

    spec = load_spec(ROOT / "urdf/batches/allegro_cylinders.yaml")
    _, summary = run_batch(
        spec, str(tmp_path / "r.parquet"), limit=1, quiet=True, record_dir=str(tmp_path / "rec")
    )
    assert summary.total == 1 and (tmp_path / "rec" / "grasp_000000.rrd").exists()


def test_a_mistake_names_the_argument_in_python_and_the_flag_on_the_command_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The library names its own argument (``duration``, ``seed``, ``value``), as a Python
    caller wrote it; the command line names the flag the user typed (``--duration``): the
    library had named flags to Python callers."""
    from geograsp.pipeline.cli import main
    from geograsp.pipeline.run import run_scene

    for kw, python, flag in (
        ({"duration": -1.0}, "duration: got -1.0", ["--duration", "-1"]),
        ({"seed": -3}, "seed: got -3", ["--seed", "-3"]),
        ({"reference": 1e300}, "reference: got 1e+300", ["--reference", "1e300"]),
    ):
        with pytest.raises(InputError, match=f"^{re.escape(python)}"):
            run_scene(PLANAR, **kw)  # type: ignore[arg-type]
        assert main(["simulate", str(PLANAR), *flag]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"geograsp: error: --{python}"), err


def test_the_packages_offer_the_names_a_script_needs_loaded_on_first_use() -> None:
    """``geograsp.analysis`` and ``geograsp.pipeline`` hand out the design's and the pipeline's
    main names (``synthesize``, ``run_scene``, ``write_recording``, …; a script had to find
    five modules for an observer run), the same objects as in their modules, and importing the
    packages loads none of them (a fresh interpreter: the test's own imports do not count)."""
    import subprocess
    import sys

    import geograsp.analysis as ga
    import geograsp.pipeline as gp
    from geograsp.analysis.observer import design_observer as d
    from geograsp.analysis.synthesis import synthesize as s
    from geograsp.pipeline.record import write_recording as w
    from geograsp.pipeline.run import run_scene as r

    assert (ga.synthesize, ga.design_observer, gp.run_scene, gp.write_recording) == (s, d, r, w)
    # analyze is the function, not its module of the same name, however it was imported
    from geograsp.analysis import analyze
    from geograsp.analysis.analyze import analyze as a

    assert analyze is a and ga.analyze is a and callable(ga.analyze)
    assert sys.modules["geograsp.analysis.analyze"].analyze is a
    assert set(ga.__all__) >= {"synthesize", "baseline", "GraspAnalysis", "sensor_model"}
    with pytest.raises(AttributeError, match="has no attribute 'nothing'"):
        gp.nothing  # noqa: B018
    code = (
        "import sys, geograsp.analysis, geograsp.pipeline; print([m for m in ("
        "'geograsp.analysis.synthesis', 'geograsp.pipeline.run', 'geograsp.pipeline.record', "
        "'geograsp.pipeline.batch', 'rerun') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
