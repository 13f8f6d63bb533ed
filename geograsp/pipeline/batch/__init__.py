"""Batch evaluation of many grasps into a Parquet table, locally or on a Dask cluster.

A batch spec (YAML) is either a list of scene files::

    scenes: [../scenes/allegro_cylinder.yaml, ../scenes/panda_embrace.yaml]

or a generator around a base scene::

    base: ../scenes/allegro_cylinder.yaml   # robot, q0, contact parameters, squeeze
    count: 400
    seed: 7
    object:                                  # the object family: ranges are sampled uniformly
      shape: cylinder                        # box | cylinder | sphere
      radius: [0.030, 0.045]                 # [m]; box: size_x, size_y, size_z
      length: [0.15, 0.25]
      mass: [0.2, 0.5]                       # [kg] (or density: [...] [kg/m³])
    pose:                                    # object pose: centre ± half-width, world
      position: {center: [0.05, 0.0, 0.0], half_width: [0.01, 0.02, 0.0]}
      rpy: {center: [1.5708, 0.0, 0.0], half_width: [0.0, 0.0, 0.2]}
    closing:                                 # optional: each joint starts open (the value
      joints: {joint_1.0: -0.2}              # given) and closes towards the base q0 (and on, up
      penetration: 0.001                     # to its limit) until its link touches the object
    contacts: {auto: {threshold: 0.002, stiffness: [300, 300, 1000], damping: 0.02}}

Every grasp runs the single-grasp path (model → analysis → synthesis → optional simulation →
optional recording). Parameters are drawn from ``numpy.random.default_rng([seed, grasp_id])``,
so a grasp does not depend on which worker runs it or in which order: the same spec and seed give
the same table (apart from timings).

Crash safety: grasps run in chunks (shrinking as the batch drains); each finished chunk is
written as its own part (``<out>.parts/part-<first id>.arrow``, an Arrow IPC file written to a
temporary name, fsynced and renamed atomically).
The final table is assembled from the parts (deduplicated by ``grasp_id``), written atomically,
and only then are the parts removed. Re-running with the same ``--out`` skips the grasps already
in the table or in a part, so a SIGKILL loses at most the chunks in flight and never corrupts or
duplicates a row. The table and its parts carry the spec's fingerprint
(:attr:`BatchSpec.fingerprint`, which leaves out the count): resuming with another spec is
refused, raising the count extends the batch. A grasp that fails becomes a row with
``status = failed`` and its one-line ``error``.

Modules: ``spec`` (the YAML format, checks), ``generate`` (parameters, the closing rule),
``evaluate`` (one grasp, one row; chunks and parts), ``store`` (parts, the table, the
fingerprint), ``execute`` (local pool or Dask, resumption), ``summary`` (summary, histograms).
"""

from __future__ import annotations

from geograsp.pipeline.batch.evaluate import STAGES, Part, evaluate, run_chunk, run_part
from geograsp.pipeline.batch.execute import BatchResult, run_batch
from geograsp.pipeline.batch.generate import generate
from geograsp.pipeline.batch.spec import MAX_COUNT, MAX_SPEC_BYTES, BatchSpec, load_spec
from geograsp.pipeline.batch.store import finished_ids, parts_dir
from geograsp.pipeline.batch.summary import (
    Penetration,
    Summary,
    failure_cause,
    histograms,
    summarize,
)

__all__ = [
    "MAX_COUNT",
    "MAX_SPEC_BYTES",
    "STAGES",
    "BatchResult",
    "BatchSpec",
    "Part",
    "Penetration",
    "Summary",
    "evaluate",
    "failure_cause",
    "finished_ids",
    "generate",
    "histograms",
    "load_spec",
    "parts_dir",
    "run_batch",
    "run_chunk",
    "run_part",
    "summarize",
]
