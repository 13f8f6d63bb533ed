r"""How a robot's joints are driven: URDF mimic joints, synergy (tendon, linkage) matrices and
passive joints, as one linear map from the model's coordinates to the joints.

The robot's joint displacements are :math:`\delta q = T\,\delta\xi` with model coordinates
:math:`\xi = [z;\ q_p]`: ``m`` actuator coordinates ``z`` then the passive joints ``q_p``.

* An independent joint that is neither passive nor in a synergy is its own actuator (a column
  ``e_j``). A URDF ``<mimic joint="L" multiplier="k" offset="c"/>`` joint follows its leader
  kinematically (``q_f = k q_L + c``, held exactly): its row of ``T`` is ``k`` times the
  leader's (chains are composed, loops refused).
* ``synergies``: a matrix ``S`` (its joints × actuators) couples joints to actuators, the
  postural synergies of the grasping literature (``δq = S δz``, rigid); each column is one
  actuator.
* ``passive``: joints no actuator drives, with a stated stiffness ``K_p`` [N·m/rad or N/m]
  and damping ``D_p`` (their rest position is the one that holds the preload at ``q0``).

The actuators' generalized forces ``u`` (m) do virtual work ``uᵀ δz``; in joint torques any
``τ`` with ``Tᵀ τ = [u; 0]``. The default, with no mimic joint and no ``robot.actuation``, is
``T = I`` (one actuator a joint), and every result is the same as without this module.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.errors import SceneError, described

Array = np.ndarray


@dataclass(frozen=True)
class Actuation:
    """The map ``δq = T δξ`` of the module docstring.

    Attributes:
        T: nv × (m + n_p) joint displacement per model coordinate.
        actuators: m. names: the m + n_p model coordinates (actuators, then passive joints).
        coupled: joint groups that move together (a mimic chain, a synergy column).
        passive: the passive joints; K_p, D_p their stiffness and damping (n_p each).
        followers: ``(follower, leader, multiplier, offset)`` of the honoured mimic joints.
    """

    T: Array
    actuators: int
    names: tuple[str, ...]
    coupled: tuple[tuple[str, ...], ...] = ()
    passive: tuple[str, ...] = ()
    K_p: Array = field(default_factory=lambda: np.zeros(0))
    D_p: Array = field(default_factory=lambda: np.zeros(0))
    followers: tuple[tuple[str, str, float, float], ...] = ()

    @property
    def identity(self) -> bool:
        """``T = I``: every joint its own actuator (results as without actuation)."""
        return (
            not self.passive
            and self.T.shape[0] == self.T.shape[1]
            and bool(np.array_equal(self.T, np.eye(self.T.shape[0])))
        )

    @property
    def S(self) -> Array:
        """The actuated columns of ``T`` (nv × m): joint motion per actuator coordinate."""
        return self.T[:, : self.actuators]

    @property
    def input_matrix(self) -> Array:
        """``[I_m; 0]`` ((m + n_p) × m): where the actuators act among the model coordinates."""
        B = np.zeros((self.T.shape[1], self.actuators))
        B[: self.actuators] = np.eye(self.actuators)
        return B

    def joint_stiffness(self) -> Array:
        """``diag(0_m, K_p)``: the model coordinates' own stiffness."""
        return np.diag(np.r_[np.zeros(self.actuators), self.K_p])

    def joint_damping(self) -> Array:
        """``diag(0_m, D_p)``."""
        return np.diag(np.r_[np.zeros(self.actuators), self.D_p])

    def to_json(self) -> dict[str, Any]:
        """The ``actuation`` document of ``model --json``."""
        return {
            "actuators": self.actuators,
            "S": self.S.tolist(),
            "coupled": [list(g) for g in self.coupled],
            "passive": list(self.passive),
            "names": list(self.names),
            "passive_stiffness": self.K_p.tolist(),
            "passive_damping": self.D_p.tolist(),
        }

    def summary(self) -> str:
        """One line for the reports."""
        if self.identity:
            return f"actuation: {self.actuators} actuators, one a joint"
        a, j = self.actuators, self.T.shape[0]
        parts = [f"actuation: {a} actuator{'s' * (a != 1)} for {j} joint{'s' * (j != 1)}"]
        if self.coupled:
            parts.append("coupled " + "; ".join("+".join(g) for g in self.coupled))
        if self.passive:
            parts.append("passive " + ", ".join(self.passive))
        return ", ".join(parts)


@dataclass(frozen=True)
class ActuationSpec:
    """``robot.actuation`` of a scene, validated but not yet resolved against a robot."""

    mimic: bool = True
    passive: tuple[tuple[str, float, float], ...] = ()
    synergy_joints: tuple[str, ...] = ()
    synergies: Array | None = None


@lru_cache(maxsize=64)
def _urdf_mimic(path: str, mtime: float) -> tuple[tuple[str, str, float, float], ...]:
    """``(follower, leader, multiplier, offset)`` of every ``<mimic>`` in a URDF that
    :func:`geograsp.model.urdf_check.check_urdf` already accepted (no DTD: plain ElementTree)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(Path(path).read_bytes())
    out = []
    for j in root.findall("joint"):
        m = j.find("mimic")
        if m is None:
            continue
        fld = f"robot.urdf: joint '{j.get('name')}' mimic"
        try:
            k = float(m.get("multiplier", "1"))
            c = float(m.get("offset", "0"))
        except ValueError:
            raise SceneError(fld, m.get("multiplier"), "numbers multiplier and offset") from None
        if not (np.isfinite(k) and np.isfinite(c)):
            raise SceneError(fld, k, "finite multiplier and offset")
        out.append((str(j.get("name")), str(m.get("joint")), k, c))
    return tuple(out)


def urdf_mimic(path: Path) -> tuple[tuple[str, str, float, float], ...]:
    """The mimic joints of a URDF (cached by path and modification time)."""
    return _urdf_mimic(str(path), os.stat(path).st_mtime)


def resolve_actuation(
    joint_names: list[str], mimic: tuple[tuple[str, str, float, float], ...], spec: ActuationSpec
) -> Actuation:
    """The :class:`Actuation` of a robot with one-dof joints ``joint_names`` (velocity order).

    Raises:
        SceneError: a mimic loop or an unknown leader, a passive or synergy joint that does not
            exist or is a mimic follower, a synergy matrix of the wrong shape, NaN or a zero
            column."""
    nv = len(joint_names)
    idx = {n: i for i, n in enumerate(joint_names)}
    lead: dict[str, tuple[str, float, float]] = {}
    if spec.mimic:
        for f, leader, k, c in mimic:
            if f not in idx or leader not in idx:
                raise SceneError(
                    f"robot.urdf: joint '{f}' mimic", leader, "a movable joint of the robot"
                )
            lead[f] = (leader, k, c)
    followers: list[tuple[str, str, float, float]] = []
    for f in lead:  # compose chains, refuse loops
        leader, k, c = lead[f]
        seen = {f}
        while leader in lead:
            if leader in seen:
                raise SceneError("robot.urdf: mimic", f, "mimic chains without a loop")
            seen.add(leader)
            l2, k2, c2 = lead[leader]
            leader, k, c = l2, k * k2, k * c2 + c
        followers.append((f, leader, k, c))
    follow = {f: (leader, k) for f, leader, k, _ in followers}
    independent = [n for n in joint_names if n not in follow]

    def column(j: str) -> Array:
        col = np.zeros(nv)
        col[idx[j]] = 1.0
        for f, (leader, k) in follow.items():
            if leader == j:
                col[idx[f]] = k
        return col

    def member(name: str, fld: str) -> None:
        if name in follow:
            raise SceneError(fld, name, f"an independent joint ({name} follows {follow[name][0]})")
        if name not in idx:
            raise SceneError(fld, name, f"a movable joint of the robot: {', '.join(joint_names)}")

    passive = [p for p, _, _ in spec.passive]
    for p in passive:
        member(p, "robot.actuation.passive")
    for j in spec.synergy_joints:
        member(j, "robot.actuation.synergies.joints")
        if j in passive:
            raise SceneError("robot.actuation.synergies.joints", j, "a joint that is not passive")
    cols: list[Array] = []
    names: list[str] = []
    groups: list[tuple[str, ...]] = []
    if spec.synergies is not None:
        S = spec.synergies
        for a in range(S.shape[1]):
            col = np.zeros(nv)
            for r, j in enumerate(spec.synergy_joints):
                col += S[r, a] * column(j)
            cols.append(col)
            names.append(f"synergy{a + 1}")
            g = tuple(joint_names[i] for i in np.flatnonzero(col))
            if len(g) > 1:
                groups.append(g)
    for j in independent:
        if j in passive or j in spec.synergy_joints:
            continue
        cols.append(column(j))
        names.append(j)
        g = tuple(joint_names[i] for i in np.flatnonzero(cols[-1]))
        if len(g) > 1:
            groups.append(g)
    m = len(cols)
    for p in passive:
        cols.append(column(p))
        names.append(p)
    T = np.column_stack(cols) if cols else np.zeros((nv, 0))
    if m == 0:
        raise SceneError(
            "robot.actuation", described("no actuator left"), "at least one actuated joint"
        )
    T.setflags(write=False)
    return Actuation(
        T=T,
        actuators=m,
        names=tuple(names),
        coupled=tuple(groups),
        passive=tuple(passive),
        K_p=np.array([k for _, k, _ in spec.passive]),
        D_p=np.array([d for _, _, d in spec.passive]),
        followers=tuple(followers),
    )


def coupled_inertia(Mh: Array, T: Array) -> Array:
    """``Tᵀ Mh T``, with couplings at rounding level relative to the diagonal
    (``|M_ij| ≤ 1e-12 √(M_ii M_jj)``) set to zero: a coupling that cancels exactly, as the two
    Panda fingers' inertial coupling with the arm when a mimic joint moves them symmetrically,
    otherwise leaves a 1e-17 remainder whose row the state balancing of the subspace core
    scales up by 2²⁵ (the V* test then reported a fixed eigenvalue at 0 the grasp does not
    have)."""
    M = T.T @ Mh @ T
    M = (M + M.T) / 2
    d = np.sqrt(np.abs(np.diag(M)))
    M[np.abs(M) <= 1e-12 * np.outer(d, d)] = 0.0
    return M


def identity_actuation(names: list[str]) -> Actuation:
    """One actuator a robot coordinate (``T = I``)."""
    T = np.eye(len(names))
    T.setflags(write=False)
    return Actuation(T=T, actuators=len(names), names=tuple(names))


def robot_actuation(robot: Any, spec: ActuationSpec) -> Actuation:
    """The actuation of a loaded robot (:class:`geograsp.model.robot.Robot`) under a scene's
    ``robot.actuation``."""
    model = robot._model
    names: list[str] = []
    one_dof = True
    for j in range(1, model.njoints):
        nv = model.joints[j].nv
        one_dof &= nv == 1
        names += [model.names[j]] if nv == 1 else [f"{model.names[j]}[{k}]" for k in range(nv)]
    mimic = urdf_mimic(robot.urdf) if spec.mimic else ()
    if not (mimic or spec.passive or spec.synergies is not None):
        return identity_actuation(names)
    if not one_dof:
        raise SceneError(
            "robot.actuation", described("a robot with multi-dof joints"), "one-dof joints"
        )
    return resolve_actuation(names, mimic, spec)


def follow(act: Actuation, model: Any, q: Array, given: dict[str, float]) -> Array:
    """``q`` with every mimic follower set from its leader, ``q_f = k q_L + c`` (Pinocchio q
    order; a continuous joint's cos/sin pair from its angle). ``given``: the scene's
    ``robot.q0``; a follower's value there must agree with its leader's (within 1e-9)."""
    out = q.copy()

    def angle(j: int) -> float:
        jm = model.joints[j]
        return float(out[jm.idx_q] if jm.nq == 1 else np.arctan2(out[jm.idx_q + 1], out[jm.idx_q]))

    for f, leader, k, c in act.followers:
        jf, jl = model.getJointId(f), model.getJointId(leader)
        val = k * angle(jl) + c
        if f in given and abs(given[f] - val) > 1e-9:
            raise SceneError(
                f"robot.q0.{f}", given[f], f"{val:.6g}: it follows {leader} (q = {k:g} q_L + {c:g})"
            )
        jm = model.joints[jf]
        if jm.nq == 1:
            out[jm.idx_q] = val
        else:
            out[jm.idx_q : jm.idx_q + 2] = [np.cos(val), np.sin(val)]
    return out


__all__ = [
    "Actuation",
    "ActuationSpec",
    "coupled_inertia",
    "follow",
    "identity_actuation",
    "resolve_actuation",
    "robot_actuation",
    "urdf_mimic",
]
