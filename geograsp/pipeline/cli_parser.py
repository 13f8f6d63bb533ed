"""The ``geograsp`` argument parser: subcommands, options with their defaults in ``--help``,
one-line errors with a did-you-mean, and negative number lists that need no ``=``."""

from __future__ import annotations

import argparse
from typing import Any, NoReturn

SENSOR_SETS = ("full", "joints", "joints+forces", "joints+object_pose")
"""``--sensors`` (:data:`geograsp.analysis.sensors.SENSOR_SETS`, repeated here so that
``--help`` does not import numpy; a test checks they are equal)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2 (argparse's own convention)
        if message.startswith("unrecognized arguments: "):  # as typed, not as joined
            words = message.removeprefix("unrecognized arguments: ").split(" ")
            message = "unrecognized arguments: " + " ".join(_JOINED.get(w, w) for w in words)
        self.exit(2, f"geograsp: error: {_field_form(message)}{_suggestion(message)}\n")


_ARGPARSE_FORMS = (
    (r"^argument ([^:]+): invalid float value: (.*)$", r"\1: got \2, expected a number"),
    (r"^argument ([^:]+): invalid int value: (.*)$", r"\1: got \2, expected a whole number"),
    (
        r"^argument ([^:]+): invalid choice: (.*) \(choose from (.*)\)$",
        r"\1: got \2, expected one of \3",
    ),
    (r"^argument ([^:]+): (got .*)$", r"\1: \2"),
)
"""argparse's own messages for a bad value, in the form of every other mistake (``FIELD: got
VALUE, expected WHAT``); others (a missing argument, an unknown flag) are left as they are."""


def _field_form(message: str) -> str:
    import re

    for pattern, form in _ARGPARSE_FORMS:
        if re.match(pattern, message):
            return re.sub(pattern, form, message)
    return message


class _Defaults(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default in ``--help`` when it has one worth saying (not None/False)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        # identity, not ==: 0 and 0.0 equal False and are defaults worth saying
        if action.default is None or action.default is False or action.default == argparse.SUPPRESS:
            return action.help
        return super()._get_help_string(action)


class _SubParser(_Parser):
    """A subcommand's parser: ``--help`` shows each option's default."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _Defaults)
        super().__init__(*args, **kwargs)


def _suggestion(message: str) -> str:
    """``(did you mean …?)`` for a misspelt flag, subcommand or choice in an argparse message:
    a bad choice is matched against that argument's own choices (``schema scen`` had been
    offered the subcommand 'schema'), and a flag of another subcommand is named as such (``demo
    --poles`` had been asked whether it meant '--poles')."""
    import difflib
    import re

    m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
    if m:
        choices = re.findall(r"'([^']*)'", m.group(2))
        near = difflib.get_close_matches(m.group(1), choices, n=1)
        return f" (did you mean '{near[0]}'?)" if near else ""
    m = re.search(r"unrecognized arguments: (.*)", message)
    if m:
        parser = build_parser()
        subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        owners: dict[str, list[str]] = {}
        for name, sp in subs.choices.items():
            for o in {o for a in sp._actions for o in a.option_strings}:
                owners.setdefault(o, []).append(name)
        for o in {o for a in parser._actions for o in a.option_strings}:
            owners.setdefault(o, []).append("geograsp")
        for word in m.group(1).split():
            flag = word.split("=")[0]
            if not word.startswith("-"):
                continue
            if flag in owners:
                who = ", ".join(f"'{n}'" for n in owners[flag])
                return f" ({flag} is an option of {who})"
            near = difflib.get_close_matches(flag, sorted(owners), n=1)
            if near:
                return f" (did you mean '{near[0]}'?)"
    return ""


def _reference(text: str) -> float | str:
    """``--reference``: a number [N] or ``auto``."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"got {text!r}, expected an internal force [N] or 'auto'"
        ) from None


def _output_args(p: argparse.ArgumentParser) -> None:
    """``--json`` and ``--record [PATH]``, shared by analyze and simulate."""
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument(
        "--record",
        nargs="?",
        const="",
        default=None,
        metavar="PATH",
        help="write a Rerun recording (default recordings/<scene>_<what>.rrd: analysis, or "
        "<controller>_<plant>[_<sensors>])",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    from geograsp import __version__

    p = _Parser(
        prog="geograsp",
        description="Analysis and control of internal forces in "
        "robotic power grasps (geometric approach). Exit codes: 0 done, 2 a mistake in the "
        "input (one line on stderr), 3 simulate: the grasp did not hold, 1 an internal error, "
        "130 interrupted, 141 the reader of stdout left.",
    )
    p.add_argument("--version", action="version", version=f"geograsp {__version__}")
    p.add_argument(
        "--traceback", action="store_true", help="show the Python traceback of an internal error"
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_SubParser)
    sub.add_parser("paper", help="run the subspace core on the paper's case-study matrices")
    sm = sub.add_parser("model", help="build the grasp model and linearization of a scene")
    sm.add_argument("scene", help="scene YAML file")
    sm.add_argument("--json", action="store_true", help="print one JSON document")
    sm.add_argument(
        "--geometric",
        action="store_true",
        help="include the geometric-stiffness terms the paper neglects",
    )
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
    sa.add_argument(
        "--sensors",
        default=None,
        choices=SENSOR_SETS,
        help="also report the grasp's detectability from this sensor set",
    )
    ss_ = sub.add_parser("simulate", help="synthesize a controller and simulate a step squeeze")
    ss_.add_argument("scene", help="scene YAML file")
    ss_.add_argument("--controller", default="decoupled", help="decoupled | baseline")
    ss_.add_argument("--plant", default="linear", help="linear | nonlinear")
    ss_.add_argument(
        "--reference",
        type=_reference,
        default=1.0,
        help=(
            "internal force step [N] along the default squeeze direction (signed), or 'auto': "
            "the squeeze of largest friction margin within 1 N (analyze reports it)"
        ),
    )
    ss_.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    ss_.add_argument(
        "--poles",
        default=None,
        help=(
            "eigenvalues, e.g. -1,-2,-1+1j,-1-1j: dim R_S + r for the internal-force loop, then "
            "the assignable ones of X/S (a wrong count says how many)"
        ),
    )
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
    ss_.add_argument(
        "--sensors",
        default=None,
        choices=SENSOR_SETS,
        help="what the robot measures (default: the scene's sensors, else full); other than "
        "full, the controller acts on a Kalman filter's estimate",
    )
    ss_.add_argument(
        "--observer-poles",
        default=None,
        help="a Luenberger observer instead: eig(A − L C), 2 (nv + d) of them (observable "
        "sensors only)",
    )
    ss_.add_argument(
        "--estimate-error",
        type=float,
        default=0.0,
        metavar="M",
        help="the estimate starts with the object's position off by M [m]",
    )
    ss_.add_argument("--noise", action="store_true", help="sensor noise at the sensor set's levels")
    ss_.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    _output_args(ss_)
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
    sb.add_argument(
        "--simulate",
        nargs="?",
        const="linear",
        default=None,
        choices=["linear", "nonlinear"],  # a spec path after it is then named, not swallowed
        metavar="PLANT",
        help="simulate each grasp's 2 s unit squeeze on PLANT: linear (default) | nonlinear",
    )
    sb.add_argument("--limit", type=int, default=None, help="only the first N grasps")
    sv = sub.add_parser("view", help="open the Rerun viewer on recordings")
    sv.add_argument("paths", nargs="+", help=".rrd files")
    sv.add_argument(
        "--screenshot",
        metavar="OUT.png",
        default=None,
        help="render headless to a PNG instead of opening a window (needs a Vulkan driver: "
        "apt-get install mesa-vulkan-drivers)",
    )
    sv.add_argument(
        "--time",
        type=float,
        default=None,
        metavar="T",
        help="with --screenshot: the sim_time to show [s] (default: the end)",
    )
    sc = sub.add_parser(
        "schema", help="print the JSON Schema of the scene or batch-spec format (for editors)"
    )
    sc.add_argument("format", choices=("scene", "batch"), help="scene | batch")
    return p


_LIST_FLAGS = (
    "--poles",
    "--wrench",
    "--observer-poles",
    "--reference",
    "--estimate-error",
    "--duration",
    "--time",
)
"""Flags whose value may start with ``-``: lists, and numbers argparse does not read as one
(``-1e-1``: only plain ``-1`` and ``-0.5`` are)."""


_JOINED: dict[str, str] = {}
"""The words :func:`_joined_lists` joined, as the user typed them."""


def _joined_lists(argv: list[str]) -> list[str]:
    """``--poles -1,-2`` as ``--poles=-1,-2`` and ``--reference -1e-1`` as
    ``--reference=-1e-1``: argparse takes a value starting with ``-`` for a flag unless it is one
    plain number. An abbreviation argparse accepts (``--ref -1e-1``) is joined alike and left
    to argparse to resolve (or to refuse as ambiguous). The joined words are remembered
    (``_JOINED``), so that a flag refused as another subcommand's is echoed as typed."""
    out: list[str] = []
    _JOINED.clear()  # this call's words only
    i = 0
    while i < len(argv):
        a = argv[i]
        flag = a.startswith("--") and len(a) > 2 and any(f.startswith(a) for f in _LIST_FLAGS)
        if flag and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            nxt = argv[i + 1]
            if nxt[1:2].isdigit() or nxt[1:2] == ".":
                out.append(f"{a}={nxt}")
                _JOINED[out[-1]] = f"{a} {nxt}"
                i += 2
                continue
        out.append(a)
        i += 1
    return out
