"""Opening recordings in the Rerun viewer."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

Array = np.ndarray


def view_command(paths: Sequence[str]) -> list[str]:
    """The viewer command line for ``paths``: the real Rerun binary (so it exits with us), and
    for batch recordings (``grasp_*.rrd`` next to the batch's ``robot.rrd``) ``--asset
    robot.rrd``, which puts the robot the grasp files leave out back into every one of them."""
    import rerun_cli

    binary = Path(rerun_cli.__file__).parent / "rerun"
    given = {Path(p).resolve() for p in paths}
    assets: list[str] = []
    for p in map(Path, paths):
        robot = p.with_name("robot.rrd")
        if (
            p.name.startswith("grasp_")
            and robot.is_file()
            and robot.resolve() not in given
            and str(robot) not in assets
        ):
            assets.append(str(robot))
    return [str(binary), *(a for r in assets for a in ("--asset", r)), *paths]


def view(paths: Sequence[str]) -> int:
    """Open the Rerun viewer on recordings (see :func:`view_command`)."""
    import subprocess

    return subprocess.call(
        view_command(paths), stdin=subprocess.DEVNULL if not sys.stdin.isatty() else None
    )
