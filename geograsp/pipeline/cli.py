"""The ``geograsp`` command line. Each subcommand calls plain library functions.

User mistakes (any :class:`~geograsp.errors.GeograspError`) print one line on stderr and exit
with code 2, without a traceback. ``simulate`` exits 3 when the run finished but the grasp did
not hold (a contact slipped or separated, or the plant diverged).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from geograsp.errors import GeograspError, GeograspWarning, InputError, described
from geograsp.pipeline.cli_parser import _joined_lists, build_parser

NOT_HELD = 3
"""Exit code of ``simulate`` when the grasp did not hold."""


def _cmd_paper(args: argparse.Namespace) -> int:
    from geograsp.pipeline.casestudy import format_case_study, run_case_study

    print(format_case_study(run_case_study()))
    return 0


def _cmd_model(args: argparse.Namespace) -> int:
    from geograsp.model import build_model, dumps, format_model, load_scene, model_to_json

    gm = build_model(load_scene(args.scene))
    if args.json:
        print(dumps(model_to_json(gm, geometric=args.geometric)))
    else:
        from geograsp.model.report import geometric_share

        share = geometric_share(gm.linearize(geometric=True))
        print(format_model(gm))
        how = "included" if args.geometric else "dropped as in the paper; --geometric adds it"
        print(f"  geometric stiffness (preload, gravity; {how}): {share:.2e} of ‖Sᵀ K S‖")
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from geograsp.analysis.analyze import analysis_to_json, analyze, format_analysis
    from geograsp.model import build_model, dumps, load_scene

    record = None if args.record is None else _record_path(args.record, args.scene, "analysis")
    gm = build_model(load_scene(args.scene))
    sizes = [c.rows for c in gm.contacts]
    lin = gm.linearize(geometric=args.geometric)
    a = analyze(lin, sizes, repair=True, diagonal=args.diagonal)
    from geograsp.analysis.squeeze import grasp_squeeze
    from geograsp.model.report import format_grasp_forces, grasp_forces_to_json

    sq = grasp_squeeze(gm, lin, a)
    doc = analysis_to_json(a)
    doc["grasp_forces"] = grasp_forces_to_json(gm)
    doc["squeeze"] = sq.to_json()
    links = [c.link for c in gm.contacts]
    text = format_grasp_forces(gm) + "\n" + sq.summary(links) + "\n" + format_analysis(a)
    if gm.actuation is not None:
        text = gm.actuation.summary() + "\n" + text
        doc["actuation"] = gm.actuation.to_json()
    if args.sensors is not None:
        from geograsp.analysis.sensors import detectability
        from geograsp.pipeline.run import scene_sensors

        det = detectability(lin, scene_sensors(gm, lin, args.sensors))
        doc["detectability"] = det.to_json()
        text += "\n" + det.summary()
    if args.repair and a.repair is not None and a.repair.K is not None:
        from geograsp.analysis.analyze import repaired_model

        applied = analyze(repaired_model(lin, a.repair.K, sizes), sizes)
        doc["repaired"] = analysis_to_json(applied)
        text += "\n\nwith the repaired stiffness applied (--repair):\n" + format_analysis(applied)
    print(dumps(doc) if args.json else text)
    if record is not None:  # after the report, whose first lines are the verdicts
        from geograsp.pipeline.record import write_recording

        write_recording(record, gm, a)
        _wrote(record, args.json)
    return 0


def _numbers(text: str, flag: str) -> np.ndarray:
    from geograsp.errors import InputError

    try:
        return np.array([float(x) for x in text.replace(",", " ").split()])
    except ValueError:
        raise InputError(flag, text, "comma-separated numbers") from None


def _poles(text: str | None, flag: str = "--poles") -> np.ndarray | None:
    from geograsp.errors import InputError

    if text is None:
        return None
    from geograsp.model.fields import MAGNITUDES, in_magnitude

    out = []
    for item in text.replace(",", " ").split():
        try:
            z = complex(item.replace("i", "j"))
        except ValueError:
            raise InputError(flag, item, "numbers like -1, -2.5, -1+2j") from None
        if not in_magnitude(z):
            raise InputError(flag, item, f"eigenvalues [1/s], {MAGNITUDES}")
        out.append(z)
    return np.array(out)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from geograsp.model import dumps
    from geograsp.pipeline.run import format_run, run_scene, run_to_json

    tag = f"{args.controller}_{args.plant}"
    if args.sensors not in (None, "full"):  # an observer run keeps the full-state one's file
        tag += f"_{args.sensors}"
    record = None if args.record is None else _record_path(args.record, args.scene, tag)
    run = run_scene(
        args.scene,
        controller=args.controller,
        plant=args.plant,
        reference=args.reference,
        duration=args.duration,
        poles=_poles(args.poles),
        repair=args.repair,
        geometric=True if args.geometric else None,
        wrench=None if args.wrench is None else _numbers(args.wrench, "--wrench"),
        progress=sys.stderr.isatty(),
        sensors=args.sensors,
        observer_poles=_poles(args.observer_poles, "--observer-poles"),
        noise=args.noise,
        estimate_error=args.estimate_error,
        seed=args.seed,
    )
    # the report first (its first line is the outcome), then the recording
    print(dumps(run_to_json(run)) if args.json else format_run(run), flush=True)
    if record is not None:
        from geograsp.pipeline.record import write_recording

        write_recording(record, run.model, run.analysis, {args.controller: run})
        _wrote(record, args.json)
    return 0 if run.simulation.metrics.held else NOT_HELD


def _wrote(path: Path, json_out: bool) -> None:
    """Say where a file went: on stderr when stdout carries one JSON document."""
    print(f"recording: {path}", file=sys.stderr if json_out else sys.stdout)


def _record_path(value: str, scene: str, tag: str) -> Path:
    """The recording path of ``--record`` (no value: ``recordings/<scene>_<tag>.rrd``), checked
    before the run: a path ending in .rrd in a folder geograsp can write to."""
    p = Path("recordings") / f"{Path(scene).stem}_{tag}.rrd" if value == "" else Path(value)
    return _rrd_path(p, value or str(p))


def _rrd_path(p: Path, value: str) -> Path:
    """``--record``'s ``p`` (given as ``value``): a path ending in .rrd in a folder geograsp can
    write to (checked before the work that fills it)."""
    from geograsp.errors import InputError
    from geograsp.pipeline._paths import writable_dir

    if p.suffix != ".rrd":
        raise InputError("--record", value, "a path ending in .rrd")
    if p.is_dir():  # it was renamed onto after the whole run: IsADirectoryError
        raise InputError("--record", value, "a recording file path, not a directory")
    writable_dir(p.parent, "--record", value)
    return p


def _cmd_batch(args: argparse.Namespace) -> int:
    from geograsp.pipeline.batch import load_spec, run_batch
    from geograsp.pipeline.batch.execute import available_cores

    spec = load_spec(args.spec)
    result = run_batch(
        spec,
        Path(args.out),
        workers=args.workers if args.workers is not None else available_cores(),
        scheduler=args.scheduler,
        record_dir=Path(args.record) if args.record else None,
        simulate=args.simulate or False,
        limit=args.limit,
        quiet=bool(os.environ.get("CI")),
    )
    print(result.summary.format())
    print(f"table: {result.table}; histograms: {result.histograms}")
    if args.record:
        print(f"recordings: {args.record} (grasp_NNNNNN.rrd a grasp; docs/recordings.md)")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from geograsp.errors import InputError
    from geograsp.pipeline.record import view

    for p in args.paths:
        if not Path(p).is_file() or Path(p).suffix != ".rrd":
            raise InputError("view", p, "an existing .rrd file")
    if args.screenshot is not None:
        return _screenshot(args)
    if args.time is not None:
        raise InputError("--time", args.time, "--time only with --screenshot OUT.png")
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise InputError(
            "view",
            described("no display (DISPLAY and WAYLAND_DISPLAY unset)"),
            "a graphical session; on a headless machine render a PNG with `geograsp view "
            "FILE.rrd --screenshot OUT.png`, copy the .rrd files to a machine with a screen, "
            "or serve them with `rerun --web-viewer FILE.rrd` (batch grasp files: add "
            "`--asset DIR/robot.rrd`)",
        )
    return view(args.paths)


def _screenshot(args: argparse.Namespace) -> int:
    from geograsp.errors import InputError
    from geograsp.pipeline.record.screenshot import renderer_available, screenshot

    out = Path(args.screenshot)
    if out.suffix.lower() != ".png":
        raise InputError("--screenshot", args.screenshot, "a .png file to write")
    if not renderer_available():
        from geograsp.pipeline.record.screenshot import NO_RENDERER

        raise InputError("view --screenshot", described("no Vulkan driver found"), NO_RENDERER)
    shot = screenshot(args.paths, out, time=args.time)
    at = "" if shot.time is None else f" at sim_time {shot.time:.3g} s"
    if args.time is not None and shot.time != args.time:  # clamped (or no timeline at all)
        lo, hi = shot.time_range or (0.0, 0.0)
        span = f"{lo:.3g} to {hi:.3g} s" if hi > lo else f"one instant, {lo:.3g} s"
        at += (
            f" (--time {args.time:g} is outside the recording's {span})"
            if shot.time_range is not None
            else f" (--time {args.time:g}: the recording has no sim_time timeline)"
        )
    print(f"screenshot: {shot.path}{at}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from pathlib import Path

    from geograsp.pipeline._paths import writable_dir
    from geograsp.pipeline.demo import run_demo

    writable_dir(Path(args.out), "--out", args.out)
    record = _rrd_path(Path(args.record), args.record) if args.record else None
    print(run_demo(Path(args.out), record))
    return 0


def _cmd_schema(args: argparse.Namespace) -> int:
    from geograsp.schema import dumps

    print(dumps(args.format))
    return 0


COMMANDS = {
    "paper": _cmd_paper,
    "model": _cmd_model,
    "analyze": _cmd_analyze,
    "simulate": _cmd_simulate,
    "demo": _cmd_demo,
    "batch": _cmd_batch,
    "view": _cmd_view,
    "schema": _cmd_schema,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse ``argv`` and run the subcommand; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(_joined_lists(sys.argv[1:] if argv is None else list(argv)))
    with warnings.catch_warnings():
        shown = warnings.showwarning  # the caller's (pytest's, say), for others' warnings

        def one_line(
            message: Warning | str,
            category: type[Warning],
            filename: str,
            lineno: int,
            file: TextIO | None = None,
            line: str | None = None,
        ) -> None:
            """The library's warnings as one line on stderr, like its errors (Python's own
            format named an internal file and repeated its source line)."""
            if issubclass(category, GeograspWarning):
                print(f"geograsp: warning: {message}", file=sys.stderr)
            else:
                shown(message, category, filename, lineno, file, line)

        warnings.showwarning = one_line
        return _run(args)


FLAGS: dict[str, dict[str, str]] = {
    "simulate": {
        "controller": "--controller", "plant": "--plant", "reference": "--reference",
        "value": "--reference", "duration": "--duration", "poles": "--poles",
        "wrench": "--wrench", "sensors": "--sensors", "observer_poles": "--observer-poles",
        "estimate_error": "--estimate-error", "noise": "--noise", "seed": "--seed",
    },
    "analyze": {"sensors": "--sensors"},
    "batch": {
        "workers": "--workers", "limit": "--limit", "simulate": "--simulate", "out": "--out",
        "record_dir": "--record", "scheduler": "--scheduler",
    },
}  # fmt: skip
"""The library's arguments each command passes from a flag: a mistake the library names by
its argument (``duration``, as a Python caller wrote it) is named by the flag the user typed
(``--duration``). Only plain :class:`InputError`s: a scene's or a spec's own field (a
:class:`SceneError`, or a spec key) keeps its name."""


def _run(args: Any) -> int:
    try:
        return int(COMMANDS[args.command](args))
    except GeograspError as e:
        flag = FLAGS.get(args.command, {}).get(getattr(e, "field", ""))
        if type(e) is InputError and flag is not None:
            e = InputError(flag, e.value, e.expected)
        print(f"geograsp: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("geograsp: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `geograsp ... | head`: the reader left; the work is done
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, as a shell reports it
    except Exception as e:  # a bug, not a user mistake: one line unless asked for the trace
        if args.traceback:
            raise
        first = (str(e).strip().splitlines() or [""])[0][:200]
        print(
            f"geograsp: internal error: {type(e).__name__}: {first} (rerun with --traceback "
            "and report it)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
