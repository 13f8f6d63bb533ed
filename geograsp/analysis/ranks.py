"""The grasp's rank decisions, made once (one SVD of J, one of G, the principal angles between im J
and im G^T), the five-way classification they give, and the rigid-body motions of eq. (4)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from geograsp import subspace as ss
from geograsp._arrays import norm2
from geograsp._arrays import svd as _svd

Array = np.ndarray


def _nrm(M: Array) -> float:
    """``‖M‖₂`` floored away from zero, for relative residuals."""
    return max(float(norm2(M)), 1e-300)


H_TOL: float = 1e-7
"""Default tolerance on the H1 margin and the H2 residual (relative quantities)."""


@dataclass(frozen=True)
class Classification:
    """The five structural classes of a grasp (Prattichizzo–Bicchi) with their dimensions."""

    dim_ker_J: int
    dim_ker_GT: int
    dim_ker_G: int
    dim_ker_JT: int
    dim_ker_JT_cap_ker_G: int

    @property
    def redundant(self) -> bool:
        """``ker J ≠ 0``: joint motions that move no contact point."""
        return self.dim_ker_J > 0

    @property
    def indeterminate(self) -> bool:
        """``ker Gᵀ ≠ 0``: object motions that move no contact point."""
        return self.dim_ker_GT > 0

    @property
    def graspable(self) -> bool:
        """``ker G ≠ 0``: internal (self-balanced) contact forces exist."""
        return self.dim_ker_G > 0

    @property
    def defective(self) -> bool:
        """``ker Jᵀ ≠ 0``: contact forces that no joint torque can command."""
        return self.dim_ker_JT > 0

    @property
    def hyperstatic(self) -> bool:
        """``ker Jᵀ ∩ ker G ≠ 0``: internal forces that the joints cannot control."""
        return self.dim_ker_JT_cap_ker_G > 0


@dataclass(frozen=True)
class UnitScales:
    r"""Diagonal scalings that put each operator of the grasp in one unit, so that its rank
    decisions do not depend on the units: :math:`\tilde J = {\rm diag}(c)\, J\, {\rm
    diag}(q)` [m] and :math:`\tilde G = {\rm diag}(o)^{-1} G\, {\rm diag}(c)` [1], with
    ``c`` = 1 on the contact rows that are forces and ``ℓ`` on those that are moments (their
    twists in rad become m), ``q`` = 1 on revolute robot coordinates and ``ℓ`` on prismatic
    ones, ``o`` = 1 on object translations and ``ℓ`` on rotations; forces map as ``f̃ = f / c``
    (the power ``f̃ᵀ δ̃ = fᵀ δ`` is kept). ``ℓ`` [m] is the grasp's own length: the model's
    stated one (:attr:`~geograsp.analysis.linear.LinearModel.length`, the contacts' RMS
    distance from the object origin), else the largest moment arm read off ``G`` or ``J`` (a
    force row's about the object origin, a revolute joint's about a contact; the larger, so
    that forces through the origin, whose arms are rounding noise, do not set it). A change of
    units multiplies ``J̃`` by one factor and leaves ``G̃`` as it is, so relative rank
    decisions, principal angles and the H1 margin are the same in every unit system; on ``J``
    and ``G`` as they
    are, a soft-finger grasp (torsion rows in rad beside force rows in m) had an ambiguous rank
    of J in km and µm, and the paper's robot (a prismatic joint) in µm. No stiffness or mass
    enters: weighing by them spread the singular values of a grasp with stiffnesses over seven
    decades into the ambiguity band."""

    c: Array
    q: Array
    o: Array
    length: float
    q_in: Array | None = None

    @staticmethod
    def of(
        J: Array,
        G: Array,
        prismatic: Array | None,
        B_in: Array | None = None,
        length: float | None = None,
    ) -> UnitScales:
        """The scalings of a model (``prismatic``: the robot coordinates that are lengths;
        None: all taken as angles, ``q = 1``; ``B_in``: where the actuators act, for ``q_in``,
        the scale of each actuator: that of the coordinates it drives; ``length``: ``ℓ`` [m]
        when the model states it)."""
        d = G.shape[0]
        n_tr = 3 if d == 6 else min(2, d)
        # a moment row's column has no force part: to rounding of the force rows' own size
        # (each a unit direction), not exactly (1e-16 of |G| there, as a rotated frame or a
        # user's own G carries, had turned the scaling off and a grasp in µm 'ambiguous')
        f_part = np.linalg.norm(G[:n_tr], axis=0)
        top = float(f_part.max(initial=0.0))
        moment = (f_part <= 1e-9 * top) & np.any(G[n_tr:] != 0, axis=0)
        ell = length if length is not None else 0.0
        if not (np.isfinite(ell) and ell > 0):
            revolute = np.ones(J.shape[1], dtype=bool) if prismatic is None else ~prismatic
            arms = [np.abs(G[n_tr:, ~moment]), np.abs(J[np.ix_(~moment, revolute)])]
            ell = max(float(a.max(initial=0.0)) for a in arms)
        if not (np.isfinite(ell) and ell > 0):  # no length in the grasp at all
            ell = 1.0
        q = np.ones(J.shape[1]) if prismatic is None else np.where(prismatic, ell, 1.0)
        o = np.where(np.arange(d) < n_tr, 1.0, ell)
        q_in = None
        if B_in is not None:  # an actuator's scale: that of the coordinates it drives
            q_in = np.where(B_in != 0, q[:, None], 0.0).max(axis=0, initial=0.0)
            q_in[q_in == 0] = 1.0
        return UnitScales(np.where(moment, ell, 1.0), q, o, ell, q_in)

    @staticmethod
    def unit(t: int, nv: int, d: int) -> UnitScales:
        """No scaling: the operators as they are."""
        return UnitScales(np.ones(t), np.ones(nv), np.ones(d), 1.0)

    def weigh(self, J: Array, G: Array) -> tuple[Array, Array]:
        """``(J̃, G̃)``."""
        return self.c[:, None] * J * self.q[None, :], G * self.c[None, :] / self.o[:, None]

    def reach(self, J_reach: Array) -> Array:
        """The actuators' reach scaled like ``J``: ``diag(c) J_reach diag(q_in)``."""
        q_in = np.ones(J_reach.shape[1]) if self.q_in is None else self.q_in
        return np.asarray(self.c[:, None] * J_reach * q_in[None, :])

    def motions(self, V: Array, robot: bool) -> Array:
        """Weighted robot (``robot``) or object motions back to the model's: ``q ∘ q̃``,
        ``ũ / o``."""
        return self.q[:, None] * V if robot else V / self.o[:, None]


def _scaled(d: Array, V: Array) -> Array:
    """An orthonormal basis of ``im diag(d) V`` (``V`` orthonormal; itself when ``d = 1``)."""
    if not V.shape[1] or np.all(d == 1.0):
        return V.copy()
    return np.asarray(np.linalg.qr(d[:, None] * V)[0])


@dataclass(frozen=True)
class Kernels:
    """The grasp's rank decisions, made once: one full SVD of ``J`` and one of ``G``, and the
    principal angles between ``im J`` and ``im Gᵀ``. Every dimension and basis of the analysis
    is derived from these, so one grasp has one rank per operator (the classification, H1, the
    internal forces and the rigid-body motions cannot disagree).

    Attributes:
        J, JT, G, GT: orthonormal bases of ``ker J``, ``ker Jᵀ``, ``ker G``, ``ker Gᵀ``.
        im_J: t × rank J orthonormal basis of ``im J``; ``row_J`` (nv × rank J) and
            ``sigma_J`` the rest of J's SVD (``J⁺ = row_J diag(1/σ) im_Jᵀ``).
        im_GT: t × rank G orthonormal basis of ``im Gᵀ`` (G's right singular vectors).
        im_G: d × rank G left singular vectors of G; ``sigma_G`` its singular values (all).
        rank_J, rank_G: the two rank decisions (threshold ``rtol·σ_max``).
        shared: the decision on the sines of the principal angles between ``im J`` and
            ``im Gᵀ`` (threshold ``rtol``; the sines are scale-free): its rank is
            ``rank G − dim(im J ∩ im Gᵀ)``.
        shared_basis: rank G × c orthonormal coordinates, in ``im_GT``, of ``im J ∩ im Gᵀ``.
        metric: the scalings the decisions were made in (None: ``J`` and ``G`` as they are).
            With them, ``J``, ``JT``, ``G``, ``GT`` are orthonormal bases in the model's own
            coordinates and every other field is of the weighted operators ``J̃``, ``G̃``
            (:class:`UnitScales`); ``G_scaled`` is the basis of ker G̃ itself (forces ``f/c``).
    """

    J: Array
    JT: Array
    G: Array
    GT: Array
    im_J: Array
    row_J: Array
    sigma_J: Array
    im_GT: Array
    im_G: Array
    sigma_G: Array
    rank_J: ss.RankDecision
    rank_G: ss.RankDecision
    shared: ss.RankDecision
    shared_basis: Array
    metric: UnitScales | None = None
    G_scaled: Array | None = None

    @property
    def dim_shared(self) -> int:
        """``dim(im J ∩ im Gᵀ)``: the coordinated rigid-body motions."""
        return int(self.shared_basis.shape[1])


def _svd_decided(M: Array, rtol: float, name: str) -> tuple[Array, Array, Array, ss.RankDecision]:
    rows, cols = M.shape
    if M.size == 0:
        return np.eye(rows), np.zeros(0), np.eye(cols), ss.decide_rank(np.zeros(0), 0.0, rtol, name)
    U, s, Vt = _svd(M, full_matrices=True)
    return U, s, Vt, ss.decide_rank(s, float(s[0]), rtol, name)


def kernels(J: Array, G: Array, rtol: float = ss.RTOL, metric: UnitScales | None = None) -> Kernels:
    """The grasp's rank decisions and the bases derived from them (see :class:`Kernels`),
    made in ``metric`` when given (:class:`UnitScales`: the same in every unit system).

    Raises:
        NumericalError: a rank of J or G, or the dimension of ``im J ∩ im Gᵀ``, is ambiguous at
            this conditioning (:func:`geograsp.subspace.decide_rank`).
    """
    if metric is not None:
        k = kernels(*metric.weigh(J, G), rtol)
        return replace(
            k,
            J=_scaled(metric.q, k.J),
            JT=_scaled(metric.c, k.JT),
            G=_scaled(metric.c, k.G),
            GT=_scaled(1.0 / metric.o, k.GT),
            metric=metric,
            G_scaled=k.G,
        )
    UJ, sJ, VJt, dJ = _svd_decided(J, rtol, "J")
    UG, sG, VGt, dG = _svd_decided(G, rtol, "G")
    rJ, rG = dJ.rank, dG.rank
    im_J, im_GT = UJ[:, :rJ], VGt[:rG].T
    t = J.shape[0]
    if rG and rJ < t:
        # sines of the principal angles between im Gᵀ and im J: σ((I − P_J) V_G)
        _, ssh, Vsht = _svd(im_GT - im_J @ (im_J.T @ im_GT), full_matrices=True)
        shared = ss.decide_rank(ssh, 1.0, rtol, "(I − P_J) Gᵀ (the angles between im J and im Gᵀ)")
        shared_basis = Vsht[shared.rank :].T.copy()
    else:
        # im J is the whole force space (or im Gᵀ = 0): im J ∩ im Gᵀ = im Gᵀ
        shared = ss.RankDecision("(I − P_J) Gᵀ", 0, rtol, 1.0, float("inf"), 0.0)
        shared_basis = np.eye(rG)
    return Kernels(
        J=VJt[rJ:].T.copy(),
        JT=UJ[:, rJ:].copy(),
        G=VGt[rG:].T.copy(),
        GT=UG[:, rG:].copy(),
        im_J=im_J.copy(),
        row_J=VJt[:rJ].T.copy(),
        sigma_J=sJ,
        im_GT=im_GT.copy(),
        im_G=UG[:, :rG].copy(),
        sigma_G=sG,
        rank_J=dJ,
        rank_G=dG,
        shared=shared,
        shared_basis=shared_basis,
    )


def classify(
    J: Array, G: Array, rtol: float = ss.RTOL, ker: Kernels | None = None
) -> Classification:
    """Dimensions of ``ker J``, ``ker Gᵀ``, ``ker G``, ``ker Jᵀ`` and ``ker Jᵀ ∩ ker G``
    (``ker``: the kernels when already computed).

    ``ker Jᵀ ∩ ker G = (im J + im Gᵀ)^⊥``, so its dimension is ``t − rank J − rank G +
    dim(im J ∩ im Gᵀ)``: the same three decisions as the rest of the analysis."""
    k = ker if ker is not None else kernels(J, G, rtol)
    t = J.shape[0]
    return Classification(
        dim_ker_J=k.J.shape[1],
        dim_ker_GT=k.GT.shape[1],
        dim_ker_G=k.G.shape[1],
        dim_ker_JT=k.JT.shape[1],
        dim_ker_JT_cap_ker_G=t - k.rank_J.rank - k.rank_G.rank + k.dim_shared,
    )


@dataclass(frozen=True)
class RigidBody:
    """Rigid-body motions ``Γ = ker [J  −Gᵀ]`` split as in eq. (4).

    Attributes:
        Gamma_r: nv × r basis of ker J (redundant joint motions).
        Gamma_qc: nv × k joint part of the coordinated motions (``J Γ_qc = Gᵀ Γ_uc``).
        Gamma_uc: d × k orthonormal basis of the object part of the coordinated motions.
        Gamma_i: d × i basis of ker Gᵀ (indeterminate object motions).
        E_uc: d × n output matrix of eq. (5), ``Γ_uc^P [0 I 0 0]``, when a state size is known.
    """

    Gamma_r: Array
    Gamma_qc: Array
    Gamma_uc: Array
    Gamma_i: Array
    E_uc: Array | None

    @property
    def dim_coordinated(self) -> int:
        """``dim im Γ_uc``."""
        return int(self.Gamma_uc.shape[1])

    def residual(self, J: Array, G: Array) -> float:
        """``‖J Γ_qc − Gᵀ Γ_uc‖₂`` relative to ``‖[J −Gᵀ]‖₂`` (≈ 0)."""
        if self.Gamma_uc.shape[1] == 0:
            return 0.0
        S = np.hstack([J, -G.T])
        return float(norm2(J @ self.Gamma_qc - G.T @ self.Gamma_uc) / _nrm(S))


def rigid_body(
    J: Array,
    G: Array,
    nv_offset: int | None = None,
    rtol: float = ss.RTOL,
    ker: Kernels | None = None,
    Mo: Array | None = None,
) -> RigidBody:
    r"""Rigid-body motions of eq. (4) and the rigid-body output ``E_uc`` of eq. (5).

    The object part of the coordinated motions is :math:`\operatorname{im}\Gamma_{uc} =
    \{\delta u \in \operatorname{im} G : G^T\delta u \in \operatorname{im} J\}` (modulo
    ``ker Gᵀ``, see below): with
    :math:`G = U_G \Sigma V_G^T` (rank part) and ``b`` a basis of the vectors of ``im Gᵀ`` that
    lie in ``im J`` (principal angles with zero sine, :class:`Kernels`),
    :math:`\Gamma_{uc} = \operatorname{orth}(U_G \Sigma^{-1} b)` and
    :math:`\Gamma_{qc} = J^+ G^T \Gamma_{uc}`. So ``dim Γ_uc = dim(im J ∩ im Gᵀ) ≤ rank J`` and
    ``dim Γ = dim ker J + dim ker Gᵀ + dim Γ_uc`` hold by construction.

    Where ``ker Gᵀ ≠ 0`` (H1 fails) the object part is defined only modulo the indeterminate
    motions ``ker Gᵀ``, which move no contact. With ``Mo`` (the object's inertia) the
    representative is the one ``Mo``-orthogonal to them (doing no kinetic-energy work
    against them), the same subspace in every unit system; without it, the Euclidean one in
    ``im G`` (the paper's choice, the same for ``Mo = I``). The Euclidean choice mixes metres
    and radians: a planar grasp of one two-row contact had H2 hold in metres (residual 1e-16)
    and fail in millimetres (0.5).

    ``nv_offset`` (the robot's nv) sets the state layout for ``E_uc``; by default ``J``'s width.
    ``ker``: the grasp's kernels when already computed.
    """
    k = ker if ker is not None else kernels(J, G, rtol)
    nv = J.shape[1]
    d = G.shape[0]
    c = k.dim_shared
    if c:
        rG = k.rank_G.rank
        Guc, _ = np.linalg.qr(k.im_G @ (k.shared_basis / k.sigma_G[:rG, None]))
        # J⁺ Gᵀ Γ_uc through J's own decided rank (lstsq would decide it again)
        rJ = k.rank_J.rank
        m = k.metric
        GTw = G.T if m is None else m.weigh(J, G)[1].T  # G̃ᵀ
        Gqc = k.row_J @ ((k.im_J.T @ (GTw @ Guc)) / k.sigma_J[:rJ, None])
        if m is not None:  # the weighted motions back: Γ̃_uc / o and q ∘ Γ̃_qc
            Guc, Gqc = m.motions(Guc, robot=False), m.motions(Gqc, robot=True)
        if m is not None or (Mo is not None and k.GT.shape[1]):
            # the object part taken modulo the indeterminate motions ker Gᵀ (which move no
            # contact), Mo-orthogonal to them: with Γ_uc = (I − Π) Γ R⁻¹ (Π the projection
            # onto ker Gᵀ) and Γ_qc R⁻¹, J Γ_qc = Gᵀ Γ_uc still holds
            Guc, R = np.linalg.qr(_off_indeterminate(Guc, k.GT, Mo))
            Gqc = np.linalg.solve(R.T, Gqc.T).T
    else:
        Guc, Gqc = np.zeros((d, 0)), np.zeros((nv, 0))
    nvo = nv if nv_offset is None else nv_offset
    n = 2 * (nvo + d)
    E = np.zeros((d, n))
    E[:, nvo : nvo + d] = Guc @ Guc.T
    return RigidBody(Gamma_r=k.J, Gamma_qc=Gqc, Gamma_uc=Guc, Gamma_i=k.GT, E_uc=E)


def _off_indeterminate(V: Array, GT: Array, Mo: Array | None) -> Array:
    """``V`` less its part along ``ker Gᵀ`` (``GT`` orthonormal): the ``Mo``-orthogonal
    projection ``V − Γ_i (Γ_iᵀ Mo Γ_i)⁻¹ Γ_iᵀ Mo V`` (the Euclidean one without ``Mo``);
    ``J Γ_qc = Gᵀ Γ_uc`` is untouched, since ``Gᵀ Γ_i = 0``."""
    if not GT.shape[1]:
        return V
    if Mo is None:
        return V - GT @ (GT.T @ V)
    MG = Mo @ GT
    return V - GT @ np.linalg.solve(GT.T @ MG, MG.T @ V)
