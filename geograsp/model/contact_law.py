r"""The nonlinear plant's contact law: unilateral, with Coulomb friction on an elastic tangential
spring and an elliptic limit on the torsion and the rolling moments (see docs/conventions.md).

The trial force rows are those of the bonded spring–damper, :math:`t = t_o + K (r - s) + B\,\dot
r`, with ``r`` the relative displacement in the contact's rows (which turn with the link) and
``s`` the slip offsets (the anchors of the friction springs on the object). Then, per contact
with a normal:

* **separated** when the elastic normal force :math:`t_{o,n} + (K (r - s))_n \le 0` (with the
  friction springs unloaded, for a stiffness that couples them to the normal): all its rows
  carry zero, and its anchors move so that its friction springs carry nothing (contact made
  again starts unloaded: no memory of the motion while apart); also, **lifting off**, when the
  contact still penetrates but the limited rows carry nothing (the damper pulled the normal
  force to zero; its friction rows are returned as a slip's that unloads it, :func:`_slip`);
* **slipping** when :math:`\lambda = \sqrt{\|f_t\|^2 + (\mu m/\mu_t)^2 + \|\mu m_r/\rho\|^2} /
  (\mu f_n) > 1`: the friction rows are returned
  onto the limit surface, the anchors moving along its normal (the return mapping of
  elastic–plastic friction with the damper on the elastic rate, :func:`_slip`; it never
  creates energy);
* **sticking** otherwise, the trial force unchanged.

The next step starts from the moved anchors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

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
class _Limited:
    """One contact with a normal: its index in the contact list, its normal row, friction rows
    (tangents, torsion, rolling moments) and their weights in λ, μ, and the blocks of ``K`` and
    ``B`` on ``[normal, friction rows]``."""

    index: int
    normal: int
    rows: Array
    weight: Array
    mu: float
    K: Array
    B: Array


@dataclass(frozen=True)
class ContactLaw:
    """Index arrays and matrices of the contact law of a grasp (built once per plant).

    Attributes:
        cones: the friction limits. t_o, K: preload and stiffness (t,), (t × t; block-diagonal
            by contact, as the model builds it).
        row_contact: contact of each row. row_sum: (nc × t) 0/1 matrix summing rows by contact.
        contact_rows: the rows of each contact. limited: per contact of ``cones.contact``
            its friction rows (tangents, torsion, rolling moments) and blocks for the return
            mapping. fric_idx, fric_w, schur_w: the same friction rows as a table (padded with
            ``t``, a zero), their weights in λ, and ``w = K_FF⁻¹ K_Fn`` on them, for the normal
            force with the friction springs unloaded, ``el_n − wᵀ el_F`` (``w = 0`` on a
            stiffness that does not couple them).
    """

    cones: Cones
    t_o: Array
    K: Array
    row_contact: Array
    row_sum: Array
    contact_rows: tuple[Array, ...]
    limited: tuple[_Limited, ...]
    fric_idx: Array
    fric_w: Array
    schur_w: Array

    @staticmethod
    def of(
        contacts: tuple[Contact, ...], t_o: Array, K: Array, planar: bool, B: Array | None = None
    ) -> ContactLaw:
        cones = Cones.of(contacts, planar)
        starts = np.cumsum([0] + [c.rows for c in contacts])
        nc = len(contacts)
        contact_rows = tuple(np.arange(starts[i], starts[i + 1]) for i in range(nc))
        Bm = np.zeros_like(K) if B is None else B
        limited = []
        for j, i in enumerate(cones.contact):
            rows, weight = cones.friction_rows(j)
            nF = [int(cones.normal[j]), *rows]
            limited.append(
                _Limited(
                    index=int(i),
                    normal=int(cones.normal[j]),
                    rows=np.array(rows, dtype=int),
                    weight=np.array(weight),
                    mu=float(cones.mu[j]),
                    K=K[np.ix_(nF, nF)],
                    B=Bm[np.ix_(nF, nF)],
                )
            )
        row_contact = np.repeat(np.arange(nc), [c.rows for c in contacts])
        T = K.shape[0]
        fric_idx = np.full((len(limited), 5), T, dtype=int)
        fric_w = np.zeros((len(limited), 5))
        schur_w = np.zeros((len(limited), 5))
        for j, lc in enumerate(limited):
            fric_idx[j, : lc.rows.size] = lc.rows
            fric_w[j, : lc.rows.size] = lc.weight
            if lc.rows.size:
                schur_w[j, : lc.rows.size] = np.linalg.solve(lc.K[1:, 1:], lc.K[1:, 0])
        return ContactLaw(
            cones=cones,
            t_o=t_o,
            K=K,
            row_contact=row_contact,
            row_sum=(row_contact[None, :] == np.arange(nc)[:, None]).astype(float),
            contact_rows=contact_rows,
            limited=tuple(limited),
            fric_idx=fric_idx,
            fric_w=fric_w,
            schur_w=schur_w,
        )

    def unloaded_normal(self, elastic: Array) -> Array:
        """Per limited contact its elastic normal force with the friction springs unloaded,
        ``el_n − K_nF K_FF⁻¹ el_F`` [N] (the elastic normal force itself when the stiffness
        does not couple them): the contact is apart when it is not positive."""
        ep = np.concatenate((elastic, _ZERO))
        return np.asarray(elastic[self.cones.normal] - (self.schur_w * ep[self.fric_idx]).sum(1))

    def limit(
        self, t: Array, elastic: Array, slip: Array | None, dt: float | None = None
    ) -> tuple[Array, Array, Array | None]:
        r"""The limits of the module docstring on the trial rows ``t`` (``elastic`` their
        elastic part, ``slip`` the offsets, None: zero; ``dt`` [s] the time step the offsets
        are for, None: a static step): the limited rows, the contact states and the new
        offsets (None when no contact slipped or separated).

        A slipping contact's friction rows ``F`` (tangents, torsion, rolling moments) are
        returned onto the limit surface with its anchors moving along the surface's normal
        (:func:`_slip`: Coulomb's maximal dissipation, the spring–damper pair between the
        anchor and the link, :math:`C = K + B/\Delta t`, carrying exactly the limited force,
        the damper on the elastic rate :math:`\dot r - \dot s`); it dissipates. A stiffness
        that couples the normal row to ``F`` moves the normal force with the slip, and the
        limited force lies on the surface at the normal force it ends with (where none would
        be left, the slip unloads the contact). A contact is separated when its normal force
        with the friction springs unloaded, :math:`el_n - K_{nF} K_{FF}^{-1} el_F` (the elastic
        one on a diagonal stiffness), is not positive (in the all-sticking test too); its
        anchors then move so that its friction springs carry nothing, and the same pose stays
        apart. A pressing contact inside its cone whose elastic normal force alone is in
        tension sticks."""
        cn = self.cones
        state = np.zeros(len(self.contact_rows), dtype=np.int8)
        fn, ft2 = cn.squared_parts(t)
        fn_el = self.unloaded_normal(elastic)  # every limited contact has a real normal row
        # the common case first: every contact pressing and inside its limit surface
        inside = (fn_el > 0.0) & (fn > 0.0) & (ft2 <= (ON_LIMIT * cn.mu * fn) ** 2)
        if inside.all():
            return t, state, None
        out = t.copy()
        new = np.zeros_like(t) if slip is None else slip.copy()
        moved = False
        for j in np.nonzero(~inside)[0]:
            c = self.limited[j]
            F = c.rows
            if fn_el[j] <= 0.0:
                out[self.contact_rows[c.index]] = 0.0  # separated: no force at all
                state[c.index] = SEPARATED
                if F.size:  # the friction springs unloaded
                    new[F] += np.linalg.solve(c.K[1:, 1:], elastic[F])
                    moved = True
                continue
            N = float(t[c.normal])
            if not F.size:  # frictionless: pressing, or nothing (no tension: lifting off)
                out[c.normal] = max(N, 0.0)
                if N <= 0.0:
                    state[c.index] = SEPARATED
                continue
            tF = t[F]
            a = float(np.linalg.norm(c.weight * tF))
            if N > 0.0 and a <= ON_LIMIT * c.mu * N:
                continue  # pressing and inside (its elastic normal alone is not): it sticks
            C = c.K if dt is None else c.K + c.B / dt
            limited, normal, ds = _slip(C, c.weight, c.mu, N, tF)
            out[F] = limited
            out[c.normal] = normal
            new[F] += ds
            moved = True
            # lifting off when the limited contact carries nothing (the damper pulled its
            # normal force to zero while it still penetrates): counted as apart, not as a
            # slip (a pure lift-off had read "slipped")
            state[c.index] = SLIP if out[c.normal] > 0.0 else SEPARATED
        return out, state, new if moved else None


def _slip(C: Array, w: Array, mu: float, N: float, tF: Array) -> tuple[Array, float, Array]:
    r"""The return mapping of one slipping contact: its friction rows, normal force and anchor
    move ``(t_F, t_n, Δs_F)`` from the trial ``(t_F^{tr}, N)`` with ``C`` (``K + B/Δt``, rows
    ``[normal, F]``), limit-surface weights ``w`` (``‖diag(w) t_F‖ ≤ μ t_n``).

    The slip follows the limit surface's normal (Coulomb's maximal dissipation: on a circular
    cone the friction force opposes the slip), :math:`\Delta s_F = λ W^2 t_F`, ``W =
    diag(w)``, and the spring–damper carries the rest, :math:`t_F = t_F^{tr} - C_{FF}\Delta
    s_F`, :math:`t_n = N - C_{nF}\Delta s_F` (the normal row is not a slip direction). With
    :math:`S = W C_{FF} W = V Λ V^T`, :math:`u = W t_F = V (I + λΛ)^{-1} b`,
    :math:`b = V^T W t_F^{tr}`, and :math:`t_n = N - λ\, a^T (I + λΛ)^{-1} b`,
    :math:`a = V^T W C_{Fn}`: ``λ ≥ 0`` is the first root of :math:`h(λ) = \|u\| - μ t_n`,
    positive at 0 (outside) and :math:`-μ(N - C_{nF}C_{FF}^{-1}t_F^{tr})` at infinity (with a
    coupling, not monotone: a root is looked for even where that is not negative); without
    one the slip unloads the contact (``t = 0``, :math:`\Delta s_F = C_{FF}^{-1}
    t_F^{tr}`). The slider dissipates :math:`t_F^T\Delta s_F = λ\|u\|^2 \ge 0`. Where
    :math:`C_{FF}W^2` is a multiple of the identity (isotropic friction springs on hard
    fingers) this is the radial scaling :math:`t_F = α t_F^{tr}`; otherwise the radial scaling
    had put the friction force 27° off the slip (tangential stiffnesses 3000 and 1000 N/m)."""
    Cff, Cfn = C[1:, 1:], C[1:, 0]
    g = np.linalg.solve(Cff, tF)  # the full unloading
    lam_s, V = np.linalg.eigh(w[:, None] * Cff * w[None, :])
    b = V.T @ (w * tF)
    a = V.T @ (w * Cfn)
    unloaded = N - float(Cfn @ g)

    # the surface aimed at 1e-13 inside: the next step recomputes this force from the moved
    # anchors, t_o + K (r − s), to ~1e-13 (a coupled stiffness's solve), and a force just
    # outside would read as slipping again at a pose that sticks
    inside = 1.0 - 1e-13

    def h(lam: float) -> float:
        d = 1.0 / (1.0 + lam * lam_s)
        return float(np.linalg.norm(d * b)) - inside * mu * (N - lam * float(a @ (d * b)))

    unit = 1.0 / float(lam_s.max())
    lo, hi = 0.0, None
    if unloaded > 0.0:  # h(∞) < 0: a root above, found by doubling
        hi = unit
        while h(hi) > 0.0:
            hi *= 2.0
    elif np.any(Cfn):
        # a stiffness coupling the normal to the friction rows: h need not be monotone, and a
        # slip that would end unloaded can cross the surface while still pressing (the first
        # crossing is the answer); looked for over twelve decades of λ
        for x in unit * np.logspace(-6, 6, 49):
            if h(x) <= 0.0:
                hi = float(x)
                break
            lo = float(x)
    if hi is None:  # the slip unloads the contact
        return np.zeros_like(tF), 0.0, g
    lam = float(brentq(h, lo, hi, xtol=1e-15 * hi, rtol=4 * np.finfo(float).eps))
    for _ in range(16):  # on or just inside the surface, as returned, so the pose then sticks
        d = 1.0 / (1.0 + lam * lam_s)
        limited = V @ (d * b) / w  # t_F = W⁻¹ u
        # the anchor move from the spring–damper's own balance (a solve, as the pose's next
        # evaluation multiplies it back): t_F^tr − C_FF Δs = t_F to rounding
        ds = np.linalg.solve(Cff, tF - limited)
        normal = max(N - float(Cfn @ ds), 0.0)
        if float(np.linalg.norm(w * limited)) <= inside * mu * normal:
            break
        lam *= 1.0 + 16 * np.finfo(float).eps
    return limited, normal, ds


__all__ = ["SEPARATED", "SLIP", "STICK", "ContactForces", "ContactLaw"]
