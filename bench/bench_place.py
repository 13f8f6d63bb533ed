"""Benchmark of eigenvalue assignment (:func:`geograsp.subspace.place` and the friend).

Two families, each at n = 50, 100, 200 states:

* *well-conditioned requests*: ``A = X Λ Xᵀ − B F₀`` with X orthogonal, so a gain with
  orthogonal closed-loop eigenvectors exists and an accurate method meets the request to
  round-off (1, 3 and n/8 inputs);
* *mechanical*: the random mass-spring chains of ``bench_subspace.py`` (n/2 dofs, n/8
  actuators), all n eigenvalues requested on a Butterworth circle at the plant's RMS frequency
  through ``friend(A, B, X)``: a hard request whose closed loop has κ ≈ 1e9, so the miss is
  the problem's conditioning, reported next to the time.

Columns: best wall time of 3 calls, the miss (relative to each eigenvalue's modulus), κ₂ of the
closed-loop eigenvectors; with ``slycot`` installed, the same for SLICOT's SB01BD (the Schur
method python-control and Octave use), for reference. The BLAS thread count is the one a
user gets by default; it is printed. Run:

    python bench/bench_place.py
"""

from __future__ import annotations

import warnings

import numpy as np
from _timing import best
from bench_subspace import mechanical
from threadpoolctl import threadpool_info

from geograsp import subspace as ss
from geograsp.errors import GeograspWarning
from geograsp.subspace.placement import _real_block


def well_conditioned(n: int, m: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = np.linalg.qr(rng.standard_normal((n, n)))[0]
    mag, ang = rng.uniform(1.0, 10.0, n // 2), rng.uniform(0.1, 1.4, n // 2)
    upper = mag * np.exp(1j * (np.pi - ang))
    p = np.concatenate([upper, upper.conj(), -rng.uniform(1.0, 10.0, n % 2)])
    B = rng.standard_normal((n, m))
    A = X @ _real_block(p) @ X.T - B @ (3.0 * rng.standard_normal((m, n)))
    return A, B, p


def miss_and_kappa(
    A: np.ndarray, B: np.ndarray, G: np.ndarray, p: np.ndarray
) -> tuple[float, float]:
    w, X = np.linalg.eig(A + B @ G)
    return ss.spectrum_error(w, p, floor=1e-12 * np.linalg.norm(A, 2)), float(np.linalg.cond(X))


def sb01bd(A: np.ndarray, B: np.ndarray, p: np.ndarray) -> np.ndarray | None:
    try:
        import slycot
    except ImportError:
        return None
    reals = [x for x in p if abs(x.imag) <= 1e-12 * abs(x)]
    ups = [x for x in p if x.imag > 1e-12 * abs(x)]
    w = np.array(reals + [y for x in ups for y in (x, np.conj(x))])
    alpha = float(np.min(np.linalg.eigvals(A).real)) - 1.0  # move every eigenvalue
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = slycot.sb01bd(A.shape[0], B.shape[1], p.size, alpha, A, B, w, "C")
    return np.asarray(out[5])


def row(name: str, A: np.ndarray, B: np.ndarray, p: np.ndarray, place) -> str:  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeograspWarning)  # the miss is printed instead
        G = place()
        t = best(place, 3)
    e, k = miss_and_kappa(A, B, G, p)
    text = f"{name:<26} {t * 1e3:9.1f}ms {e:9.1e} {k:9.1e}"
    s = max(np.linalg.norm(A, 2), float(np.max(np.abs(p))))
    Fs = sb01bd(A / s, B, p / s)
    if Fs is not None:
        ts = best(lambda: sb01bd(A / s, B, p / s), 3)
        es, ks = miss_and_kappa(A / s, B, Fs, p / s)
        text += f" | {ts * 1e3:8.1f}ms {es:9.1e} {ks:9.1e}"
    return text


def main() -> None:
    blas = [f"{i['internal_api']} {i['num_threads']} thread(s)" for i in threadpool_info()]
    print("BLAS:", ", ".join(blas))
    head = f"{'case':<26} {'time':>11} {'miss':>9} {'kappa':>9}"
    print(head + f" | {'SB01BD':>10} {'miss':>9} {'kappa':>9}")
    for n in (50, 100, 200):
        for m in (1, 3, n // 8):
            A, B, p = well_conditioned(n, m)
            print(
                row(
                    f"well-conditioned n={n} m={m}",
                    A,
                    B,
                    p,
                    lambda A=A, B=B, p=p: ss.place(A, B, p),
                )
            )
    for n in (50, 100, 200):
        A, B, _ = mechanical(n)
        w = float(np.sqrt(np.mean(np.abs(np.linalg.eigvals(A)) ** 2)))
        p = ss.butterworth(n, w)
        I = np.eye(n)

        def fr(
            A: np.ndarray = A, B: np.ndarray = B, p: np.ndarray = p, I: np.ndarray = I
        ) -> np.ndarray:
            return ss.friend(A, B, I, internal=p).F

        print(row(f"mechanical friend n={n} m={n // 8}", A, B, p, fr))


if __name__ == "__main__":
    main()
