"""The command line as a new user meets it: version, suggestions for misspelt words, negative
number lists, defaults in --help, and every written file named."""

from __future__ import annotations

from pathlib import Path

import pytest

from geograsp import __version__
from geograsp.pipeline.cli import main

ROOT = Path(__file__).resolve().parents[1]
PLANAR = str(ROOT / "urdf" / "scenes" / "planar_squeeze.yaml")


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"geograsp {__version__}"


@pytest.mark.parametrize(
    ("argv", "hint"),
    [
        (["analyse", PLANAR], "did you mean 'analyze'?"),
        (["simulate", PLANAR, "--recrod"], "did you mean '--record'?"),
        (["simulate", PLANAR, "--duraton", "1"], "did you mean '--duration'?"),
        # a choice is matched against the argument's own choices, not the subcommands (it
        # had been offered 'schema'), and another subcommand's flag is named as such (it had
        # been asked whether it meant the flag it typed)
        (["schema", "scen"], "did you mean 'scene'?"),
        (["demo", "--poles=-3,-2"], "(--poles is an option of 'simulate')"),
        # echoed as typed (it read '--poles=-1', the form the parser had been handed)
        (["demo", "--poles", "-1"], "arguments: --poles -1 (--poles is an option of 'simul"),
    ],
)
def test_misspelt_words_get_a_suggestion(
    argv: list[str], hint: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert hint in err and err.count("\n") == 1


def test_negative_lists_need_no_equals_sign(capsys: pytest.CaptureFixture[str]) -> None:
    """``--poles -1,-2`` as --help shows it reaches the pole check (which says how many are
    needed), instead of argparse's 'expected one argument'."""
    assert main(["simulate", PLANAR, "--poles", "-1,-2"]) == 2
    err = capsys.readouterr().err
    assert "expected one argument" not in err
    assert "eigenvalues" in err and "for the internal-force loop" in err


def test_a_negative_number_in_exponent_form_is_a_value(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """``--reference -1e-1`` is the squeeze -0.1 N (argparse reads only plain ``-1`` and
    ``-0.5`` as numbers; this one said 'expected one argument')."""
    import json

    assert main(["simulate", PLANAR, "--reference", "-1e-1", "--duration", "0.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["reference"] == pytest.approx([-0.1])
    # an abbreviation argparse accepts is read alike (``--ref -1e-1`` said 'expected one
    # argument')
    assert main(["simulate", PLANAR, "--ref", "-1e-1", "--dur", "2e-1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["reference"] == pytest.approx([-0.1])


def test_help_shows_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    out = capsys.readouterr().out
    assert "(default: 10.0)" in out and "(default: decoupled)" in out
    assert "(default: None)" not in out and "(default: False)" not in out
    # zero defaults are defaults (0 == False had hidden --seed's and --estimate-error's)
    assert "noise (default: 0)" in out and "(default: 0.0)" in out


def test_recordings_are_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "a.rrd"
    assert main(["analyze", PLANAR, "--record", str(out)]) == 0
    assert f"recording: {out}" in capsys.readouterr().out
    out2 = tmp_path / "s.rrd"
    assert main(["simulate", PLANAR, "--duration", "1", "--json", "--record", str(out2)]) == 0
    cap = capsys.readouterr()
    assert f"recording: {out2}" in cap.err and "recording:" not in cap.out  # stdout: JSON only
    # the report's first line stays the outcome, the recording is named after it (it had
    # come first, above the verdict the README says opens the report)
    out3 = tmp_path / "t.rrd"
    assert main(["simulate", PLANAR, "--duration", "0.2", "--record", str(out3)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("outcome: ") and lines[-1] == f"recording: {out3}"


def test_a_signed_reference_is_reported_with_its_sign(capsys: pytest.CaptureFixture[str]) -> None:
    """``--reference -1`` used to read as "final ‖e_ti‖ = 1 N" alone; the report now states the
    squeeze asked for, signed, and what a negative one means."""
    assert main(["simulate", PLANAR, "--reference", "-1", "--duration", "1"]) == 0
    out = capsys.readouterr().out
    assert "squeeze reference -1 N (negative: the contacts are asked to pull" in out
    # the reached internal force is not an error: the line says what it is
    assert "internal force reached: ‖e_ti‖ = " in out and "N at the end, relative tracking" in out
    assert main(["simulate", PLANAR, "--reference", "0.5", "--duration", "1", "--json"]) == 0
    import json

    assert json.loads(capsys.readouterr().out)["squeeze"] == 0.5


def test_python_dash_m_runs_the_cli() -> None:
    """``python -m geograsp`` is the same command line (exit codes included)."""
    import subprocess
    import sys

    ok = subprocess.run(
        [sys.executable, "-m", "geograsp", "--version"], capture_output=True, text=True
    )
    assert ok.returncode == 0 and ok.stdout.startswith("geograsp ")
    bad = subprocess.run(
        [sys.executable, "-m", "geograsp", "analyse"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "did you mean 'analyze'" in bad.stderr


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--reference", "1e300"], "--reference"),  # NaN metrics and overflow warnings before
        (["--reference", "1e-320"], "--reference"),  # a subnormal
        (["--wrench", "1e300,0,0"], "--wrench"),
        (["--estimate-error", "1e300", "--sensors", "joints+forces"], "--estimate-error"),
        (["--poles", "-1e300," + ",".join(["-1"] * 8)], "--poles"),
        (["--poles", "nan,-1"], "--poles"),
        (["--observer-poles", "-1e300", "--sensors", "joints+forces"], "--observer-poles"),
    ],
)
def test_numbers_on_the_command_line_have_the_scene_bounds(
    argv: list[str], flag: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Values a scene could not hold (0 or magnitudes 1e-30..1e30) are one line naming the flag
    and the bound, exit 2, with nothing on stderr but that line."""
    assert main(["simulate", PLANAR, *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"geograsp: error: {flag}: got ")
    assert "1e-30" in err[0] and "1e+30" in err[0]


def test_repair_that_the_route_does_not_need_is_said(capsys: pytest.CaptureFixture[str]) -> None:
    """On the hand-placed Panda embrace H2 fails and V* decouples: ``--repair`` changes nothing,
    and the report says so instead of staying silent (a review found the flag doing nothing
    on every shipped scene whose H2 fails); without ``--repair`` nothing is said."""
    scene = str(ROOT / "urdf" / "scenes" / "panda_embrace.yaml")
    assert main(["simulate", scene, "--repair", "--duration", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "route vstar" in out
    assert "--repair not applied: route vstar decouples with the grasp's own stiffness" in out
    assert main(["simulate", scene, "--duration", "0.5"]) == 0
    assert "--repair" not in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (["--duration", "abc"], "--duration: got 'abc', expected a number"),
        (["--seed", "x"], "--seed: got 'x', expected a whole number"),
        (["--sensors", "foo"], "--sensors: got 'foo', expected one of 'full', 'joints'"),
        (["--reference", "lots"], "--reference: got 'lots', expected an internal force [N]"),
    ],
)
def test_argparse_mistakes_read_like_every_other(
    args: list[str], line: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """A bad flag value caught by argparse is one line in the form of every other mistake
    (``FIELD: got VALUE, expected WHAT``), exit 2, not argparse's "argument --duration: invalid
    float value: 'abc'"."""
    with pytest.raises(SystemExit) as e:
        main(["simulate", PLANAR, *args])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"geograsp: error: {line}") and err.count("\n") == 1


def test_pole_mistakes_name_the_flag(capsys: pytest.CaptureFixture[str]) -> None:
    """A pole list the library refuses is named by the flag the user typed (``--poles``,
    ``--observer-poles``), not by the library's argument."""
    assert main(["simulate", PLANAR, "--poles", "-1,-2"]) == 2
    assert capsys.readouterr().err.startswith("geograsp: error: --poles: got 2 eigenvalues")
    args = ["simulate", PLANAR, "--sensors", "joints+forces", "--observer-poles", "-1,-2"]
    assert main(args) == 2
    assert capsys.readouterr().err.startswith("geograsp: error: --observer-poles: got 2 eig")


def test_a_negative_seed_is_a_mistake_not_an_internal_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """numpy's generators refuse negative seeds; ``--seed -3`` with ``--noise`` ended in
    "internal error: ValueError" (found by a review)."""
    args = ["simulate", PLANAR, "--sensors", "joints+forces", "--noise", "--seed", "-3"]
    assert main(args) == 2
    assert capsys.readouterr().err.startswith("geograsp: error: --seed: got -3, expected a whole")


def test_a_duration_shorter_than_the_step_names_the_duration(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The command line has no ``dt``: a too-short ``--duration`` read "dt: got 0.001"."""
    assert main(["simulate", PLANAR, "--duration", "1e-9"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("geograsp: error: --duration: got 1e-09, expected at least one time step")


def test_the_repair_line_gives_the_change_per_contact(capsys: pytest.CaptureFixture[str]) -> None:
    """The text report of a repaired grasp gives each contact's change beside the total, and
    where the repaired stiffness is; the numbers are the JSON's."""
    import json

    scene = str(ROOT / "urdf" / "scenes" / "panda_embrace.yaml")
    assert main(["analyze", scene, "--json"]) == 0
    per = json.loads(capsys.readouterr().out)["stiffness_repair"]["per_contact"]
    assert main(["analyze", scene]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "stiffness repair" in x)
    assert f"(per contact {', '.join(f'{100 * c:.1f}%' for c in per)})" in line
    assert "stiffness_repair.K in --json" in line


def test_the_applied_wrench_is_stated(capsys: pytest.CaptureFixture[str]) -> None:
    """``--wrench`` changes the run (‖e_uc‖ from round-off to 1.8e-2 on the paper's case), so
    the report and the JSON say which wrench was applied; without one, JSON ``wrench`` is null
    and the text has no disturbance line."""
    import json

    args = ["simulate", PLANAR, "--duration", "1"]
    assert main([*args, "--wrench", "0.1,0,0"]) == 0
    assert "disturbance: object wrench [0.1, 0.0, 0.0] [N, N·m] (object)" in capsys.readouterr().out
    assert main([*args, "--wrench", "0.1,0,0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["wrench"] == [0.1, 0.0, 0.0]
    assert main([*args, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["wrench"] is None
    assert main(args) == 0
    assert "disturbance" not in capsys.readouterr().out


def test_a_scene_for_a_spec_and_a_spec_for_a_scene_say_so(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A scene file given to ``batch`` (or a spec to ``analyze``) is named for what it is: it
    read 'robot: got an unknown key' (or 'base: …'), true but no help."""
    root = Path(__file__).resolve().parents[1]
    scene = root / "urdf/scenes/allegro_cylinder.yaml"
    spec = root / "urdf/batches/allegro_cylinders.yaml"
    assert main(["batch", str(scene), "--out", str(tmp_path / "x.parquet")]) == 2
    err = capsys.readouterr().err
    assert "spec: got a scene file (allegro_cylinder.yaml has robot:)" in err
    assert "run one scene with geograsp analyze or simulate" in err
    assert main(["analyze", str(spec)]) == 2
    err = capsys.readouterr().err
    assert "scene: got a batch spec (allegro_cylinders.yaml has base:)" in err
    assert "run a spec with geograsp batch" in err


def test_a_grasp_without_coordinated_motion_says_there_is_no_leakage_to_measure(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Where Γ_uc = 0 the report says there is nothing to leak instead of 'max ‖e_uc‖ = 0',
    which read as perfect decoupling by either controller (found by the API review)."""
    scene = str(ROOT / "urdf/scenes/allegro_cylinder.yaml")
    assert main(["simulate", scene, "--duration", "0.1", "--controller", "baseline"]) == 0
    out = capsys.readouterr().out
    assert "object leakage: none to measure (Γ_uc = 0" in out and "max ‖e_uc‖" not in out
    assert main(["simulate", PLANAR, "--duration", "0.1"]) == 0
    assert "object leakage: max ‖e_uc‖ = " in capsys.readouterr().out


def test_an_observer_runs_default_recording_keeps_the_full_state_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``--record`` without a path names the file by controller, plant and, for a run on an
    observer's estimate, the sensor set: the observer run had replaced the full-state run's
    ``recordings/planar_squeeze_decoupled_linear.rrd`` without a word."""
    monkeypatch.chdir(tmp_path)
    scene = str(Path(PLANAR).resolve())
    assert main(["simulate", scene, "--duration", "0.2", "--record"]) == 0
    observed = ["--sensors", "joints+forces", "--estimate-error", "0.1"]
    assert main(["simulate", scene, "--duration", "0.2", *observed, "--record"]) == 0
    got = sorted(p.name for p in (tmp_path / "recordings").iterdir())
    assert got == [
        "planar_squeeze_decoupled_linear.rrd",
        "planar_squeeze_decoupled_linear_joints+forces.rrd",
    ]
