"""The step programs of :func:`geograsp.model.margin_program.maximize_margin` in Clarabel's
form, kept as the values of one fixed sparsity pattern so that a Dinkelbach step updates them
in place."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from geograsp.model.cones import Cones

Array = np.ndarray


@dataclass(frozen=True)
class Layout:
    """The step programs of one :func:`maximize_margin` call in Clarabel's form
    ``A x + s = b``, ``s`` in ``cones`` (``x = [y, s]``; rows of ``t`` are ``ce + Ee y``, with a
    zero row appended for missing rows): contact ``j``'s margin ``N_j − ρ D_j`` is at least
    ``s · dk[j]`` (the generalized Dinkelbach step of Crouzeix, Ferland and Schaible,
    superlinear where the plain one is linear).

    ``A`` is affine in ``ρ`` and in the per-contact scales ``dk`` (column ``ny`` of the rows
    ``dk_rows``, contact ``dk_owner``), ``b`` affine in ``ρ``; both are kept as the values of
    one fixed sparsity pattern (CSC order), so a step is two vector operations.
    """

    data0: Array
    ddata: Array
    b0: Array
    db: Array
    dk_slots: Array
    dk_owner: Array
    shape: tuple[int, int]
    indices: Array
    indptr: Array
    mask: Array
    cones: list[Any]

    @staticmethod
    def of(
        cones: Cones,
        fr: Array,
        Ee: Array,
        ce: Array,
        ny: int,
        A_eq: Array | None,
        b_eq: Array | None,
        f_min: float,
        f_max: float,
        balls: list[tuple[Array, float]],
    ) -> Layout:
        import clarabel

        blocks: list[tuple[Array, Array, Array, Array]] = []  # (A0 on y, dA on y, b0, db)
        out: list[Any] = []
        dk_rows: list[Array] = []
        dk_owner: list[Array] = []
        m = 0

        def add(A0: Array, b0: Array, dA: Array | None = None, db: Array | None = None) -> None:
            nonlocal m
            blocks.append(
                (
                    A0,
                    np.zeros_like(A0) if dA is None else dA,
                    b0,
                    np.zeros_like(b0) if db is None else db,
                )
            )
            m += A0.shape[0]

        if A_eq is not None and A_eq.shape[0]:
            assert b_eq is not None
            add(A_eq, np.asarray(b_eq, dtype=float))
            out.append(clarabel.ZeroConeT(A_eq.shape[0]))
        # normal bounds: f_n ≥ f_min → −f_n + s = −f_min (s ≥ 0); f_n ≤ f_max
        En, cn = Ee[cones.normal], ce[cones.normal]
        if np.isfinite(f_max):
            add(np.vstack([-En, En]), np.concatenate([cn - f_min, f_max - cn]))
        else:
            add(-En, cn - f_min)
        out.append(clarabel.NonnegativeConeT(blocks[-1][0].shape[0]))
        mu = cones.mu[fr]
        En, cn = Ee[cones.normal[fr]], ce[cones.normal[fr]]
        if cones.planar and not (cones.rolling_scale[fr] > 0).any():
            # (1 − ρ) μ f_n ∓ f_t ≥ s dk: two half-planes a contact
            Et, ct = Ee[cones.tangent[fr, 0]], ce[cones.tangent[fr, 0]]
            A0 = np.vstack([-(mu[:, None] * En - Et), -(mu[:, None] * En + Et)])
            dA = np.vstack([mu[:, None] * En] * 2)
            b0 = np.concatenate([mu * cn - ct, mu * cn + ct])
            db = np.concatenate([-mu * cn] * 2)
            dk_rows.append(m + np.arange(2 * fr.size))
            dk_owner.append(np.concatenate([fr, fr]))
            add(A0, b0, dA, db)
            out.append(clarabel.NonnegativeConeT(2 * fr.size))
        else:  # ((1 − ρ) μ f_n − s dk, f_t, μ m / μ_t, μ m_r / ρ) in a Lorentz cone a contact
            src: list[int] = []
            coef: list[float] = []
            first: list[int] = []
            for j in fr:
                fric, scale = cones.friction_rows(int(j))
                first.append(len(src))
                src += [int(cones.normal[j]), *fric]
                coef += [float(cones.mu[j]), *scale]
                out.append(clarabel.SecondOrderConeT(1 + len(fric)))
            k = np.asarray(coef)
            heads = np.asarray(first)
            A0 = -k[:, None] * Ee[src]
            b0 = k * ce[src]
            dA = np.zeros_like(A0)
            db = np.zeros_like(b0)
            dA[heads] = mu[:, None] * En
            db[heads] = -mu * cn
            dk_rows.append(m + heads)
            dk_owner.append(fr)
            add(A0, b0, dA, db)
        for R, r in balls:  # (r, R y) in the Lorentz cone
            add(np.vstack([np.zeros((1, ny)), -R]), np.concatenate([[r], np.zeros(R.shape[0])]))
            out.append(clarabel.SecondOrderConeT(R.shape[0] + 1))
        A0 = np.zeros((m, ny + 1))
        dA = np.zeros((m, ny + 1))
        A0[:, :ny] = np.vstack([blk[0] for blk in blocks])
        dA[:, :ny] = np.vstack([blk[1] for blk in blocks])
        rows = np.concatenate(dk_rows)
        A0[rows, ny] = 1.0  # a placeholder: the pattern holds every dk entry
        mask = (A0 != 0) | (dA != 0)
        mt = mask.T
        indices = np.nonzero(mt)[1]
        indptr = np.concatenate([[0], np.cumsum(mt.sum(axis=1))])
        slot = np.full(mask.shape, -1)
        slot.T[mt] = np.arange(int(mt.sum()))
        A0[rows, ny] = 0.0
        return Layout(
            data0=A0.T[mt],
            ddata=dA.T[mt],
            b0=np.concatenate([blk[2] for blk in blocks]),
            db=np.concatenate([blk[3] for blk in blocks]),
            dk_slots=slot[rows, ny],
            dk_owner=np.concatenate(dk_owner),
            shape=(m, ny + 1),
            indices=indices,
            indptr=indptr,
            mask=mask,
            cones=out,
        )

    def at(self, rho: float, dk: Array) -> tuple[Array, Array]:
        """``(values of A, b)`` of the step at ``rho`` with scales ``dk``."""
        data = self.data0 + rho * self.ddata
        data[self.dk_slots] = dk[self.dk_owner]
        return data, self.b0 + rho * self.db

    def matrix(self, data: Array) -> Any:
        """``A`` with values ``data`` as a scipy CSC matrix (explicit zeros kept: the pattern
        is the same for every step)."""
        import scipy.sparse as sp

        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape)

    def dense(self, data: Array) -> Array:
        """``A`` with values ``data`` as a dense array."""
        A = np.zeros(self.shape)
        A.T[self.mask.T] = data
        return A


def csc(M: Array) -> Any:
    """``M`` as a scipy CSC matrix, built from its nonzeros column by column."""
    import scipy.sparse as sp

    nz = M.T != 0
    rows = np.nonzero(nz)[1]
    indptr = np.concatenate([[0], np.cumsum(nz.sum(axis=1))])
    return sp.csc_matrix((M.T[nz], rows, indptr), shape=M.shape)


__all__ = ["Layout", "csc"]
