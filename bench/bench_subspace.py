"""Benchmark of the subspace core against the bare LAPACK floor it rests on.

For random mechanical-like systems (n states, n/2 dofs, n/8 actuators, a position output), it
times V* = V*(A, im B, ker E), R_V* and an eigenvalue-assigning friend, next to the time of the
bare SVDs those computations perform (the same number of n × n SVDs). Run:

    python bench/bench_subspace.py
"""

from __future__ import annotations

import numpy as np
from _timing import best

from geograsp import subspace as ss


def mechanical(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    dof = n // 2
    L = rng.standard_normal((dof, dof))
    K = 1e4 * (L.T @ L / dof + np.eye(dof))
    C = 1e-2 * K
    Minv = np.diag(1.0 / rng.uniform(0.05, 2.0, dof))
    A = np.block([[np.zeros((dof, dof)), np.eye(dof)], [-Minv @ K, -Minv @ C]])
    m = max(1, n // 8)
    B = np.vstack([np.zeros((dof, m)), Minv @ rng.standard_normal((dof, m))])
    E = np.hstack([rng.standard_normal((max(1, dof // 4), dof)), np.zeros((max(1, dof // 4), dof))])
    return A, B, E


class SVDCounter:
    """Counts the SVDs the core performs (by wrapping numpy.linalg.svd)."""

    def __init__(self) -> None:
        self.shapes: list[tuple[int, ...]] = []
        self._orig = np.linalg.svd

    def __enter__(self) -> SVDCounter:
        orig = self._orig

        def wrapped(a, *args, **kw):  # type: ignore[no-untyped-def]
            self.shapes.append(np.shape(a))
            return orig(a, *args, **kw)

        np.linalg.svd = wrapped  # type: ignore[assignment]
        return self

    def __exit__(self, *exc: object) -> None:
        np.linalg.svd = self._orig  # type: ignore[assignment]


def main() -> None:
    print(
        f"{'n':>4} {'V*':>9} {'R_V*':>9} {'friend':>9} {'total':>9} {'#svd':>5} "
        f"{'svd floor':>10} {'ratio':>6}"
    )
    for n in (10, 20, 50, 100, 200):
        A, B, E = mechanical(n)
        kerE = ss.kernel(E)
        reps = 5 if n <= 100 else 3
        V = ss.max_controlled_invariant(A, B, kerE)
        t_v = best(lambda A=A, B=B, kerE=kerE: ss.max_controlled_invariant(A, B, kerE), reps)
        t_r = best(lambda A=A, B=B, V=V: ss.controllability_subspace(A, B, V), reps)
        t_f = best(lambda A=A, B=B, V=V: ss.friend(A, B, V), reps)
        with SVDCounter() as c:
            ss.max_controlled_invariant(A, B, kerE)
            ss.controllability_subspace(A, B, V)
            ss.friend(A, B, V)
        rng = np.random.default_rng(1)
        mats = [rng.standard_normal(s) for s in c.shapes if len(s) == 2]

        def floor(mats: list[np.ndarray] = mats) -> None:
            for M in mats:
                np.linalg.svd(M, full_matrices=True)

        t_floor = best(floor, reps)
        total = t_v + t_r + t_f
        print(
            f"{n:>4} {t_v * 1e3:8.2f}ms {t_r * 1e3:8.2f}ms {t_f * 1e3:8.2f}ms {total * 1e3:8.2f}ms "
            f"{len(mats):>5} {t_floor * 1e3:9.2f}ms {total / t_floor:6.2f}"
        )


if __name__ == "__main__":
    main()
