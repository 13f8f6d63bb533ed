"""The ``geograsp`` command line. Each subcommand calls plain library functions.

User mistakes (any :class:`~geograsp.errors.GeograspError`) print one line on stderr and exit
with code 2, without a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from geograsp.errors import GeograspError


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
        from geograsp.model.plant import build_plant
        from geograsp.model.report import geometric_share

        share = geometric_share(gm, build_plant(gm).geometric_stiffness())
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
    if record is not None:
        from geograsp.pipeline.record import write_recording

        write_recording(record, gm, a)
    doc = analysis_to_json(a)
    text = format_analysis(a)
    if args.repair and a.repair is not None and a.repair.K is not None:
        from geograsp.analysis.analyze import repaired_model

        applied = analyze(repaired_model(lin, a.repair.K, sizes), sizes)
        doc["repaired"] = analysis_to_json(applied)
        text += "\n\nwith the repaired stiffness applied (--repair):\n" + format_analysis(applied)
    print(dumps(doc) if args.json else text)
    return 0


def _numbers(text: str, flag: str) -> np.ndarray:
    from geograsp.errors import InputError

    try:
        return np.array([float(x) for x in text.replace(",", " ").split()])
    except ValueError:
        raise InputError(flag, text, "comma-separated numbers") from None


def _poles(text: str | None) -> np.ndarray | None:
    from geograsp.errors import InputError

    if text is None:
        return None
    out = []
    for item in text.replace(",", " ").split():
        try:
            out.append(complex(item.replace("i", "j")))
        except ValueError:
            raise InputError("--poles", item, "numbers like -1, -2.5, -1+2j") from None
    return np.array(out)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from geograsp.model import dumps
    from geograsp.pipeline.run import format_run, run_scene, run_to_json

    tag = f"{args.controller}_{args.plant}"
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
    )
    if record is not None:
        from geograsp.pipeline.record import write_recording

        write_recording(
            record,
            run.model,
            run.analysis,
            {args.controller: run},
        )
    print(dumps(run_to_json(run)) if args.json else format_run(run))
    return 0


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
    writable_dir(p.parent, "--record", value)
    return p


def _cmd_batch(args: argparse.Namespace) -> int:
    from geograsp.pipeline.batch import load_spec, run_batch

    spec = load_spec(args.spec)
    _, summary = run_batch(
        spec,
        Path(args.out),
        workers=args.workers if args.workers is not None else _available_cores(),
        scheduler=args.scheduler,
        record_dir=Path(args.record) if args.record else None,
        simulate=args.simulate,
        limit=args.limit,
        quiet=bool(os.environ.get("CI")),
    )
    print(summary.format())
    print(f"table: {args.out}; histograms: {Path(args.out).with_suffix('.png')}")
    return 0


def _available_cores() -> int:
    """The cores this process may run on (its CPU affinity, e.g. a container's limit)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _cmd_view(args: argparse.Namespace) -> int:
    from geograsp.errors import InputError
    from geograsp.pipeline.record import view

    for p in args.paths:
        if not Path(p).is_file() or Path(p).suffix != ".rrd":
            raise InputError("view", p, "an existing .rrd file")
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise InputError(
            "view",
            "no display (DISPLAY and WAYLAND_DISPLAY unset)",
            "a graphical session; on a headless machine copy the .rrd files to one with a "
            "screen, or serve one with `rerun --web-viewer FILE.rrd`",
        )
    return view(args.paths)


def _cmd_demo(args: argparse.Namespace) -> int:
    from pathlib import Path

    from geograsp.pipeline._paths import writable_dir
    from geograsp.pipeline.demo import run_demo

    writable_dir(Path(args.out), "--out", args.out)
    record = _rrd_path(Path(args.record), args.record) if args.record else None
    print(run_demo(Path(args.out), record))
    return 0


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2 (argparse's own convention)
        self.exit(2, f"geograsp: error: {message}\n")


def _output_args(p: argparse.ArgumentParser) -> None:
    """``--json`` and ``--record [PATH]``, shared by analyze and simulate."""
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument(
        "--record",
        nargs="?",
        const="",
        default=None,
        metavar="PATH",
        help="write a Rerun recording (default recordings/<scene>_<what>.rrd)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    p = _Parser(
        prog="geograsp",
        description="Analysis and control of internal forces in "
        "robotic power grasps (geometric approach).",
    )
    p.add_argument(
        "--traceback", action="store_true", help="show the Python traceback of an internal error"
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sp = sub.add_parser("paper", help="run the subspace core on the paper's case-study matrices")
    sp.set_defaults(func=_cmd_paper)
    sm = sub.add_parser("model", help="build the grasp model and linearization of a scene")
    sm.add_argument("scene", help="scene YAML file")
    sm.add_argument("--json", action="store_true", help="print one JSON document")
    sm.add_argument(
        "--geometric",
        action="store_true",
        help="include the geometric-stiffness terms the paper neglects",
    )
    sm.set_defaults(func=_cmd_model)
    sa = sub.add_parser("analyze", help="structure, internal forces, H1/H2, V* test, K repair")
    sa.add_argument("scene", help="scene YAML file")
    _output_args(sa)
    sa.add_argument("--diagonal", action="store_true", help="diagonal-only stiffness repair")
    sa.add_argument(
        "--geometric",
        action="store_true",
        help="analyse eq. (1) with the geometric-stiffness terms",
    )
    sa.add_argument(
        "--repair",
        action="store_true",
        help="apply the repaired stiffness and analyse again (else only proposed)",
    )
    sa.set_defaults(func=_cmd_analyze)
    ss_ = sub.add_parser("simulate", help="synthesize a controller and simulate a step squeeze")
    ss_.add_argument("scene", help="scene YAML file")
    ss_.add_argument("--controller", default="decoupled", help="decoupled | baseline")
    ss_.add_argument("--plant", default="linear", help="linear | nonlinear")
    ss_.add_argument("--reference", type=float, default=1.0, help="internal force step [N]")
    ss_.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    ss_.add_argument("--poles", default=None, help="eigenvalues, e.g. '-1,-2,-1+1j,-1-1j'")
    ss_.add_argument(
        "--repair",
        action="store_true",
        help="use the repaired stiffness when decoupling is otherwise impossible",
    )
    ss_.add_argument(
        "--geometric",
        action="store_true",
        help="design on eq. (1) with geometric stiffness (default for nonlinear)",
    )
    ss_.add_argument(
        "--wrench",
        default=None,
        help="constant disturbance wrench on the object, object axes (d numbers)",
    )
    _output_args(ss_)
    ss_.set_defaults(func=_cmd_simulate)
    sd = sub.add_parser(
        "demo", help="the paper's case end to end: analysis, both controllers, figures"
    )
    sd.add_argument("--out", default="recordings", help="output folder")
    sd.add_argument(
        "--record",
        default=None,
        metavar="PATH",
        help="recording path (default <out>/paper_demo.rrd)",
    )
    sd.set_defaults(func=_cmd_demo)
    sb = sub.add_parser("batch", help="evaluate many grasps into a Parquet table")
    sb.add_argument("spec", help="batch spec YAML (scene list or generator)")
    sb.add_argument("--out", required=True, help="results table (.parquet); re-run to resume")
    sb.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: one per available core; 1 runs in this process)",
    )
    sb.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:port)")
    sb.add_argument(
        "--record",
        default=None,
        metavar="DIR",
        help="write one small .rrd per grasp and robot.rrd (rerun --asset)",
    )
    sb.add_argument("--simulate", action="store_true", help="simulate each grasp (linear, 2 s)")
    sb.add_argument("--limit", type=int, default=None, help="only the first N grasps")
    sb.set_defaults(func=_cmd_batch)
    sv = sub.add_parser("view", help="open the Rerun viewer on recordings")
    sv.add_argument("paths", nargs="+", help=".rrd files")
    sv.set_defaults(func=_cmd_view)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse ``argv`` and run the subcommand; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except GeograspError as e:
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
