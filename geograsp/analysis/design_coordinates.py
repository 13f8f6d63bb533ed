"""The unit-free coordinates every design is taken in (:class:`DesignCoordinates`): the
model's states scaled by its own masses and stiffness frequency, its inputs normalized, so that
a design does not depend on the units the grasp was written in."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from geograsp._arrays import norm2

if TYPE_CHECKING:
    from geograsp.analysis.linear import LinearModel

Array = np.ndarray


@dataclass(frozen=True)
class DesignCoordinates:
    r"""Unit-free coordinates for the design, ``x = D x̂`` and ``τ = τ̂ / c``.

    ``D`` is built from the model's own scales: a position coordinate (joint or object) becomes
    ``x̂ = √M_ii x`` (``D_ii = 1/√M_ii``, ``M = diag(M_h, M_o)``) and a velocity coordinate
    ``x̂ = √M_ii v / ω`` (``D_ii = ω/√M_ii``), with ``ω² = tr(M⁻¹ SᵀKS) / n_q`` (the mean
    squared stiffness frequency, a trace: invariant under any change of coordinates). A change
    of length, angle, mass or time units multiplies each coordinate by its factor and ``D`` by
    the same factors (and one common scalar), so ``Â = D⁻¹ A D`` is the same in every unit
    system; the input columns of ``D⁻¹ B_τ`` are normalized (``c``), which removes the torque
    units. Every orthonormal basis, minimum-norm friend and LQR weight of the design is taken
    in these coordinates, so for a given decoupling subspace S the controller, and its
    closed-loop spectrum up to the time unit, does not depend on the units the grasp was
    written in (tested: metres and millimetres, seconds and milliseconds). The subspaces the
    design is given are unit-free too: object-motion complements are taken in the
    kinetic-energy metric (H2, Theorem 1's Y, ker E_uc), and the tracked internal forces are
    weighted in the compliance metric K⁻¹. LQR blocks are weighted with ``Q = I`` here (no
    re-balancing), so a design does not depend on the orthonormal basis a subspace is given in.
    """

    D: Array
    c: Array
    A: Array
    B: Array

    @cached_property
    def norm_A(self) -> float:
        """``‖Â‖₂`` (computed once: the V* test and the synthesis both need it)."""
        return float(norm2(self.A))

    @cached_property
    def eigenvalues(self) -> Array:
        """``eig(Â)`` (computed once: the V* test's PBH tests, and the synthesis' time scale
        where the loop it designs on is ``Â`` itself)."""
        return np.linalg.eigvals(self.A)

    def subspace(self, V: Array) -> Array:
        """Orthonormal basis (design coordinates) of the subspace with basis ``V``."""
        return _orth(V / self.D[:, None])

    def subspace_out(self, V: Array) -> Array:
        """Orthonormal basis (model coordinates) of a subspace given in design coordinates."""
        return _orth(V * self.D[:, None])

    def gain_out(self, F: Array) -> Array:
        """``τ = F x`` from ``τ̂ = F̂ x̂``."""
        return np.asarray(F / self.c[:, None] / self.D[None, :])

    def input_out(self, M: Array) -> Array:
        """Input-space rows back to torques: ``τ = τ̂ / c``."""
        return np.asarray(M / self.c[:, None])


def design_coordinates(lin: LinearModel) -> DesignCoordinates:
    """The design coordinates of ``lin`` (:class:`DesignCoordinates`)."""
    m = np.concatenate([np.diag(lin.Mh), np.diag(lin.Mo)])
    nq = m.size
    A = lin.A
    # tr(M⁻¹ SᵀKS) = −tr of A's stiffness block
    w2 = float(-np.trace(A[nq:, :nq])) / nq
    omega = np.sqrt(w2) if w2 > 0 else 1.0
    pos = 1.0 / np.sqrt(m)
    D = np.concatenate([pos, pos * omega])
    Ah = A * (1.0 / D)[:, None] * D[None, :]
    Bh = lin.B_tau / D[:, None]
    c = np.linalg.norm(Bh, axis=0)
    c[c == 0] = 1.0
    return DesignCoordinates(D=D, c=c, A=Ah, B=Bh / c[None, :])


def _orth(V: Array) -> Array:
    """Orthonormal basis of ``im V`` for a ``V`` of independent columns (a basis mapped by an
    invertible diagonal: no rank decision to make), by a QR of its normalized columns."""
    if V.shape[1] == 0:
        return V.copy()
    Q, _ = np.linalg.qr(V / np.linalg.norm(V, axis=0)[None, :])
    return np.asarray(Q)


__all__ = ["DesignCoordinates", "design_coordinates"]
