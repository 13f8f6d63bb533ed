"""The BLAS thread policy (geograsp.threads): one thread inside entry points, the caller's
setting restored after, a user's explicit choice respected."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (load scipy's BLAS before the policy looks)
from threadpoolctl import threadpool_info, threadpool_limits

import geograsp
from geograsp import threads
from geograsp.errors import InputError


def _counts() -> list[int]:
    """Thread counts of the BLAS libraries that can run threads (a single-threaded build, as
    the OpenBLAS that SCS ships, stays at 1 whatever is asked of it)."""
    return [
        int(i["num_threads"])
        for i in threadpool_info()
        if i["user_api"] == "blas" and _MULTI.setdefault(i["filepath"], i["num_threads"] > 1)
    ]


_MULTI: dict[str, bool] = {}


@threads.single_threaded
def _probe() -> list[int]:
    return _counts()


@threads.single_threaded
def _outer() -> tuple[list[int], list[int]]:
    return _counts(), _probe()


@pytest.fixture(autouse=True)
def _no_env(monkeypatch: pytest.MonkeyPatch) -> None:
    for v in threads.ENV_VARS:
        monkeypatch.delenv(v, raising=False)
    if not _counts():
        pytest.skip("no BLAS here runs more than one thread: nothing for the policy to limit")


def test_entry_points_run_on_one_thread_and_restore() -> None:
    before = _counts()
    assert set(_probe()) == {1}
    assert _counts() == before
    outer, inner = _outer()  # nested: still one thread, switched once
    assert set(outer) == set(inner) == {1}
    assert _counts() == before


def test_the_policy_applies_to_the_library_entry_points() -> None:
    seen: list[list[int]] = []
    from geograsp import subspace as ss

    A = np.array([[0.0, 1.0], [-1.0, -0.1]])
    B = np.array([[0.0], [1.0]])
    from geograsp.subspace import placement

    original = placement._best_gain

    def spy(*args, **kw):  # type: ignore[no-untyped-def]
        seen.append(_counts())
        return original(*args, **kw)

    placement._best_gain = spy  # type: ignore[assignment]
    try:
        ss.place(A, B, [-1.0, -2.0])
    finally:
        placement._best_gain = original  # type: ignore[assignment]
    assert seen and set(seen[0]) == {1}


def test_blas_threads_is_respected() -> None:
    with geograsp.blas_threads(2):
        assert set(_probe()) == {2}
    with pytest.raises(InputError, match="blas_threads"), geograsp.blas_threads(0):
        pass


def test_environment_turns_the_policy_off_or_sets_the_count(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    before = _counts()
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    assert _probe() == before  # the user's setting: BLAS runs as it is
    monkeypatch.delenv("OMP_NUM_THREADS")
    monkeypatch.setenv("GEOGRASP_BLAS_THREADS", "2")
    assert set(_probe()) == {2}
    monkeypatch.setenv("GEOGRASP_BLAS_THREADS", "0")
    assert _probe() == before
    monkeypatch.setenv("GEOGRASP_BLAS_THREADS", "many")
    with pytest.raises(InputError, match="GEOGRASP_BLAS_THREADS"):
        _probe()


def test_a_threadpoolctl_context_of_the_users_is_kept() -> None:
    default = max(_counts())
    mine = default + 1
    with threadpool_limits(mine, user_api="blas"):
        assert set(_probe()) == {mine}
    with threadpool_limits(1, user_api="blas"):
        assert set(_probe()) == {1}
