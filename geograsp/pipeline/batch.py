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
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.errors import GeograspError, InputError
from geograsp.pipeline._paths import writable_dir

Array = np.ndarray
MAX_SPEC_BYTES = 1 << 20
MAX_COUNT = 10_000_000


@dataclass(frozen=True)
class BatchSpec:
    """A validated batch spec: scene files, or a generator (base scene and sampling rules)."""

    path: Path | None
    scenes: tuple[Path, ...]
    base: Path | None
    base_data: dict[str, Any] = field(repr=False)
    count: int
    seed: int
    object: dict[str, Any]
    pose: dict[str, Any]
    closing: dict[str, Any] | None
    contacts: Any

    def __len__(self) -> int:
        return len(self.scenes) if self.scenes else self.count

    @property
    def shares_robot(self) -> bool:
        """Whether every grasp has the same robot: a generator's grasps share its base scene's,
        a list of scene files may name a different robot in each. Recordings of a batch that
        shares its robot keep it once in ``robot.rrd``; the others carry their own."""
        return not self.scenes

    @cached_property
    def fingerprint(self) -> str:
        """A hash of everything that decides the rows (16 hex digits): the scene files' bytes,
        or the base scene's data, the object, pose, closing and contact rules and the seed.
        Key order counts (the closing joints close in the order given), so reordering the
        spec's keys reads as another batch: refused, never mixed.
        ``count`` is left out, so a generator batch can be extended by raising its count and
        resumed into the same table; geograsp's version is left out too. A table and its parts
        carry it (schema metadata ``geograsp.spec``), and resuming refuses a table written
        for another fingerprint instead of mixing two batches' rows."""
        import hashlib
        import json

        h = hashlib.sha256()
        if self.scenes:
            for sc in self.scenes:
                try:
                    h.update(hashlib.sha256(sc.read_bytes()).digest())
                except OSError:  # a missing scene fails its own row; its name stands in
                    h.update(str(sc).encode())
        else:
            rules = {
                "base": self.base_data,
                "object": self.object,
                "pose": self.pose,
                "closing": self.closing,
                "contacts": self.contacts,
                "seed": self.seed,
            }
            # in the spec's own key order: the closing joints close in that order (sorting
            # them would give two different batches one fingerprint)
            h.update(json.dumps(rules, default=str).encode())
        return h.hexdigest()[:16]


def _range(v: Any, fld: str) -> tuple[float, float]:
    from geograsp.model.scene import _number

    if isinstance(v, (int, float)) and not isinstance(v, bool):
        x = _number(v, fld)
        return x, x
    if not isinstance(v, list) or len(v) != 2:
        raise InputError(fld, v, "a number or a range [low, high]")
    lo, hi = _number(v[0], f"{fld}[0]"), _number(v[1], f"{fld}[1]")
    if hi < lo:
        raise InputError(fld, v, "a range [low, high] with low ≤ high")
    return lo, hi


def _check_keys(d: Any, fld: str, allowed: tuple[str, ...]) -> dict[str, Any]:
    from geograsp.model.scene import check_keys

    return check_keys(d, fld, allowed, InputError, "spec")


def load_spec(path: str | Path) -> BatchSpec:
    """Read and validate a batch spec (see the module docstring).

    Raises:
        InputError: missing file, invalid YAML, unknown keys, bad ranges or counts.
    """
    from geograsp.model.scene import MAX_SCENE_BYTES, read_yaml_file

    p = Path(path)
    _, data = read_yaml_file(p, "spec", "batch spec file", MAX_SPEC_BYTES, InputError)
    d = _check_keys(
        data,
        "",
        ("scenes", "base", "count", "seed", "object", "pose", "closing", "contacts", "description"),
    )
    base_dir = p.resolve().parent
    if "scenes" in d:
        if "base" in d:
            raise InputError(
                "scenes", "both scenes and base", "either a list of scenes or a generator"
            )
        sc = d["scenes"]
        if not isinstance(sc, list) or not sc or not all(isinstance(x, str) for x in sc):
            raise InputError("scenes", repr(sc)[:60], "a non-empty list of scene file paths")
        return BatchSpec(
            p.resolve(),
            tuple((base_dir / x).resolve() for x in sc),
            None,
            {},
            len(sc),
            int(d.get("seed", 0)),
            {},
            {},
            None,
            None,
        )
    if "base" not in d or not isinstance(d["base"], str):
        raise InputError("base", d.get("base"), "a base scene file (or scenes: [...])")
    base = (base_dir / d["base"]).resolve()
    # the base scene gets the scene file's checks (size, encoding, YAML) under this field
    _, base_data = read_yaml_file(base, "base", "scene file", MAX_SCENE_BYTES, InputError)
    if not isinstance(base_data, dict):
        raise InputError("base", f"{base.name}: {type(base_data).__name__}", "a scene mapping")
    count = d.get("count")
    if isinstance(count, bool) or not isinstance(count, int) or not 0 < count <= MAX_COUNT:
        raise InputError("count", count, f"a whole number from 1 to {MAX_COUNT}")
    seed = d.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("seed", seed, "a non-negative whole number")
    obj = _check_keys(
        d.get("object", {}),
        "object",
        ("shape", "radius", "length", "size_x", "size_y", "size_z", "mass", "density"),
    )
    shape = obj.get("shape", (base_data.get("object", {}).get("shape") or {}).get("type"))
    if shape not in ("box", "cylinder", "sphere"):
        raise InputError("object.shape", shape, "box, cylinder or sphere")
    for k, v in obj.items():
        if k != "shape":
            lo, _ = _range(v, f"object.{k}")
            if lo <= 0:
                raise InputError(f"object.{k}", v, "positive values")
    pose = _check_keys(d.get("pose", {}), "pose", ("position", "rpy"))
    for k, v in pose.items():
        _check_keys(v, f"pose.{k}", ("center", "half_width"))
        for kk in ("center", "half_width"):
            if kk in v:
                from geograsp.model.scene import _vector

                _vector(v[kk], f"pose.{k}.{kk}", 3)
    closing = d.get("closing")
    if closing is not None:
        closing = _check_keys(closing, "closing", ("joints", "penetration"))
        js = closing.get("joints")
        if not isinstance(js, dict) or not js:
            raise InputError("closing.joints", js, "a mapping joint name → open value [rad, m]")
        from geograsp.model.scene import _number

        for k, v in js.items():
            _number(v, f"closing.joints.{k}")
        if "penetration" in closing:
            _number(closing["penetration"], "closing.penetration", nonneg=True)
    return BatchSpec(
        p.resolve(),
        (),
        base,
        base_data,
        count,
        seed,
        {**obj, "shape": shape},
        pose,
        closing,
        d.get("contacts"),
    )


# ----------------------------------------------------------------------------------------------
# one grasp


def _draw(rng: np.random.Generator, lohi: tuple[float, float]) -> float:
    lo, hi = lohi
    return float(lo if hi == lo else rng.uniform(lo, hi))


def generate(spec: BatchSpec, grasp_id: int) -> tuple[dict[str, Any], dict[str, float | str]]:
    """Scene data (a mapping for :func:`geograsp.model.parse_scene`) and the generated
    parameters of grasp ``grasp_id``."""
    import pickle

    rng = np.random.default_rng([spec.seed, grasp_id])
    # a deep copy of the plain YAML data: a pickle round trip takes a third of copy.deepcopy
    data = pickle.loads(pickle.dumps(spec.base_data, pickle.HIGHEST_PROTOCOL))
    obj = data.setdefault("object", {})
    params: dict[str, float | str] = {"shape": spec.object["shape"]}
    shape = spec.object["shape"]
    defaults = obj.get("shape") or {}
    if shape == "box":
        base_size = defaults.get("size", [0.1, 0.1, 0.1])
        size = [
            _draw(rng, _range(spec.object.get(f"size_{a}", base_size[i]), f"object.size_{a}"))
            for i, a in enumerate("xyz")
        ]
        obj["shape"] = {"type": "box", "size": size}
        params.update(size_x=size[0], size_y=size[1], size_z=size[2])
    else:
        radius = _draw(
            rng, _range(spec.object.get("radius", defaults.get("radius", 0.05)), "object.radius")
        )
        params["radius"] = radius
        if shape == "cylinder":
            length = _draw(
                rng, _range(spec.object.get("length", defaults.get("length", 0.2)), "object.length")
            )
            obj["shape"] = {"type": "cylinder", "radius": radius, "length": length}
            params["length"] = length
        else:
            obj["shape"] = {"type": "sphere", "radius": radius}
    for key in ("mass", "density"):
        if key in spec.object:
            obj.pop("mass", None)
            obj.pop("density", None)
            obj[key] = _draw(rng, _range(spec.object[key], f"object.{key}"))
            params[key] = obj[key]
    pose = obj.setdefault("pose", {})
    for key in ("position", "rpy"):
        rule = spec.pose.get(key)
        center = np.array(
            rule.get("center", pose.get(key, [0.0, 0.0, 0.0]))
            if rule
            else pose.get(key, [0.0, 0.0, 0.0]),
            dtype=float,
        )
        half = np.array(rule.get("half_width", [0.0, 0.0, 0.0]) if rule else [0.0] * 3, dtype=float)
        value = center + half * rng.uniform(-1.0, 1.0, 3)
        pose[key] = value.tolist()
        for a, v in zip("xyz", value, strict=True):
            params[f"{'pos' if key == 'position' else 'rpy'}_{a}"] = float(v)
    if "quaternion" in pose and "rpy" in pose:
        pose.pop("quaternion")
    if spec.contacts is not None:
        data["contacts"] = spec.contacts
    return data, params


def _close_joints(data: dict[str, Any], spec: BatchSpec, path: Path | None) -> dict[str, float]:
    """Close the ``closing.joints`` in order until their link touches the object: each starts at
    its open value and moves towards the base q0 value (and on, to the joint limit); Brent's
    method on ``distance + penetration = 0`` for the geometry carried by the joint. Returns the
    angles."""
    import pinocchio as pin
    from scipy.optimize import brentq

    from geograsp.model.geometry import DistanceQuery, _set_q0, object_geometry
    from geograsp.model.robot import load_robot
    from geograsp.model.scene import parse_scene

    assert spec.closing is not None
    scene = parse_scene(data, path)
    robot = load_robot(scene.robot.urdf, scene.robot.name, collision=True)
    m = robot._model
    d = m.createData()
    q = _set_q0(robot, scene)
    dist = DistanceQuery(
        object_geometry(scene), pin.SE3(scene.object.rotation, scene.object.position)
    )
    pen = float(spec.closing.get("penetration", 0.001))
    fk, oMi = pin.forwardKinematics, d.oMi
    angles: dict[str, float] = {}
    carried: dict[int, list[tuple[Any, Any, int]]] = {}  # joint → (geometry, placement, joint)
    for go in robot.geometries:
        carried.setdefault(go.joint, []).append((go.geometry, go.placement, go.joint))
    _check_closing_joints(spec.closing["joints"], robot.joint_names)
    for jname, open_value in spec.closing["joints"].items():
        jid = m.getJointId(jname)
        j = m.joints[jid]
        geoms = carried.get(jid, [])  # the geometries carried by this joint's body
        if not geoms or j.nq != 1:
            continue
        lo, hi = float(m.lowerPositionLimit[j.idx_q]), float(m.upperPositionLimit[j.idx_q])
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
            lo, hi = -math.pi, math.pi
        target = float(q[j.idx_q])  # the base scene's value
        start = float(open_value)
        far = hi if target >= start else lo
        iq = j.idx_q

        def f(a: float, iq: int = iq, geoms: list[tuple[Any, Any, int]] = geoms) -> float:
            q[iq] = a
            fk(m, d, q)
            if len(geoms) == 1:  # the common case, without a generator (~100 calls a grasp)
                g, M, jj = geoms[0]
                return dist(g, oMi[jj] * M) + pen
            return min(dist(g, oMi[jj] * M) for g, M, jj in geoms) + pen

        f0, f1 = f(start), f(far)
        if f0 <= 0:  # already touching
            root = start
        elif f1 > 0:  # never touches: leave it fully closed
            root = far
        else:
            # Brent's method on the bracket; 1e-5 rad moves a phalanx by well under the
            # penetration tolerance (≤ 1 µm at 0.1 m)
            root = float(brentq(f, start, far, xtol=1e-5, maxiter=60))
        angles[jname] = root
        q[iq] = root
    data.setdefault("robot", {}).setdefault("q0", {}).update(angles)
    return angles


STAGES = ("model", "analysis", "synthesis", "simulation", "record")


def evaluate(
    spec: BatchSpec, grasp_id: int, simulate: bool = False, record_dir: str | None = None
) -> dict[str, Any]:
    """One row of the results table (never raises for a grasp's own failure)."""
    from geograsp.analysis.analyze import analyze
    from geograsp.analysis.synthesis import synthesize
    from geograsp.model import build_model, load_scene, parse_scene

    row: dict[str, Any] = {
        "grasp_id": int(grasp_id),
        "seed": int(spec.seed),
        "status": "ok",
        "error": None,
    }
    times = dict.fromkeys(STAGES, 0.0)
    stage = "model"
    try:
        t0 = time.perf_counter()
        if spec.scenes:
            scene = load_scene(spec.scenes[grasp_id])
            row["scene"] = str(spec.scenes[grasp_id])
        else:
            data, params = generate(spec, grasp_id)
            row.update(params)
            if spec.closing is not None:
                for k, v in _close_joints(data, spec, spec.base).items():
                    row[f"q_{k}"] = v
            scene = parse_scene(data, spec.base)
        gm = build_model(scene)
        lin = gm.linearize()
        times["model"] = time.perf_counter() - t0
        row["n_contacts"] = len(gm.contacts)
        stage = "analysis"
        t0 = time.perf_counter()
        sizes = [c.rows for c in gm.contacts]
        a = analyze(lin, sizes, repair=True)
        times["analysis"] = time.perf_counter() - t0
        cl = a.classification
        row.update(
            dim_ker_J=cl.dim_ker_J,
            dim_ker_JT=cl.dim_ker_JT,
            dim_ker_G=cl.dim_ker_G,
            dim_ker_GT=cl.dim_ker_GT,
            dim_internal_forces=a.internal.dim,
            dim_coordinated=a.rigid.dim_coordinated,
            defective=cl.defective,
            hyperstatic=cl.hyperstatic,
            H1=a.H1.holds,
            H2=a.H2.holds,
            H2_residual=a.H2.value,
            decoupling_solvable=a.solvable,
            decoupling_by_H2=a.by_H2,
            decoupling_by_Vstar=a.by_Vstar,
            stiffness_repair_change=(
                a.repair.relative_change
                if a.repair is not None and a.repair.K is not None
                else None
            ),
            stiffness_repair_status=a.repair.status if a.repair is not None else None,
        )
        stage = "synthesis"
        t0 = time.perf_counter()
        ctrl = synthesize(lin, a, allow_repair=True, sizes=sizes)
        times["synthesis"] = time.perf_counter() - t0
        row.update(
            route=ctrl.route,
            spectral_abscissa=ctrl.spectral_abscissa(),
            invariance_residual=ctrl.invariance_residual,
        )
        run = None
        if simulate:
            stage = "simulation"
            from geograsp.pipeline.run import Run
            from geograsp.pipeline.simulate import simulate_linear

            t0 = time.perf_counter()
            sim = simulate_linear(ctrl, gm, 1.0, 2.0, 1e-3)
            times["simulation"] = time.perf_counter() - t0
            m = sim.metrics
            row.update(
                e_ti_final_norm=m.e_ti_final_norm,
                tracking_error=m.tracking_error,
                settling_time=None if math.isnan(m.settling_time) else m.settling_time,
                e_uc_max=m.e_uc_max,
                e_uc_final=m.e_uc_final,
                tau_peak=m.tau_peak,
            )
            run = Run(gm, a, ctrl, sim)
        if record_dir is not None:
            stage = "record"
            from geograsp.pipeline.record import write_recording

            t0 = time.perf_counter()
            write_recording(
                Path(record_dir) / f"grasp_{grasp_id:06d}.rrd",
                gm,
                a,
                {"grasp": run} if run is not None else None,
                robot=not spec.shares_robot,
                recording_id=f"grasp-{grasp_id:06d}",
                analysis_name="grasp",
                title=f"grasp {grasp_id} of {spec.path.name if spec.path else 'batch'}",
            )
            times["record"] = time.perf_counter() - t0
    except GeograspError as e:
        row["status"] = "failed"
        row["error"] = f"{stage}: {e}"
    except Exception as e:  # a bug: record it, keep going
        row["status"] = "failed"
        tb = traceback.extract_tb(e.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        row["error"] = f"{stage}: internal error {type(e).__name__}: {str(e)[:160]}{where}"
    for k, v in times.items():
        row[f"t_{k}"] = v
    return row


def run_chunk(
    spec: BatchSpec, ids: list[int], simulate: bool, record_dir: str | None
) -> list[dict[str, Any]]:
    """Evaluate a chunk of grasps: their rows, in order (:func:`run_part` encodes them for the
    trip to the parent).

    BLAS runs single-threaded here: on these small matrices OpenBLAS threads cost three times
    the work on one core, and workers already use every core."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        return [evaluate(spec, i, simulate, record_dir) for i in ids]


@dataclass(frozen=True)
class Part:
    """A finished chunk as it travels from a worker to the parent: the Arrow IPC bytes of its
    rows, encoded by the worker, so the parent (which shares the cores with the workers) only
    writes bytes to disk."""

    first_id: int
    """The chunk's first grasp id (its part's file name)."""
    n_rows: int
    data: bytes
    """An Arrow IPC file of the chunk's rows."""


def run_part(spec: BatchSpec, ids: list[int], simulate: bool, record_dir: str | None) -> Part:
    """:func:`run_chunk`, encoded as a :class:`Part` (the task every execution path runs)."""
    rows = run_chunk(spec, ids, simulate, record_dir)
    table = _table(rows, spec.fingerprint)
    return Part(first_id=int(rows[0]["grasp_id"]), n_rows=len(rows), data=_ipc_bytes(table))


# ----------------------------------------------------------------------------------------------
# the table


TEXT_COLUMNS = frozenset({"status", "error", "scene", "shape", "route", "stiffness_repair_status"})
"""Columns that are text whatever their values (``error`` is null in a batch without failures,
and must not become a float column there)."""


def _column_type(k: str, vals: list[Any]) -> Any:
    """The Arrow type of column ``k`` from its non-null values."""
    import pyarrow as pa

    if k in TEXT_COLUMNS:
        return pa.string()
    if not vals:
        return pa.float64()
    kinds = {type(v) for v in vals}
    if kinds <= {bool, np.bool_}:
        return pa.bool_()
    if kinds <= {int, float, np.int64, np.float64}:
        return pa.int64() if kinds <= {int, np.int64} else pa.float64()
    return pa.string()


SPEC_KEY = b"geograsp.spec"
"""The schema-metadata key of a table's or part's spec fingerprint."""


def _table(rows: list[dict[str, Any]], fingerprint: str | None = None) -> Any:
    """The rows as an Arrow table, built column by column; a key missing from a row is null
    there, and a column's type follows its values (:func:`_column_type`; a column of mixed
    kinds becomes text instead of failing the part). ``fingerprint``: the spec's, kept in the
    schema metadata."""
    import pyarrow as pa

    keys = list(dict.fromkeys(k for r in rows for k in r))
    arrays, fields = [], []
    for k in keys:
        col = [r.get(k) for r in rows]
        t = _column_type(k, [v for v in col if v is not None])
        if t == pa.string():  # text columns, and mixed ones, which hold their values' text
            col = [v if v is None or isinstance(v, str) else str(v) for v in col]
        arrays.append(pa.array(col, type=t))
        fields.append(pa.field(k, t))
    meta = {SPEC_KEY: fingerprint.encode()} if fingerprint else None
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=meta))


def _ipc_bytes(table: Any) -> bytes:
    """``table`` as the bytes of an Arrow IPC file (the format of a part)."""
    import pyarrow as pa

    sink = pa.BufferOutputStream()
    with pa.ipc.new_file(sink, table.schema) as writer:
        writer.write_table(table)
    return bytes(sink.getvalue().to_pybytes())


def _atomic_write(table: Any, path: Path) -> None:
    """Write ``table`` to ``path`` crash-safely: Parquet for the results table, an Arrow IPC
    file for a part (``.arrow``: a third of Parquet's encoding CPU)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if path.suffix == ".arrow":
        data = _ipc_bytes(table)
    else:
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        data = sink.getvalue().to_pybytes()
    _atomic_write_bytes(data, path)


def _atomic_write_bytes(data: bytes, path: Path) -> None:
    """Write ``data`` to ``path`` crash-safely: a temporary name, fsync, rename (a reader,
    or a resumed batch after a SIGKILL, sees the whole file or none of it)."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _read_table(path: Path) -> Any:
    """A committed table or part as an Arrow table (``.arrow``: IPC file; else Parquet)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        if path.suffix == ".arrow":
            with pa.memory_map(str(path)) as src:
                return pa.ipc.open_file(src).read_all()
        return pq.read_table(path)
    except Exception as e:  # a foreign or damaged file: say which
        what = "an Arrow part" if path.suffix == ".arrow" else "a Parquet table"
        raise InputError(
            "--out", str(path), f"{what} written by geograsp ({type(e).__name__})"
        ) from None


def _parts(out: Path) -> list[Path]:
    """The committed parts of a batch, in grasp order (``.parquet`` parts, written by earlier
    versions, are still read on resume)."""
    pd = parts_dir(out)
    if not pd.is_dir():
        return []
    return sorted([*pd.glob("part-*.arrow"), *pd.glob("part-*.parquet")], key=lambda p: p.stem)


def _committed(out: Path) -> list[Path]:
    """The results table (when there is one) and the committed parts, table first."""
    return ([out] if out.is_file() else []) + _parts(out)


def parts_dir(out: Path) -> Path:
    """Where a batch keeps its committed chunks until the final table is written."""
    return out.with_name(out.name + ".parts")


def finished_ids(out: Path, spec: BatchSpec | None = None) -> set[int]:
    """Grasp ids already in the table or in a committed part.

    With ``spec``, each file is also checked to have been written for it (one read a file).

    Raises:
        InputError: naming ``--out``, when a file's recorded spec fingerprint (schema metadata
            ``geograsp.spec``; files of versions that did not record one pass) is not the
            spec's: resuming would mix two batches' rows.
    """
    done: set[int] = set()
    for path in _committed(out):
        table = _read_table(path)
        if spec is not None:
            found = (table.schema.metadata or {}).get(SPEC_KEY)
            if found is not None and found.decode() != spec.fingerprint:
                raise InputError(
                    "--out",
                    str(out),
                    f"a table of this spec to resume (it holds grasps of another spec, "
                    f"{found.decode()}, not {spec.fingerprint}: seed, object, pose, closing, "
                    "contacts or scenes differ); choose a new --out, or delete it and its .parts",
                )
        done |= {int(i) for i in table.column("grasp_id").to_pylist()}
    return done


def _assemble(out: Path, fingerprint: str | None = None) -> list[dict[str, Any]]:
    """The table and the parts merged into the results table (a grasp's row from the table
    first, else from its first part), written, and the parts removed."""
    rows: dict[int, dict[str, Any]] = {}
    for path in _committed(out):
        for r in _read_table(path).to_pylist():
            rows.setdefault(int(r["grasp_id"]), r)
    ordered = [rows[k] for k in sorted(rows)]
    if ordered:
        _atomic_write(_table(ordered, fingerprint), out)
    pd = parts_dir(out)
    if pd.is_dir():
        shutil.rmtree(pd)
    return ordered


# ----------------------------------------------------------------------------------------------
# execution


@dataclass(frozen=True)
class Summary:
    """Counts over the results table."""

    total: int
    ok: int
    failed: int
    defective: int
    h2_failures: int
    repairs: int
    failures_by_cause: dict[str, int]
    rate: float
    """Grasps per second of this run's evaluations [1/s] (0 when there were none)."""
    stage_means: dict[str, float]
    evaluated: int | None = None
    """Grasps this run evaluated (the rest of ``total`` came from earlier runs); None when
    unknown (a summary of a table)."""

    def format(self) -> str:
        """A readable summary."""
        stages = ", ".join(f"{k} {v * 1e3:.2f}" for k, v in self.stage_means.items())
        if self.evaluated == 0:
            speed = f"nothing left to evaluate: all {self.total} were in the table"
        elif self.evaluated is not None and self.evaluated < self.total:
            speed = (
                f"rate {self.rate:.1f} grasps/s over the {self.evaluated} evaluated now "
                f"({self.total - self.evaluated} resumed from earlier runs)"
            )
        else:
            speed = f"rate {self.rate:.1f} grasps/s"
        lines = [
            f"{self.total} grasps: {self.ok} ok, {self.failed} failed; "
            f"{self.defective} defective, {self.h2_failures} with H2 failing, "
            f"{self.repairs} with a proposed stiffness repair",
            f"{speed}; mean per stage [ms]: {stages}",
        ]
        for cause, n in sorted(self.failures_by_cause.items(), key=lambda kv: -kv[1]):
            lines.append(f"  failed ({n}): {cause}")
        return "\n".join(lines)


def failure_cause(error: str) -> str:
    """The cause of a failure: its text up to the offending values (``: got …``), with
    numbers and bracketed vectors replaced by ``#``, so that equal causes group together."""
    import re

    head = error.split(": got ")[0]
    head = re.sub(r"\[[^\]]*\]", "[#]", head)
    head = re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", head)
    return head[:120]


def summarize(rows: list[dict[str, Any]], rate: float, evaluated: int | None = None) -> Summary:
    """Counts of defective grasps, H2 failures, repairs and failures by cause."""
    ok = [r for r in rows if r.get("status") == "ok"]
    causes: dict[str, int] = {}
    for r in rows:
        if r.get("status") == "failed":
            c = failure_cause(str(r.get("error")))
            causes[c] = causes.get(c, 0) + 1
    means = {
        s: float(np.mean([r.get(f"t_{s}") or 0.0 for r in rows])) if rows else 0.0 for s in STAGES
    }
    return Summary(
        total=len(rows),
        ok=len(ok),
        failed=len(rows) - len(ok),
        defective=sum(1 for r in ok if r.get("defective")),
        h2_failures=sum(1 for r in ok if r.get("H2") is False),
        repairs=sum(1 for r in ok if r.get("stiffness_repair_change") is not None),
        failures_by_cause=causes,
        rate=rate,
        stage_means=means,
        evaluated=evaluated,
    )


def histograms(rows: list[dict[str, Any]], path: Path) -> Path:
    """PNG of histograms of the structure and the controller figures.

    Drawn with matplotlib's object API (no pyplot import) and one ``stairs`` artist per panel
    instead of a patch per bin: a third of the time, which matters at the end of a short batch.
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    keys = [
        ("dim_ker_JT", "dim ker Jᵀ (defectiveness)"),
        ("dim_internal_forces", "dim R_ti"),
        ("dim_coordinated", "dim Γ_uc"),
        ("n_contacts", "contacts"),
        ("H2_residual", "H2 residual"),
        ("stiffness_repair_change", "repair: relative ΔK"),
        ("spectral_abscissa", "closed-loop spectral abscissa [1/s]"),
        ("e_uc_max", "max ‖e_uc‖ (simulated)"),
    ]
    whole_keys = {"dim_ker_JT", "dim_internal_forces", "dim_coordinated", "n_contacts"}
    fig = Figure(figsize=(16, 7), dpi=90)
    axes = fig.subplots(2, 4)
    for ax, (k, title) in zip(axes.ravel(), keys, strict=True):
        vals = [r[k] for r in rows if r.get(k) is not None and r.get("status") == "ok"]
        if vals:
            x = np.asarray(vals, dtype=float)
            whole = k in whole_keys and np.ptp(x) <= 60
            # whole-number columns (dimensions, counts): one bar per value
            bins: Any = np.arange(x.min() - 0.5, x.max() + 1.5) if whole else 30
            counts, edges = np.histogram(x, bins=bins)
            ax.stairs(counts, edges, fill=True, color="#4477aa")
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts of grasps
            if whole:
                ax.set_xlim(x.min() - 1.5, x.max() + 1.5)
                ax.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
        else:
            why = "no values"
            if any(r.get("status") == "ok" for r in rows):
                why = {
                    "e_uc_max": "not simulated (--simulate)",
                    "stiffness_repair_change": "no repair: H2 held in every grasp",
                }.get(k, why)
            ax.text(0.5, 0.5, why, ha="center", va="center", transform=ax.transAxes)
            ax.set_xticks([])
            ax.set_yticks([])
        ax.set_title(title)
        ax.grid(alpha=0.3)
    n_ok = sum(1 for r in rows if r.get("status") == "ok")
    fig.suptitle(f"{len(rows)} grasps ({n_ok} ok)")
    fig.subplots_adjust(left=0.04, right=0.99, bottom=0.06, top=0.9, wspace=0.25, hspace=0.35)
    fig.savefig(path)
    return path


def _chunks(ids: list[int], size: int) -> Iterator[list[int]]:
    for i in range(0, len(ids), size):
        yield ids[i : i + size]


def _guided_chunks(ids: list[int], workers: int, cap: int = 64, least: int = 4) -> list[list[int]]:
    """Chunks that shrink as the batch drains (guided scheduling): each is a quarter of the
    remaining work per worker (between ``least`` and ``cap`` grasps), so the workers finish
    together instead of one idling through the last big chunk, with few parts overall."""
    out: list[list[int]] = []
    i = 0
    while i < len(ids):
        size = max(least, min(cap, math.ceil((len(ids) - i) / (4 * workers))))
        out.append(ids[i : i + size])
        i += size
    return out


def _progress(total: int, quiet: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="grasp",
        disable=quiet or not sys.stderr.isatty(),
        smoothing=0.1,
        dynamic_ncols=True,
    )


def run_batch(
    spec: BatchSpec,
    out: Path,
    workers: int = 1,
    scheduler: str | None = None,
    record_dir: Path | None = None,
    simulate: bool = False,
    limit: int | None = None,
    chunk_size: int | None = None,
    quiet: bool = False,
    on_chunk: Callable[[int], None] | None = None,
) -> tuple[list[dict[str, Any]], Summary]:
    """Run (or resume) a batch; returns the full table's rows and its summary.

    Args:
        workers: local worker processes (1: in this process).
        scheduler: a Dask scheduler address; the same chunks then run on that cluster.
        limit: only the first ``limit`` grasps of the spec.
    """
    if workers < 1:
        raise InputError("--workers", workers, "a whole number ≥ 1")
    if limit is not None and limit < 1:
        raise InputError("--limit", limit, "a whole number ≥ 1")
    out = Path(out)
    if out.suffix != ".parquet":
        raise InputError("--out", str(out), "a path ending in .parquet")
    writable_dir(out.parent, "--out", out)
    n = len(spec) if limit is None else min(limit, len(spec))
    _check_generator(spec)
    done = finished_ids(out, spec)
    todo = [i for i in range(n) if i not in done]
    rec = None
    if record_dir is not None:
        rec = str(writable_dir(record_dir, "--record", record_dir))
        if spec.shares_robot:
            _write_robot_asset(spec, record_dir)
    chunks = (
        list(_chunks(todo, chunk_size)) if chunk_size else _guided_chunks(todo, max(workers, 1))
    )
    pd = parts_dir(out)
    pd.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    bar = _progress(len(todo), quiet)
    try:
        for part in _execute(spec, chunks, workers, scheduler, simulate, rec):
            try:
                _atomic_write_bytes(part.data, pd / f"part-{part.first_id:09d}.arrow")
            except OSError as e:  # disk full, the folder removed under us: say so, keep parts
                raise InputError(
                    "--out", str(out), f"room to write its parts ({e.strerror or e})"
                ) from None
            bar.update(part.n_rows)
            if on_chunk is not None:
                on_chunk(part.n_rows)
    finally:
        bar.close()
    elapsed = time.perf_counter() - t_start
    all_rows = _assemble(out, spec.fingerprint)
    rate = len(todo) / elapsed if elapsed > 0 and todo else 0.0
    summary = summarize(all_rows, rate, evaluated=len(todo))
    if all_rows:
        histograms(all_rows, out.with_suffix(".png"))
    return all_rows, summary


def _execute(
    spec: BatchSpec,
    chunks: list[list[int]],
    workers: int,
    scheduler: str | None,
    simulate: bool,
    rec: str | None,
) -> Iterable[Part]:
    """The chunks' parts as they complete: in process, on local processes, or on Dask."""
    if not chunks:
        return
    if scheduler is not None:
        from distributed import as_completed

        with _connect(scheduler) as client:
            futures = [client.submit(run_part, spec, c, simulate, rec, pure=False) for c in chunks]
            for f in as_completed(futures):
                yield f.result()
        return
    if workers == 1:
        for c in chunks:
            yield run_part(spec, c, simulate, rec)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures import as_completed as cf_completed

    # imports (and, by _check_generator, the parsed robot) before forking: every worker
    # inherits them
    _warm()
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_die_with_parent, initargs=(os.getpid(),)
    ) as ex:
        futs = [ex.submit(run_part, spec, c, simulate, rec) for c in chunks]
        for f in cf_completed(futs):
            yield f.result()


def _die_with_parent(parent: int) -> None:
    """Pool-worker initializer: the worker ends when the batch's process does.

    A SIGKILLed batch gives its workers no chance to stop them, and they waited for work
    forever, each holding a copy of the parent's memory. On Linux the kernel now sends them
    SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``); elsewhere a daemon thread
    checks the parent every half second. Either way the grasps in flight are lost, which the
    resume recomputes."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # 1 = PR_SET_PDEATHSIG
    else:
        import threading

        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(0.5)
            os._exit(1)

        threading.Thread(target=watch, daemon=True).start()
    if os.getppid() != parent:  # it died before the signal was armed
        os._exit(1)


def _connect(address: str) -> Any:
    """A Dask client on the scheduler at ``address``; an address that is malformed or where no
    scheduler answers (within distributed's connect timeout) is the user's mistake."""
    from distributed import Client

    try:
        return Client(address)
    except (OSError, ValueError, TypeError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise InputError(
            "--scheduler", address, f"the address of a running Dask scheduler ({reason})"
        ) from None


def _check_generator(spec: BatchSpec) -> None:
    """What every generated grasp shares is checked once, before the batch: the scene structure
    (the first grasp's scene must parse: only sizes, masses and poses vary, and those were
    checked when the spec was read), the robot, and the closing rule's joints. A mistake there
    is one error up front instead of a failed row for every grasp.

    Raises:
        InputError: the scene's own error (naming its field), the robot's, or one naming
            ``closing.joints`` with the robot's joints.
    """
    from geograsp.model import parse_scene
    from geograsp.model.robot import load_robot

    if spec.scenes:
        return
    data, _ = generate(spec, 0)
    scene = parse_scene(data, spec.base)
    robot = load_robot(scene.robot.urdf, scene.robot.name, collision=True)
    _check_closing_joints((spec.closing or {}).get("joints", {}), robot.joint_names)


def _check_closing_joints(joints: Iterable[str], names: list[str]) -> None:
    """Every closing joint is one of the robot's ``names``.

    Raises:
        InputError: naming ``closing.joints``, the joint and the robot's joints.
    """
    for joint in joints:
        if joint not in names:
            raise InputError("closing.joints", joint, f"a joint of the robot: {', '.join(names)}")


def _warm() -> None:
    """Before forking the workers: import what every grasp needs, so that each worker inherits
    it instead of paying for it (imports are ~0.3 s a process, a tenth of a 400-grasp batch).
    A generator's robot is in the robot cache already: :func:`_check_generator` loaded it."""
    import importlib

    for module in ("clarabel", "scipy.optimize", "geograsp.analysis.synthesis", "pyarrow"):
        importlib.import_module(module)


def _write_robot_asset(spec: BatchSpec, record_dir: Path) -> None:
    """The robot once, for ``rerun --asset robot.rrd grasp_*.rrd`` (a batch whose grasps share
    it: :attr:`BatchSpec.shares_robot`)."""
    from geograsp.model import build_model, parse_scene

    try:
        gm = build_model(parse_scene(spec.base_data, spec.base))
    except GeograspError:
        return
    import rerun as rr

    from geograsp.pipeline.record import _log_robot, _sigterm_exits

    rec = rr.RecordingStream("geograsp", recording_id="robot-asset")
    with _sigterm_exits():
        try:
            rec.save(str(record_dir / "robot.rrd"))
            _log_robot(
                rec, gm, "grasp", "/world/grasp", np.zeros(1), gm.q0[None, :], joints=False
            )  # each grasp file animates its own joints
        finally:
            rec.disconnect()


__all__ = [
    "BatchSpec",
    "Part",
    "Summary",
    "evaluate",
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
