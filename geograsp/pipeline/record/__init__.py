"""Rerun recordings (.rrd) of an analysis and of simulations, for offline review.

This module orchestrates; it computes nothing the other stages do not already give. One
``rr.RecordingStream`` per file (never the global recording), finalized on normal exit, on an
exception and on SIGTERM (a handler turns SIGTERM into ``SystemExit`` while a file is written).

Entity layout (documented in docs/recordings.md):

* ``/`` view coordinates (right-handed, z up); ``/world/axes`` world axes.
* ``/world/<run>``: one subtree per run (``analysis``, ``decoupled``, ``baseline``), side by side
  along world y; ``robot_<run>/…`` the robot from Rerun's URDF importer (meshes as Asset3D,
  joints animated on ``/world/<run>/tf/<joint>``), attached to ``/world/<run>``.
* ``/world/<run>/object``: the object pose over time, with ``shape`` and ``gamma_uc`` (the
  rigid-body motion direction Γ_uc, translational part) below it.
* ``/world/<run>/contacts/points``; ``…/contacts/force`` and ``…/contacts/internal`` arrows of
  the contact forces and their internal-force part ``P_NG t`` (one scale for the file, stated
  in the report); ``…/internal_forces/dir_<k>`` the reachable internal-force directions.
* ``/series/e_ti_norm``, ``/series/e_uc_norm`` (one column per run, named), and per run
  ``/series/<run>/e_ti`` (tracked coordinates), ``/series/<run>/tau`` (joint torques) and
  ``/series/<run>/normal_forces``; timeline ``sim_time``.
* ``/report`` (markdown), ``/scene`` (the scene file), ``/matrices/J``, ``/matrices/G``,
  ``/matrices/F/<run>`` (tensors). The blueprint is stored in the file.

Modules: ``write`` (``write_recording``), ``blueprint`` (the layout), ``robot`` (robot, object,
contacts and forces), ``series`` (time series), ``text`` (ASCII text, colours), ``view``.
"""

from __future__ import annotations

from geograsp.pipeline.record.blueprint import blueprint
from geograsp.pipeline.record.text import APP_ID, RUN_COLORS, ascii_text
from geograsp.pipeline.record.view import view, view_command
from geograsp.pipeline.record.write import write_recording

__all__ = [
    "APP_ID",
    "RUN_COLORS",
    "ascii_text",
    "blueprint",
    "view",
    "view_command",
    "write_recording",
]
