"""Results on disk: Arrow part files written atomically, the Parquet table assembled from them, and
the spec fingerprint that makes a batch resumable and refuses another spec's parts."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.errors import InputError
from geograsp.pipeline._paths import temporary_path
from geograsp.pipeline.batch.spec import BatchSpec

Array = np.ndarray


TEXT_COLUMNS = frozenset(
    {"status", "error", "scene", "shape", "route", "stiffness_repair_status", "plant", "outcome"}
)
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
    tmp = temporary_path(path)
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
            "out", str(path), f"{what} written by geograsp ({type(e).__name__})"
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


def finished_ids(
    out: Path, spec: BatchSpec | None = None, simulate: bool | str = False
) -> set[int]:
    """Grasp ids already in the table or in a committed part.

    With ``spec``, each file is also checked to have been written for it and for the same
    ``simulate`` (one read a file).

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
            want = spec.run_fingerprint(simulate)
            if found is not None and found.decode() != want:
                raise InputError(
                    "out",
                    str(out),
                    f"a table of this spec and --simulate to resume (it holds grasps of "
                    f"another spec or --simulate, {found.decode()}, not {want}: seed, object, "
                    "pose, closing, contacts, scenes or --simulate differ); choose a new --out, "
                    "or delete it and its .parts",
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
