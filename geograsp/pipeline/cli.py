"""The ``geograsp`` command line. Each subcommand calls plain library functions.

User mistakes (any :class:`~geograsp.errors.GeograspError`) print one line on stderr and exit
with code 2, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import NoReturn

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
        from geograsp.model.grasp import geometric_share
        from geograsp.model.plant import build_plant

        share = geometric_share(gm, build_plant(gm).geometric_stiffness())
        print(format_model(gm))
        how = "included" if args.geometric else "dropped as in the paper; --geometric adds it"
        print(f"  geometric stiffness (preload, gravity; {how}): {share:.2e} of ‖Sᵀ K S‖")
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from geograsp.analysis.analyze import analysis_to_json, analyze, format_analysis
    from geograsp.model import build_model, dumps, load_scene

    gm = build_model(load_scene(args.scene))
    sizes = [c.rows for c in gm.contacts]
    lin = gm.linearize(geometric=args.geometric)
    a = analyze(lin, sizes, repair=True, diagonal=args.diagonal)
    doc = analysis_to_json(a)
    text = format_analysis(a)
    if args.repair and a.repair is not None and a.repair.K is not None:
        from geograsp.analysis.analyze import repaired_model

        applied = analyze(repaired_model(lin, a.repair.K, sizes), sizes)
        doc["repaired"] = analysis_to_json(applied)
        text += "\n\nwith the repaired stiffness applied (--repair):\n" + format_analysis(applied)
    print(dumps(doc) if args.json else text)
    return 0


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2 (argparse's own convention)
        self.exit(2, f"geograsp: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    p = _Parser(
        prog="geograsp",
        description="Analysis and control of internal forces in "
        "robotic power grasps (geometric approach).",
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
    sa.add_argument("--json", action="store_true", help="print one JSON document")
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


if __name__ == "__main__":
    sys.exit(main())
