r"""Friction limits of a grasp's contacts and their margins.

A unilateral contact ``i`` (one with a normal) holds while its normal force is positive and its
tangential force ``f_t`` and torsion ``m`` (soft-finger and complete contacts in space) lie in the
elliptic limit surface

.. math:: \lambda_i = \frac{\sqrt{\|f_{t,i}\|^2 + (\mu_i m_i / \mu_{t,i})^2
   + \|\mu_i m_{r,i} / \rho_i\|^2}}{\mu_i f_{n,i}} \le 1,

with ``μ`` the Coulomb coefficient, ``μ_t`` [m] the torsional friction (the largest torsion is
``μ_t f_n``) and ``ρ`` [m] the rolling limit on the rolling moments ``m_r`` of complete contacts
(and of soft-finger ones in a plane): the largest is ``ρ f_n``, a flat patch tipping over its
edge. The ellipsoid lies inside the set where each limit holds alone, so it is conservative
where several are loaded at once. Its friction margin is :math:`\mu f_n (1 - \lambda)` [N]
(the distance to the limit measured as a tangential force) and its relative margin
:math:`1 - \lambda`. Frictionless contacts only need ``f_n > 0`` (relative margin 1 while
pressing); contacts without a normal (``axes: world``, the paper's bonded springs) have none and
are left out (NaN).

The program that maximizes the smallest relative margin is
:mod:`geograsp.model.margin_program`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geograsp.model.geometry import Contact

Array = np.ndarray

_ZERO = np.zeros(1)


@dataclass(frozen=True)
class Cones:
    """The friction limits of a list of contacts as index arrays into the force rows ``t``
    (length T); a missing row is index ``T``, a zero appended to ``t``.

    Attributes:
        contact: index of each limited (unilateral) contact in the contact list.
        normal: row of its normal force. tangent: (m × 2) rows of its tangential forces.
        torsion: row of its torsion about the normal. mu: μ (0 for frictionless).
        torsion_scale: ``μ / μ_t`` [1/m] (0 where there is no torsion row).
        rolling: (m × 2) rows of its rolling moments. rolling_scale: ``μ / ρ`` [1/m] (0 where
            it has none).
        planar: contacts in a plane (one tangent, limited by two half-planes).
        n_contacts: number of contacts in the list. rows: T.
    """

    contact: Array
    normal: Array
    tangent: Array
    torsion: Array
    mu: Array
    torsion_scale: Array
    rolling: Array
    rolling_scale: Array
    planar: bool
    n_contacts: int
    rows: int

    @staticmethod
    def of(contacts: tuple[Contact, ...] | list[Contact], planar: bool) -> Cones:
        """The cones of ``contacts`` (in the order of ``t``)."""
        T = sum(c.rows for c in contacts)
        idx: list[int] = []
        nrm: list[int] = []
        tan: list[list[int]] = []
        tor: list[int] = []
        mu: list[float] = []
        ts: list[float] = []
        rol: list[list[int]] = []
        rs: list[float] = []
        k = 0
        for i, c in enumerate(contacts):
            r = c.roles
            if r.normal is not None:
                idx.append(i)
                nrm.append(k + r.normal)
                frictional = c.model != "frictionless"
                tt = [k + j for j in r.tangents] if frictional else []
                tan.append([*tt, T, T][:2])
                has_t = frictional and r.torsion is not None and not planar
                tor.append(k + r.torsion if has_t and r.torsion is not None else T)
                mu.append(c.friction if frictional else 0.0)
                ts.append(c.friction / c.torsional_friction if has_t else 0.0)
                rr = [k + j for j in r.rolling] if frictional else []
                rol.append([*rr, T, T][:2])
                rs.append(c.friction / c.rolling_limit if rr else 0.0)
            k += c.rows
        return Cones(
            contact=np.array(idx, dtype=int),
            normal=np.array(nrm, dtype=int),
            tangent=np.array(tan, dtype=int).reshape(len(idx), 2),
            torsion=np.array(tor, dtype=int),
            mu=np.array(mu, dtype=float),
            torsion_scale=np.array(ts, dtype=float),
            rolling=np.array(rol, dtype=int).reshape(len(idx), 2),
            rolling_scale=np.array(rs, dtype=float),
            planar=planar,
            n_contacts=len(contacts),
            rows=T,
        )

    def friction_rows(self, j: int) -> tuple[list[int], list[float]]:
        r"""Limited contact ``j``'s friction rows (tangents, torsion, rolling moments) and their
        weights in :math:`\lambda` (1, ``μ / μ_t``, ``μ / ρ``); none when frictionless."""
        if self.mu[j] <= 0:
            return [], []
        rows = [int(k) for k in self.tangent[j] if k < self.rows]
        scale = [1.0] * len(rows)
        if self.torsion_scale[j] > 0:
            rows.append(int(self.torsion[j]))
            scale.append(float(self.torsion_scale[j]))
        for k in self.rolling[j]:
            if k < self.rows:
                rows.append(int(k))
                scale.append(float(self.rolling_scale[j]))
        return rows, scale

    @property
    def frictional(self) -> Array:
        """Mask of the limited contacts with friction rows (μ > 0)."""
        return np.asarray(self.mu > 0)

    def parts(self, t: Array) -> tuple[Array, Array]:
        """``(f_n, ‖(f_t, μ m / μ_t, μ m_r / ρ)‖)`` of each limited contact [N]; ``t`` may be
        (..., T)."""
        fn, ft2 = self.squared_parts(t)
        return fn, np.sqrt(ft2)

    def squared_parts(self, t: Array) -> tuple[Array, Array]:
        """``(f_n, ‖(f_t, μ m / μ_t, μ m_r / ρ)‖²)`` of each limited contact [N, N²] (no square
        root: the contact law's all-inside test compares squares)."""
        if t.ndim == 1:  # one sample, on the plant's hot path: plain indexing
            te = np.concatenate((t, _ZERO))
            ft, fn, m = te[self.tangent], te[self.normal], te[self.torsion]
            mr = te[self.rolling]
        else:
            te = np.concatenate([t, np.zeros((*t.shape[:-1], 1))], axis=-1)
            ft, fn, m = te[..., self.tangent], te[..., self.normal], te[..., self.torsion]
            mr = te[..., self.rolling]
        m = m * self.torsion_scale
        mr = mr * self.rolling_scale[:, None]
        return fn, (ft * ft).sum(axis=-1) + m * m + (mr * mr).sum(axis=-1)

    def margins(self, t: Array) -> tuple[Array, Array]:
        """Per contact of the list (NaN where unlimited): friction margin ``μ f_n (1 − λ)`` [N]
        and relative margin ``1 − λ`` (frictionless: ``f_n`` and 1 while pressing; a contact
        with ``f_n ≤ 0`` has relative margin 0 if it carries nothing, its forces within 1e-12 of
        the list's largest, else −1: a pull or a tangential force without a normal one)."""
        fn, ft = self.parts(t)
        shape = (*t.shape[:-1], self.n_contacts)
        absolute = np.full(shape, np.nan)
        relative = np.full(shape, np.nan)
        a, rel = self.margins_of(fn, ft)
        absolute[..., self.contact] = a
        relative[..., self.contact] = rel
        return absolute, relative

    def margins_of(self, fn: Array, ft: Array) -> tuple[Array, Array]:
        """:meth:`margins` of the limited contacts (in their order) from their :meth:`parts`
        (for callers that already have them)."""
        fr = self.mu > 0
        a = np.where(fr, self.mu * fn - ft, fn)
        # a contact "carries nothing" when its forces are at the rounding level of the largest
        # force of the list: exactly zero decided the sign of a 1e-17 N contact by rounding (a
        # relabelled grasp read 0.54 in one order and -1 in the other)
        scale = np.maximum(np.abs(fn), ft).max(axis=-1, keepdims=True, initial=0.0)
        nothing = (np.abs(fn) <= 1e-12 * scale) & (ft <= 1e-12 * scale)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(fn > 0, np.where(fr, a / (self.mu * fn), 1.0), -1.0)
        # a pull (f_n < 0) is outside whatever its tangential force: it had read 0
        return a, np.where(nothing, 0.0, rel)


__all__ = ["Cones"]
