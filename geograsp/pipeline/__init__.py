"""Pipeline stage: case study, simulation, recording, batch and the command line.

The names a script needs most are here, loaded on first use (so that ``geograsp --help`` and
``import geograsp.pipeline.cli`` pay for none of them): :func:`run_scene` (build, analyse,
design and simulate one scene, as the ``simulate`` command) and :func:`format_run`,
:func:`simulate_linear` / :func:`simulate_nonlinear`, :func:`write_recording`,
:func:`run_batch` and :func:`load_spec`, :class:`Estimation` and
:func:`object_position_error` (an observer run)."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_LAZY = {
    "Run": "geograsp.pipeline.run",
    "run_scene": "geograsp.pipeline.run",
    "format_run": "geograsp.pipeline.run",
    "Simulation": "geograsp.pipeline.simulate",
    "simulate_linear": "geograsp.pipeline.simulate",
    "simulate_nonlinear": "geograsp.pipeline.simulate",
    "write_recording": "geograsp.pipeline.record",
    "run_batch": "geograsp.pipeline.batch",
    "load_spec": "geograsp.pipeline.batch",
    "Estimation": "geograsp.pipeline.estimation",
    "object_position_error": "geograsp.pipeline.estimation",
}

if TYPE_CHECKING:
    from geograsp.pipeline.batch import load_spec, run_batch
    from geograsp.pipeline.estimation import Estimation, object_position_error
    from geograsp.pipeline.record import write_recording
    from geograsp.pipeline.run import Run, format_run, run_scene
    from geograsp.pipeline.simulate import Simulation, simulate_linear, simulate_nonlinear


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'geograsp.pipeline' has no attribute {name!r}")


__all__ = [
    "Estimation",
    "Run",
    "Simulation",
    "format_run",
    "load_spec",
    "object_position_error",
    "run_batch",
    "run_scene",
    "simulate_linear",
    "simulate_nonlinear",
    "write_recording",
]
