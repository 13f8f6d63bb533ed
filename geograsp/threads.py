"""BLAS thread policy: geograsp's problems are small and dense, so they run on one thread.

OpenBLAS starts one thread per core. On matrices of tens to a few hundred rows its threads cost
more than they save: on a busy 2-core machine an Allegro analysis took 110–330 ms with the
default two threads against 16–37 ms with one. So every public entry point of the library
(model building, analysis, synthesis, simulation, the subspace core's algorithms) runs with
BLAS limited to one thread for the duration of the call and restores the caller's setting on
return; calls nested inside one another pay for the switch once.

A user's explicit choice is respected, never overridden:

* ``GEOGRASP_BLAS_THREADS=N`` runs the entry points on ``N`` threads (``0``: the policy is off
  and BLAS keeps whatever count it has);
* ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS`` or ``BLIS_NUM_THREADS``
  in the environment turn the policy off: BLAS runs as that setting says;
* :func:`blas_threads` (``with geograsp.blas_threads(4): ...``) runs the calls inside it on that
  many threads;
* a threadpoolctl context that left BLAS at a count other than its start-up default is taken as
  the user's and kept.
"""

from __future__ import annotations

import functools
import os
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

ENV_VARS = (
    "GEOGRASP_BLAS_THREADS",
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
)
"""Environment variables whose presence means the user chose the BLAS threads."""

_F = TypeVar("_F", bound=Callable[..., Any])

_state = threading.local()
_lock = threading.Lock()
_controllers: dict[int, Any] = {}
_defaults: dict[str, int] = {}


def _depth() -> int:
    return int(getattr(_state, "depth", 0))


def _user_chose() -> bool:
    return getattr(_state, "explicit", None) is not None or any(
        os.environ.get(v, "").strip() for v in ENV_VARS[1:]
    )


def _policy_threads() -> int | None:
    """The count the policy sets: 1, or ``GEOGRASP_BLAS_THREADS`` (``None``: policy off)."""
    text = os.environ.get("GEOGRASP_BLAS_THREADS", "").strip()
    if not text:
        return 1
    try:
        n = int(text)
    except ValueError:
        from geograsp.errors import InputError

        raise InputError("GEOGRASP_BLAS_THREADS", text, "a whole number ≥ 0") from None
    return n if n > 0 else None


def _blas() -> list[Any]:
    """threadpoolctl's controllers of the BLAS libraries loaded now. Building one scans the
    process's shared objects (~2 ms), so it is cached while no module has been imported since
    (a new BLAS arrives with an extension module: SCS brings its own OpenBLAS)."""
    import sys

    key = len(sys.modules)
    with _lock:
        ctl = _controllers.get(key)
        if ctl is None:
            from threadpoolctl import ThreadpoolController

            ctl = ThreadpoolController().select(user_api="blas")
            _controllers[key] = ctl
            for lib in ctl.lib_controllers:
                _defaults.setdefault(lib.filepath, int(lib.num_threads))
    return list(ctl.lib_controllers)


@contextmanager
def _limited(n: int, keep_user: bool) -> Iterator[None]:
    """Run the body with every loaded BLAS at ``n`` threads, restoring the previous counts
    after; ``keep_user``: leave a library alone whose count is not its start-up default (a
    threadpoolctl context of the user's)."""
    libs = _blas()
    saved = [int(lib.get_num_threads()) for lib in libs]
    want = [
        None if keep_user and s != _defaults.get(lib.filepath, s) else n
        for lib, s in zip(libs, saved, strict=True)
    ]
    changed = []
    for lib, s, w in zip(libs, saved, want, strict=True):
        if w is not None and w != s:
            lib.set_num_threads(w)
            changed.append((lib, s))
    try:
        yield
    finally:
        for lib, s in changed:
            lib.set_num_threads(s)


def single_threaded(fn: _F) -> _F:
    """Decorator: the policy around a public entry point (see the module docstring)."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        n = None if _depth() or _user_chose() else _policy_threads()
        if n is None:
            _state.depth = _depth() + 1
            try:
                return fn(*args, **kwargs)
            finally:
                _state.depth -= 1
        _state.depth = 1
        try:
            with _limited(n, keep_user=True):
                return fn(*args, **kwargs)
        finally:
            _state.depth = 0

    return wrapper  # type: ignore[return-value]


@contextmanager
def blas_threads(n: int) -> Iterator[None]:
    """Run geograsp calls inside the block with BLAS on ``n`` threads (the policy's choice of one
    is suspended). ``n`` ≥ 1."""
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        from geograsp.errors import InputError

        raise InputError("blas_threads", n, "a whole number of threads ≥ 1")
    before = getattr(_state, "explicit", None)
    _state.explicit = n
    try:
        with _limited(n, keep_user=False):
            yield
    finally:
        _state.explicit = before
