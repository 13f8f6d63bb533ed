"""One grasp from a cold start and in process: analysis + synthesis of the shipped hand scenes,
next to the LAPACK time they contain, and the cold command line next to its import floor.

In process (best of 20, after a warm-up call): ``analyze(lin, sizes, repair=True)`` followed by
``synthesize`` (as ``geograsp simulate`` runs them), with the library's default thread policy
(one BLAS thread, ``geograsp.threads``: what a user gets by default) and, for comparison, with
the policy off (``GEOGRASP_BLAS_THREADS=0``: BLAS at its own default, one thread a core).
"vs peer" divides the 301 ms the peer toolbox's analysis bundle took on a 12-contact hand
(Octave, measured for issue #18 on a 2-core machine) by the time here. The LAPACK column is
the time spent inside the numpy.linalg and scipy.linalg calls of one run and the LAPACK routines
it calls directly through scipy.linalg.lapack (timed by wrapping them; before 2026-12-25 the
direct ones were missed and counted as overhead), the floor any implementation making the same
factorizations pays. Matrix products are not LAPACK and count as overhead.

Cold (median of 5 fresh processes): ``python -c "import numpy, pinocchio"`` (the floor),
``geograsp --help``, ``geograsp analyze SCENE --json``. Figures depend on the machine and on its
load; the targets of issue #18 were set on a 2-core machine. Run:

    python bench/bench_grasp.py
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
from _timing import best

from geograsp.analysis.analyze import analyze
from geograsp.analysis.synthesis import synthesize
from geograsp.model import build_model, load_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("allegro_cylinder", "hand20_cylinder")
PEER_MS = 301.0  # the peer toolbox's analysis bundle on the 12-contact hand (Octave, issue #18)


class LapackClock:
    """Accumulates the wall time spent inside numpy.linalg / scipy.linalg calls and the LAPACK
    routines called directly through scipy.linalg.lapack (matrix products, BLAS, are not
    counted: they are part of the overhead the ratio measures)."""

    NP = ("svd", "eig", "eigvals", "eigh", "solve", "inv", "qr", "cholesky", "lstsq", "pinv", "det")
    SP = (
        "schur",
        "solve_triangular",
        "qr",
        "svd",
        "eig",
        "eigvals",
        "solve",
        "lu_factor",
        "lu_solve",
        "solve_continuous_are",
        "solve_sylvester",
        "matrix_balance",
        "null_space",
        "cho_factor",
        "cho_solve",
        "inv",
    )
    RAW = ("dgecon", "dtrexc")  # scipy.linalg.lapack routines the library calls by name

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0
        self._saved: list[tuple[Any, str, Callable[..., Any]]] = []
        self._depth = 0

    def _wrap(self, f: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*a: Any, **k: Any) -> Any:
            if self._depth:
                return f(*a, **k)
            self._depth += 1
            t0 = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                self.seconds += time.perf_counter() - t0
                self.calls += 1
                self._depth -= 1

        return timed

    def __enter__(self) -> LapackClock:
        for mod, names in ((np.linalg, self.NP), (sla, self.SP), (sla.lapack, self.RAW)):
            for n in names:
                if hasattr(mod, n):
                    self._saved.append((mod, n, getattr(mod, n)))
                    setattr(mod, n, self._wrap(getattr(mod, n)))
        # LAPACK routines called directly (the doubling algorithm's getrf/getrs, the
        # condition estimates, the balancing): the functions get_lapack_funcs hands out
        found = sla.lapack.get_lapack_funcs
        self._saved.append((sla.lapack, "get_lapack_funcs", found))

        def funcs(names: Any, *a: Any, **k: Any) -> Any:
            got = found(names, *a, **k)
            if isinstance(got, (list, tuple)):
                return type(got)(self._wrap(f) for f in got)
            return self._wrap(got)

        sla.lapack.get_lapack_funcs = funcs
        return self

    def __exit__(self, *exc: object) -> None:
        for mod, n, f in self._saved:
            setattr(mod, n, f)


def in_process(name: str) -> tuple[float, float, int, int, int]:
    gm = build_model(load_scene(ROOT / "urdf" / "scenes" / f"{name}.yaml"))
    lin = gm.linearize()
    sizes = [c.rows for c in gm.contacts]

    def one() -> None:
        a = analyze(lin, sizes, repair=True)
        synthesize(lin, a, allow_repair=True, sizes=sizes)

    one()
    t = best(one, 20)
    with LapackClock() as clock:
        one()
    return t, clock.seconds, clock.calls, lin.nv, len(gm.contacts)


def cold(cmd: list[str], runs: int = 5) -> float:
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main() -> None:
    if os.environ.get("_GEOGRASP_BENCH_CHILD"):
        for name in SCENES:
            t, *_ = in_process(name)
            print(f"{t * 1e3:.2f}")
        return
    print("analysis + synthesis in process (best of 20)")
    print(
        f"{'scene':<18} {'nv':>3} {'contacts':>8} {'1 thread':>9} {'LAPACK':>8} {'calls':>6} "
        f"{'ratio':>6} {'policy off':>11} {'vs peer':>8}"
    )
    env = dict(os.environ, GEOGRASP_BLAS_THREADS="0", _GEOGRASP_BENCH_CHILD="1")
    out = subprocess.run(
        [sys.executable, __file__], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    for name, dflt in zip(SCENES, out, strict=True):
        t, lap, calls, nv, nc = in_process(name)
        print(
            f"{name:<18} {nv:>3} {nc:>8} {t * 1e3:7.2f}ms {lap * 1e3:6.2f}ms {calls:>6} "
            f"{t / lap:6.2f} {float(dflt):9.2f}ms {PEER_MS / (t * 1e3):7.0f}x"
        )
    print("\ncold command line (median of 5 fresh processes)")
    py = sys.executable
    exe = str(Path(py).with_name("geograsp"))
    scene = "urdf/scenes/hand20_cylinder.yaml"
    floor = cold([py, "-c", "import numpy, pinocchio"])
    helpt = cold([exe, "--help"])
    ana = cold([exe, "analyze", scene, "--json"])
    print(f"  import numpy, pinocchio (floor)   {floor:6.3f} s")
    print(f"  geograsp --help                   {helpt:6.3f} s")
    print(
        f"  geograsp analyze {scene} --json  {ana:6.3f} s  ({ana - floor:+.3f} s above the floor)"
    )


if __name__ == "__main__":
    main()
