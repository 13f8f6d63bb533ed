r"""The paper's linearized grasp model (eq. 1).

State :math:`x = [\delta q\ (n_v),\ \delta u\ (d),\ \dot q\ (n_v),\ \dot u\ (d)]`, inputs
:math:`\tau` (joint torques [N·m or N], departure from :math:`J^T t_o`) and :math:`w` (object
wrench [N, N·m] in object-frame axes at the object origin). With
:math:`S = [J\ \ -G^T]` and :math:`M = \mathrm{diag}(M_h, M_o)`:

.. math::
    A = \begin{bmatrix} 0 & I \\ -M^{-1} S^T K S & -M^{-1} S^T B S \end{bmatrix},\quad
    B_\tau = \begin{bmatrix} 0 \\ 0 \\ M_h^{-1} \\ 0\end{bmatrix},\quad
    B_w = \begin{bmatrix} 0 \\ 0 \\ 0 \\ M_o^{-1}\end{bmatrix},\quad
    C_t = [KJ\ \ -KG^T\ \ BJ\ \ -BG^T].

Contact forces :math:`t = C_t x` are the forces the links exert on the object, in contact-frame
axes [N, N·m].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from geograsp._arrays import norm2, semidefinite, symmetric
from geograsp.analysis.design_coordinates import DesignCoordinates, design_coordinates
from geograsp.errors import InputError, described, kind_of, positive_number

Array = np.ndarray


def _mat(M: object, name: str, shape: tuple[int, int]) -> Array:
    raw = np.asarray(M)
    if raw.dtype.kind not in "biuf":  # complex would be cast to its real part, text fails
        raise InputError(name, described(f"an array of {raw.dtype}"), "a real matrix")
    a = raw.astype(float)
    if a.ndim != 2 or a.shape != shape:
        raise InputError(f"{name}.shape", a.shape, f"{shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(name, described("a matrix with NaN or inf"), "finite entries")
    a = a.copy()
    a.setflags(write=False)
    return a


class GraspDimensions:
    """``nv``, ``d`` and ``t`` read off the shapes of ``J`` (t × nv) and ``G`` (d × t); shared by
    every result that holds the grasp matrices."""

    J: Array
    G: Array

    @property
    def nv(self) -> int:
        """Number of robot velocity coordinates."""
        return int(self.J.shape[1])

    @property
    def d(self) -> int:
        """Object dofs: 6 in space, 3 in a plane."""
        return int(self.G.shape[0])

    @property
    def t(self) -> int:
        """Number of contact-force components."""
        return int(self.J.shape[0])


def _positive_definite(M: Array) -> bool:
    """A symmetric ``M`` is positive definite iff its Cholesky factorization exists (a fifth of
    the cost of its eigenvalues)."""
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return False
    return True


@dataclass(frozen=True)
class LinearModel(GraspDimensions):
    """Linearized grasp dynamics ``ẋ = A x + B_tau τ + B_w w``, ``t = C_t x``.

    Attributes:
        J: t × nv hand Jacobian (contact-frame rows, [m/rad] or [1]).
        G: d × t grasp matrix (object-frame axes at the object origin).
        K: t × t contact stiffness [N/m, N·m/rad], symmetric positive definite.
        B: t × t contact damping [N·s/m], symmetric positive semidefinite.
        Mh: nv × nv robot inertia at q0 [kg, kg·m²].
        Mo: d × d object spatial inertia at the object origin.
        A, B_tau, B_w, C_t: the matrices of eq. (1) and of the contact-force output.
        K_geo: optional (nv+d) × (nv+d) geometric stiffness added to ``Sᵀ K S`` (zero when
            the paper's simplification is used).
        K_q, D_q: nv × nv stiffness and damping of the robot coordinates themselves (passive
            joints' springs; zero by default).
        B_in: nv × m where the m actuators act among the robot coordinates (``I`` by default:
            every coordinate actuated); ``B_tau = [0; 0; Mh⁻¹ B_in; 0]``.
        prismatic: nv booleans, the robot coordinates that are lengths [m] (the others
            angles [rad]); None: unknown, all taken as angles. The rank decisions use it to be
            the same in every unit system (:class:`geograsp.analysis.ranks.UnitScales`).
        length: the grasp's length ``ℓ`` [m] weighing moments against forces (a scene's
            model states the contacts' RMS distance from the object origin); None: read off
            ``G`` and ``J``.
        contact_rows: the force rows of each contact in order (summing to t): the blocks of
            the stiffness repair (:attr:`blocks`); None: unknown, one block a row.

    With an actuation (:mod:`geograsp.model.actuation`) the robot coordinates are the model
    coordinates ``ξ = [z; q_p]`` (actuators, then passive joints), ``J`` and ``Mh`` the
    joints' ones mapped by ``T`` (``J T``, ``Tᵀ Mh T``).
    """

    J: Array
    G: Array
    K: Array
    B: Array
    Mh: Array
    Mo: Array
    A: Array = field(repr=False)
    B_tau: Array = field(repr=False)
    B_w: Array = field(repr=False)
    C_t: Array = field(repr=False)
    K_geo: Array = field(repr=False)
    K_q: Array | None = field(default=None, repr=False)
    D_q: Array | None = field(default=None, repr=False)
    B_in: Array | None = field(default=None, repr=False)
    prismatic: Array | None = field(default=None, repr=False)
    length: float | None = field(default=None, repr=False)
    contact_rows: tuple[int, ...] | None = field(default=None, repr=False)

    def __repr__(self) -> str:  # the sizes; the fields hold the matrices
        geo = "with" if np.any(self.K_geo) else "without"
        return (
            f"LinearModel(n = {self.n} states: {self.nv} robot coordinates, d {self.d}; t "
            f"{self.t} contact rows; {self.actuators} actuators; {geo} geometric stiffness)"
        )

    @property
    def blocks(self) -> list[int]:
        """The rows of each contact (:attr:`contact_rows`), or one block a row when unknown."""
        return list(self.contact_rows) if self.contact_rows else [1] * self.t

    @cached_property
    def fingerprint(self) -> str:
        """A digest of ``A``, ``B_τ`` and ``C_t``: an analysis records the model it was made
        of, so that a design on another one (say the geometric linearization) is refused."""
        import hashlib

        h = hashlib.blake2b(digest_size=12)
        for M in (self.A, self.B_tau, self.C_t):
            h.update(np.ascontiguousarray(M).tobytes())
        return h.hexdigest()

    @property
    def actuators(self) -> int:
        """Number of inputs ``m`` (columns of ``B_tau``)."""
        return int(self.B_tau.shape[1])

    @property
    def fully_actuated(self) -> bool:
        """Every robot coordinate has its own input and no spring or damper of its own (the
        paper's setting, which Theorem 1 assumes; coupled joints reduced to their actuator
        coordinates are)."""
        square = self.B_in is None or (
            self.B_in.shape[0] == self.B_in.shape[1]
            and bool(np.array_equal(self.B_in, np.eye(self.nv)))
        )
        springs = any(M is not None and np.any(M) for M in (self.K_q, self.D_q))
        return square and not springs

    @cached_property
    def J_reach(self) -> Array:
        r"""t × m: contact displacement per actuator displacement with the passive coordinates
        and the object at equilibrium (``J`` itself when fully actuated). The reachable internal
        forces are ``im(P_NG K J_reach)``.

        With ``S = [J B_in, J B_p, −Gᵀ]`` over ``[z, q_p, u]`` and ``H = Sᵀ K S + diag(0, K_p,
        0)``, the free coordinates settle at ``f = −H_ff⁺ H_fa z`` (a null direction of
        ``H_ff`` deforms no contact), so ``J_reach = J (B_in + B_p X_p)`` with ``X_p`` the
        passive rows of ``−H_ff⁺ H_fa``."""
        if self.B_in is None or self.B_in.shape[1] == self.nv:
            return self.J
        nv = self.nv
        Bi = self.B_in
        Bp = _complement_columns(Bi)
        Sa, Sp = self.J @ Bi, self.J @ Bp
        Sf = np.hstack([Sp, -self.G.T])
        Kp = Bp.T @ (self.K_q if self.K_q is not None else np.zeros((nv, nv))) @ Bp
        Hff = Sf.T @ self.K @ Sf
        Hff[: Kp.shape[0], : Kp.shape[0]] += Kp
        Hfa = Sf.T @ self.K @ Sa
        X = -np.linalg.lstsq(Hff, Hfa, rcond=None)[0]
        return np.asarray(Sa + Sp @ X[: Bp.shape[1]])

    @property
    def n(self) -> int:
        """State dimension ``2 (nv + d)``."""
        return 2 * (self.nv + self.d)

    def slices(self) -> dict[str, slice]:
        """Slices of the state vector: ``dq``, ``du``, ``qdot``, ``udot``."""
        nv, d = self.nv, self.d
        return {
            "dq": slice(0, nv),
            "du": slice(nv, nv + d),
            "qdot": slice(nv + d, 2 * nv + d),
            "udot": slice(2 * nv + d, 2 * (nv + d)),
        }

    @cached_property
    def design(self) -> DesignCoordinates:
        """Unit-free coordinates in which the V* test and the synthesis work
        (:class:`DesignCoordinates`; computed once)."""
        return design_coordinates(self)

    @cached_property
    def norm_A(self) -> float:
        """``‖A‖₂`` [1/s]: the scale of the stability and invariance tests (computed once: the
        analysis and the synthesis of a grasp each need it)."""
        return float(norm2(self.A))

    @property
    def S(self) -> Array:
        """``[J  −Gᵀ]`` (t × (nv + d))."""
        return np.hstack([self.J, -self.G.T])

    @classmethod
    def from_matrices(
        cls,
        J: object,
        G: object,
        K: object,
        B: object,
        Mh: object,
        Mo: object,
        K_geo: object | None = None,
        K_q: object | None = None,
        D_q: object | None = None,
        B_in: object | None = None,
        prismatic: object | None = None,
        length: float | None = None,
        contact_rows: Sequence[int] | None = None,
    ) -> LinearModel:
        """Build eq. (1) from the grasp matrices (shapes checked, K symmetric positive definite);
        ``K_q``, ``D_q``, ``B_in``: the robot coordinates' own springs and dampers and where the
        actuators act (see the class docstring; None: the paper's fully actuated robot).

        Raises:
            InputError: a shape mismatch, non-finite entries, or K not SPD.
        """
        Ja = np.asarray(J)
        if Ja.ndim != 2:
            raise InputError("J", described(f"an array of shape {Ja.shape}"), "a t × nv matrix")
        t, nv = Ja.shape
        Ga = np.asarray(G, dtype=float)
        if Ga.ndim != 2 or Ga.shape[1] != t:
            raise InputError("G.shape", Ga.shape, f"(d, {t})")
        d = Ga.shape[0]
        Jm = _mat(Ja, "J", (t, nv))
        Gm = _mat(Ga, "G", (d, t))
        Km = _mat(K, "K", (t, t))
        Bm = _mat(B, "B", (t, t))
        Mhm = _mat(Mh, "Mh", (nv, nv))
        Mom = _mat(Mo, "Mo", (d, d))
        # values that overflow in these products are reported below, not warned about
        with np.errstate(over="ignore", invalid="ignore"):
            for name, M in (("K", Km), ("B", Bm), ("Mh", Mhm), ("Mo", Mom)):
                if not symmetric(M):
                    raise InputError(
                        name, described("a non-symmetric matrix"), "a symmetric matrix"
                    )
            for name, M in (("K", Km), ("Mh", Mhm), ("Mo", Mom)):
                if M.size and not _positive_definite((M + M.T) / 2):
                    raise InputError(
                        name,
                        described(
                            f"a matrix with smallest eigenvalue {np.min(np.linalg.eigvalsh(M)):.3g}"
                        ),
                        "a positive definite matrix",
                    )
            ev = np.linalg.eigvalsh((Bm + Bm.T) / 2) if Bm.size else np.zeros(0)
            if not semidefinite(ev):
                raise InputError(
                    "B", described(f"a matrix with smallest eigenvalue {ev.min():.3g}"),
                    "a symmetric positive semidefinite damping (dissipating)",
                )  # fmt: skip
            m = nv + d
            Kg = np.zeros((m, m)) if K_geo is None else _mat(K_geo, "K_geo", (m, m))
            Kq = None if K_q is None else _mat(K_q, "K_q", (nv, nv))
            Dq = None if D_q is None else _mat(D_q, "D_q", (nv, nv))
            Bin = None
            if B_in is not None:
                Ba = np.asarray(B_in, dtype=float)
                Bin = _mat(Ba, "B_in", (nv, Ba.shape[1] if Ba.ndim == 2 else 0))
            S = np.hstack([Jm, -Gm.T])
            # M = diag(Mh, Mo): invert the blocks (assembled by slicing: np.block costs more than
            # the products at these sizes)
            Mhi, Moi = np.linalg.inv(Mhm), np.linalg.inv(Mom)
            A = np.zeros((2 * m, 2 * m))
            A[:m, m:] = np.eye(m)
            SK, SB = S.T @ Km @ S + Kg, S.T @ Bm @ S
            if Kq is not None:
                SK[:nv, :nv] += Kq
            if Dq is not None:
                SB[:nv, :nv] += Dq
            A[m : m + nv, :m] = -Mhi @ SK[:nv]
            A[m + nv :, :m] = -Moi @ SK[nv:]
            A[m : m + nv, m:] = -Mhi @ SB[:nv]
            A[m + nv :, m:] = -Moi @ SB[nv:]
            B_tau = np.zeros((2 * m, nv if Bin is None else Bin.shape[1]))
            B_tau[m : m + nv] = Mhi if Bin is None else Mhi @ Bin
            B_w = np.zeros((2 * m, d))
            B_w[m + nv :] = Moi
            C_t = np.hstack([Km @ Jm, -Km @ Gm.T, Bm @ Jm, -Bm @ Gm.T])
        arrays = {"A": A, "B_tau": B_tau, "B_w": B_w, "C_t": C_t, "K_geo": Kg}
        overflowed = [k for k, a in arrays.items() if not np.all(np.isfinite(a))]
        if overflowed:  # finite inputs whose products are not (a stiffness of 1e308, say)
            biggest = ", ".join(
                f"max |{k}| {np.abs(M).max():.3g}" for k, M in (("K", Km), ("B", Bm)) if M.size
            )
            raise InputError(
                "linear model",
                described(f"non-finite {', '.join(overflowed)} ({biggest})"),
                "stiffness, damping and masses whose products with J and G stay finite",
            )
        for a in arrays.values():
            a.setflags(write=False)
        pri = None if prismatic is None else np.asarray(prismatic, dtype=bool)
        if pri is not None and pri.shape not in ((nv,), (1, nv), (nv, 1)):
            shape = described(f"an array of shape {pri.shape}")
            raise InputError("prismatic", shape, f"{nv} booleans")
        pri = None if pri is None else pri.reshape(nv)
        if length is not None:
            length = positive_number(length, "length", "a positive grasp length [m], or None")
        rows = None
        if contact_rows is not None:
            rows = tuple(checked_rows(contact_rows, t, "contact_rows"))
        return cls(
            J=Jm, G=Gm, K=Km, B=Bm, Mh=Mhm, Mo=Mom, **arrays, K_q=Kq, D_q=Dq, B_in=Bin,
            prismatic=pri, length=length, contact_rows=rows,
        )  # fmt: skip

    def with_contacts(self, K: object, B: object) -> LinearModel:
        """The same robot, object and actuation with contact stiffness ``K`` and damping ``B``
        (the stiffness repair)."""
        return self._rebuilt(K, B, self.K_geo)

    def with_geometric(self, K_geo: object) -> LinearModel:
        """The same model with the geometric-stiffness terms ``K_geo``."""
        return self._rebuilt(self.K, self.B, K_geo)

    def _rebuilt(self, K: object, B: object, K_geo: object) -> LinearModel:
        return LinearModel.from_matrices(
            self.J, self.G, K, B, self.Mh, self.Mo, K_geo, self.K_q, self.D_q, self.B_in,
            self.prismatic, self.length, self.contact_rows,
        )  # fmt: skip


def checked_rows(rows: object, t: int, field: str) -> list[int]:
    """``rows`` (force rows per contact) as a list when they are positive whole numbers
    summing to ``t``, else :class:`InputError` naming ``field``."""
    import numbers

    expected = f"positive row counts summing to t = {t}"
    if not isinstance(rows, list | tuple | np.ndarray):
        shown = rows if isinstance(rows, str) else kind_of(rows)
        raise InputError(field, shown, expected)
    items = list(rows)
    whole = all(isinstance(r, numbers.Integral) and not isinstance(r, bool) for r in items)
    if not whole or min(items, default=0) < 1 or sum(items) != t:
        raise InputError(field, items, expected)
    return [int(r) for r in items]


def _complement_columns(Bi: Array) -> Array:
    """The unit columns of the robot coordinates ``B_in`` (a selection) does not act on."""
    nv = Bi.shape[0]
    acted = np.abs(Bi).sum(axis=1) > 0
    return np.eye(nv)[:, ~acted]


__all__ = ["DesignCoordinates", "GraspDimensions", "LinearModel", "design_coordinates"]
