"""Running a batch: chunks shrinking as the batch drains, a local process pool or a Dask cluster,
progress, and crash-safe resumption."""

from __future__ import annotations

import math
import numbers
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.errors import InputError, expect, kind_of
from geograsp.pipeline._paths import remove_stale_temporaries, writable_dir
from geograsp.pipeline.batch.evaluate import Part, _warm, _write_robot_asset, run_part
from geograsp.pipeline.batch.generate import _check_generator
from geograsp.pipeline.batch.spec import BatchSpec
from geograsp.pipeline.batch.store import _assemble, _atomic_write_bytes, finished_ids, parts_dir
from geograsp.pipeline.batch.summary import Summary, histograms, summarize

Array = np.ndarray


@dataclass(frozen=True)
class BatchResult:
    """What :func:`run_batch` returns: the whole table's rows (this run's and those resumed
    from earlier runs, one dict a grasp, keyed by the columns of ``docs/batch.md``), its
    summary, and the files written: the Parquet ``table`` and the ``histograms`` PNG beside it
    (both None when there are no rows).

    It unpacks as ``rows, summary = run_batch(...)``, the pair it used to be."""

    rows: list[dict[str, Any]]
    summary: Summary
    table: Path | None
    histograms: Path | None

    def __iter__(self) -> Iterator[Any]:
        return iter((self.rows, self.summary))

    def __len__(self) -> int:
        return 2

    def __getitem__(self, k: int) -> Any:
        """``result[0]``, ``result[1]``: the rows and the summary, as the pair indexed."""
        return (self.rows, self.summary)[k]


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity, e.g. a container's limit)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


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
    simulate: bool | str = False,
    limit: int | None = None,
    chunk_size: int | None = None,
    quiet: bool = False,
    on_chunk: Callable[[int], None] | None = None,
) -> BatchResult:
    """Run (or resume) a batch: the table's rows, its summary and the files written
    (:class:`BatchResult`).

    Args:
        workers: local worker processes (1: in this process).
        scheduler: a Dask scheduler address; the same chunks then run on that cluster.
        limit: only the first ``limit`` grasps of the spec.
        simulate: False, ``"linear"`` (or True) or ``"nonlinear"``: each grasp's 2 s unit
            squeeze on that plant.
    """
    expect(spec, BatchSpec, "spec", "a BatchSpec (load_spec(path))")
    record_dir = None if record_dir is None else Path(record_dir)
    for name, v in (("workers", workers), ("limit", limit)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, numbers.Integral)):
            raise InputError(name, kind_of(v), "a whole number ≥ 1")
    if workers < 1:
        raise InputError("workers", workers, "a whole number ≥ 1")
    cores = available_cores()
    if scheduler is None and workers > 4 * cores:
        raise InputError(
            "workers",
            workers,
            f"at most {4 * cores} local processes on this machine's {cores} cores",
        )
    if limit is not None and limit < 1:
        raise InputError("limit", limit, "a whole number ≥ 1")
    if isinstance(simulate, str) and simulate not in ("linear", "nonlinear"):
        raise InputError("simulate", simulate, "'linear' or 'nonlinear' (or no value: linear)")
    out = Path(out)
    if out.suffix != ".parquet":
        raise InputError("out", str(out), "a path ending in .parquet")
    writable_dir(out.parent, "out", out)
    if out.is_dir():  # every grasp ran first, then IsADirectoryError at the final write
        raise InputError("out", str(out), "a table file path, not a directory")
    # temporaries a killed run left beside the table and among its parts
    remove_stale_temporaries(out.parent, out.name)
    remove_stale_temporaries(parts_dir(out))
    n = len(spec) if limit is None else min(limit, len(spec))
    _check_generator(spec)
    done = finished_ids(out, spec, simulate)
    todo = [i for i in range(n) if i not in done]
    rec = None
    if record_dir is not None:
        rec = str(writable_dir(record_dir, "record_dir", record_dir))
        if spec.shares_robot:
            _write_robot_asset(spec, record_dir)
    # never more local processes than grasps to run (48 workers for 8 grasps forked 48)
    workers = max(1, min(workers, len(todo))) if scheduler is None else workers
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
                    "out", str(out), f"room to write its parts ({e.strerror or e})"
                ) from None
            bar.update(part.n_rows)
            if on_chunk is not None:
                on_chunk(part.n_rows)
    finally:
        bar.close()
    elapsed = time.perf_counter() - t_start
    all_rows = _assemble(out, spec.run_fingerprint(simulate))
    rate = len(todo) / elapsed if elapsed > 0 and todo else 0.0
    summary = summarize(all_rows, rate, evaluated=len(todo), this_run=set(todo))
    spec_name = spec.path.name if spec.path is not None else None
    png = histograms(all_rows, out.with_suffix(".png"), spec_name) if all_rows else None
    return BatchResult(all_rows, summary, out if all_rows else None, png)


def _execute(
    spec: BatchSpec,
    chunks: list[list[int]],
    workers: int,
    scheduler: str | None,
    simulate: bool | str,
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
    ex = ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_die_with_parent, initargs=(os.getpid(),)
    )
    futs = [ex.submit(run_part, spec, c, simulate, rec) for c in chunks]
    given: set[Any] = set()
    completed = False
    try:
        for f in cf_completed(futs):
            given.add(f)
            yield f.result()
        completed = True
    except KeyboardInterrupt:
        # Ctrl-C: the chunks not started never start (the pool's exit waited for every queued
        # chunk, 30 s and more, and then dropped them all); those that finished meanwhile are
        # still handed over to be written, then the interrupt goes on
        for f in futs:
            f.cancel()
        for f in futs:
            if f not in given and f.done() and not f.cancelled() and f.exception() is None:
                yield f.result()
        raise
    finally:  # on any stop short of the end (an error, a consumer gone): no waiting
        ex.shutdown(wait=completed, cancel_futures=not completed)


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


CONNECT_TIMEOUT = 1.5
"""Seconds a Dask scheduler has to answer, unless ``distributed.comm.timeouts.connect`` is set
to something other than distributed's default (30 s); a refusal stays within 5 s with the
interpreter's start (2 s and 3 s here took 5.1 s: bench/probe_untrusted.py)."""
WORKERS_TIMEOUT = 2.0
"""Seconds a Dask scheduler has to show one worker before the batch is refused (start the
workers with the scheduler)."""


def _connect(address: str) -> Any:
    """A Dask client on the scheduler at ``address`` that has at least one worker. An address
    that is malformed, where nothing answers within :data:`CONNECT_TIMEOUT`, where something
    else answers (an HTTP server's reply is not Dask's protocol), or a scheduler without a
    worker within :data:`WORKERS_TIMEOUT` is the user's mistake: one line, nothing run."""
    import dask
    from dask.utils import parse_timedelta
    from distributed import Client

    def refuse(expected: str, e: BaseException | None = None) -> InputError:
        reason = "" if e is None else str(e).splitlines()[0] if str(e) else type(e).__name__
        return InputError("scheduler", address, expected + (f" ({reason})" if reason else ""))

    _check_port(address, refuse)
    configured = parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"))
    timeout = CONNECT_TIMEOUT if not configured or configured == 30 else float(configured)
    # in a daemon thread with a deadline: a server that is not Dask (an HTTP server) can keep
    # the handshake reading forever, past distributed's own connect timeout
    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(address, timeout=timeout)
        except BaseException as e:
            box["error"] = e

    th = threading.Thread(target=connect, daemon=True, name="geograsp-dask-connect")
    th.start()
    th.join(timeout + 0.5)
    if "client" not in box:
        e = box.get("error")
        if e is None:
            raise refuse(
                f"the address of a running Dask scheduler (no answer within {timeout:g} s)"
            )
        raise refuse("the address of a running Dask scheduler", e) from None
    client = box["client"]
    try:
        client.wait_for_workers(1, timeout=WORKERS_TIMEOUT)
    except Exception:
        client.close()
        raise refuse(
            f"a Dask scheduler with workers (none joined within {WORKERS_TIMEOUT:g} s)"
        ) from None
    return client


def _check_port(address: str, refuse: Any) -> None:
    """A TCP or TLS address's port is 1 to 65535 (99999 waited for the whole connect timeout)."""
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, loc = parse_address(address)
        port = parse_host_port(loc)[1] if scheme in ("tcp", "tls") else 1
    except (ValueError, TypeError) as e:
        raise refuse("the address of a running Dask scheduler", e) from None
    if not 0 < int(port or 1) <= 65535:
        raise refuse("an address tcp://HOST:PORT with a port from 1 to 65535")
