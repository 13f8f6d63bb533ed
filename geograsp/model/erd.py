"""example-robot-data lookups: where its ``package://`` files live, the robot names it knows,
and the URDF, SRDF and reference posture of one of them (each cached per process)."""

from __future__ import annotations

import difflib
from functools import lru_cache
from pathlib import Path

from geograsp.errors import RobotError


@lru_cache(maxsize=1)
def erd_share_dir() -> Path:
    """The ``share`` folder that resolves ``package://example-robot-data/...`` URIs (looked up
    once per process: the installed package does not move)."""
    import example_robot_data as erd

    robots = Path(erd.getModelPath("panda_description/urdf/panda.urdf"))
    return robots.parent.parent.resolve()


def erd_robot_names() -> list[str]:
    """The robot names example-robot-data knows."""
    from example_robot_data.robots_loader import ROBOTS

    return sorted(ROBOTS)


@lru_cache(maxsize=64)
def resolve_erd(name: str) -> tuple[Path, Path | None, str | None]:
    """URDF path, SRDF path (or None) and reference posture name of an example-robot-data robot
    (cached per process).

    Raises:
        RobotError: unknown robot name (the valid names are listed).
    """
    from example_robot_data.robots_loader import ROBOTS

    if name not in ROBOTS:
        near = difflib.get_close_matches(name, list(ROBOTS), n=1)
        hint = f" (did you mean '{near[0]}'?)" if near else ""
        raise RobotError(
            "robot.name", name, f"an example-robot-data robot{hint}: {', '.join(sorted(ROBOTS))}"
        )
    loader = ROBOTS[name]
    robots = erd_share_dir() / "example-robot-data" / "robots"
    urdf = robots / loader.path / loader.urdf_subpath / loader.urdf_filename
    srdf_name = getattr(loader, "srdf_filename", "") or ""
    srdf = (
        robots / loader.path / getattr(loader, "srdf_subpath", "srdf") / srdf_name
        if srdf_name
        else None
    )
    return (
        urdf,
        srdf if srdf is not None and srdf.is_file() else None,
        getattr(loader, "ref_posture", None),
    )
