"""Pipeline stage: case study, simulation, recording, batch and the command line.

The names a script needs most are here, loaded on first use (so that ``geograsp --help`` and
``import geograsp.pipeline.cli`` pay for none of them): :func:`run_scene` (build, analyse,
design and simulate one scene, as the ``simulate`` command) and :func:`format_run`,
:func:`simulate_linear` / :func:`simulate_nonlinear`, :func:`write_recording`,
:func:`run_batch` and :func:`load_spec`, :class:`Estimation` and
:func:`object_position_error` (an observer run)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from geograsp._lazy import lazy_names

_LAZY = {  # module: the names it hands out here
    "geograsp.pipeline.run": ("Run", "run_scene", "format_run"),
    "geograsp.pipeline.simulate": ("Simulation", "simulate_linear", "simulate_nonlinear"),
    "geograsp.pipeline.record": ("write_recording",),
    "geograsp.pipeline.batch": ("run_batch", "load_spec"),
    "geograsp.pipeline.estimation": ("Estimation", "object_position_error"),
}

if TYPE_CHECKING:
    from geograsp.pipeline.batch import load_spec, run_batch
    from geograsp.pipeline.estimation import Estimation, object_position_error
    from geograsp.pipeline.record import write_recording
    from geograsp.pipeline.run import Run, format_run, run_scene
    from geograsp.pipeline.simulate import Simulation, simulate_linear, simulate_nonlinear


__getattr__ = lazy_names(__name__, _LAZY)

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
