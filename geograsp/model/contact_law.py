r"""The nonlinear plant's contact law: unilateral, with Coulomb friction on an elastic tangential
spring and an elliptic limit on the torsion (see docs/conventions.md).

The trial force rows are those of the bonded spring–damper, :math:`t = t_o + K (r - s) + B\,\dot
r`, with ``r`` the relative displacement in the contact's rows (which turn with the link) and
``s`` the slip offsets. Then, per contact with a normal:

* **separated** when the elastic normal force :math:`t_{o,n} + (K (r - s))_n \le 0`: all its rows
  carry zero;
* **slipping** when :math:`\lambda = \sqrt{\|f_t\|^2 + (\mu m/\mu_t)^2} / (\mu f_n) > 1`: the
  tangential forces and the torsion are scaled by :math:`1/\lambda` onto the limit surface;
* **sticking** otherwise, the trial force unchanged.

After a slip or a separation the offsets ``s`` of that contact's friction rows are moved so
that the elastic force there equals the limited one (the return mapping of elastic–plastic
friction: the spring's anchor moves on the object), and the next step starts from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geograsp.model.cones import Cones
from geograsp.model.geometry import Contact

Array = np.ndarray


@dataclass(frozen=True)
class ContactForces:
    """The contact law evaluated at one state.

    Attributes:
        t: contact force rows (t,) in the contact frames as they move [N, N·m].
        generalized: the contacts' generalized force on the combined model,
            ``−Σ_i J_rel,iᵀ D_i(q)ᵀ t_i`` (nv,) [N, N·m].
        rows: the row directions ``D_i(q)`` stacked (t × 6).
        state: per contact 0 stick, 1 slip, 2 separated (contacts without a normal: 0).
        slip: the slip offsets after the return mapping (t,), or None when no contact
            slipped or separated (the offsets are unchanged).
    """

    t: Array
    generalized: Array
    rows: Array
    state: Array
    slip: Array | None

    def world_wrenches(self, row_sum: Array) -> Array:
        """Per contact the world-axes wrench ``D_i(q)ᵀ t_i`` on the object (nc × 6)."""
        return np.asarray(row_sum @ (self.rows * self.t[:, None]))


_ZERO = np.zeros(1)

STICK, SLIP, SEPARATED = 0, 1, 2
"""Contact states along a run."""

ON_LIMIT = 1.0 + 8.0 * float(np.finfo(float).eps)
"""A force on the limit surface to rounding sticks (``λ ≤ 1 + 8ε``): after a slip's return
mapping the same pose must stick, whichever way the last bits of the force were rounded."""


@dataclass(frozen=True)
class ContactLaw:
    """Index arrays and matrices of the contact law of a grasp (built once per plant).

    Attributes:
        cones: the friction limits. t_o, K: preload and stiffness (t,), (t × t).
        row_contact: contact of each row. row_sum: (nc × t) 0/1 matrix summing rows by contact.
        contact_rows: the rows of each contact. friction_of: its friction rows (tangents, and
            the torsion in space). fric_rows, fric_owner: all friction rows of the limited
            contacts and the index of their contact among ``cones.contact``.
    """

    cones: Cones
    t_o: Array
    K: Array
    row_contact: Array
    row_sum: Array
    contact_rows: tuple[Array, ...]
    friction_of: tuple[Array, ...]
    fric_rows: Array
    fric_owner: Array

    @staticmethod
    def of(contacts: tuple[Contact, ...], t_o: Array, K: Array, planar: bool) -> ContactLaw:
        cones = Cones.of(contacts, planar)
        starts = np.cumsum([0] + [c.rows for c in contacts])
        nc = len(contacts)
        contact_rows = tuple(np.arange(starts[i], starts[i + 1]) for i in range(nc))

        def friction_rows(i: int, c: Contact) -> Array:
            if not c.unilateral or c.model == "frictionless":
                return np.zeros(0, dtype=int)
            rows = [starts[i] + j for j in c.roles.tangents]
            if c.roles.torsion is not None and not planar:
                rows.append(starts[i] + c.roles.torsion)
            return np.array(rows, dtype=int)

        friction_of = tuple(friction_rows(i, c) for i, c in enumerate(contacts))
        owner = [np.full(len(friction_of[i]), j) for j, i in enumerate(cones.contact)]
        row_contact = np.repeat(np.arange(nc), [c.rows for c in contacts])
        empty = np.zeros(0, dtype=int)
        return ContactLaw(
            cones=cones,
            t_o=t_o,
            K=K,
            row_contact=row_contact,
            row_sum=(row_contact[None, :] == np.arange(nc)[:, None]).astype(float),
            contact_rows=contact_rows,
            friction_of=friction_of,
            fric_rows=np.concatenate([friction_of[i] for i in cones.contact]).astype(int)
            if cones.contact.size
            else empty,
            fric_owner=np.concatenate(owner).astype(int) if owner else empty,
        )

    def limit(
        self, t: Array, elastic: Array, r: Array, slip: Array | None
    ) -> tuple[Array, Array, Array | None]:
        """The limits of the module docstring on the trial rows ``t`` (``elastic`` their
        elastic part, ``r`` the displacement, ``slip`` the offsets, None: zero): the limited
        rows, the contact states and the new offsets (None when no contact slipped or
        separated)."""
        cn = self.cones
        state = np.zeros(len(self.contact_rows), dtype=np.int8)
        fn, ft2 = cn.squared_parts(t)
        fn_el = elastic[cn.normal]  # every limited contact has a real normal row
        # the common case first: every contact pressing and inside its limit surface
        inside = (fn_el > 0.0) & (fn > 0.0) & (ft2 <= (ON_LIMIT * cn.mu * fn) ** 2)
        if inside.all():
            return t, state, None
        apart = fn_el <= 0.0
        fn = np.where(apart, 0.0, np.maximum(fn, 0.0))
        ft = np.sqrt(ft2)
        lam = np.zeros_like(fn)
        fr = cn.mu > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            lam[fr] = np.where(fn[fr] > 0, ft[fr] / (cn.mu[fr] * fn[fr]), np.inf)
        slipping = (lam > ON_LIMIT) & ~apart
        if not (apart.any() or slipping.any()):
            return t, state, None
        out = np.concatenate((t, _ZERO))
        out[cn.normal] = fn
        scale = np.ones_like(fn)
        scale[slipping] = 1.0 / lam[slipping]
        scale[apart] = 0.0
        out[self.fric_rows] *= scale[self.fric_owner]
        out = out[:-1]
        for j in np.nonzero(apart)[0]:  # a separated contact carries nothing at all
            out[self.contact_rows[cn.contact[j]]] = 0.0
        state[cn.contact[slipping]] = SLIP
        state[cn.contact[apart]] = SEPARATED
        # return mapping: offsets on the friction rows of the changed contacts so that
        # t_o + K (r − s) equals the limited force there (the normal row stays elastic)
        changed = np.concatenate(
            [self.friction_of[cn.contact[j]] for j in np.nonzero(slipping | apart)[0]]
        ).astype(int)
        new = np.zeros_like(r) if slip is None else slip.copy()
        if changed.size:
            rest = np.setdiff1d(np.arange(r.size), changed)
            e_rest = r[rest] - new[rest]
            rhs = out[changed] - self.t_o[changed] - self.K[np.ix_(changed, rest)] @ e_rest
            new[changed] = r[changed] - np.linalg.solve(self.K[np.ix_(changed, changed)], rhs)
        return out, state, new


__all__ = ["SEPARATED", "SLIP", "STICK", "ContactForces", "ContactLaw"]
