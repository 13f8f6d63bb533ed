"""Signed distances between collision geometries from coal, guarded against its failures.

coal's EPA (the penetration phase) can fail on deep penetrations in two ways: a non-finite
result (−1.8e308, infinite points) and, rarer, a finite depth no overlap of the two shapes
allows. Measured on the arm batch family: a link cylinder (r 9 cm, half-length 6 cm) in the
object cylinder (r 6.9 cm) at tolerance 1e-8 gave −237 mm, the same query at 1e-6 or with
the shapes swapped −20.5 mm. Along any direction ``u`` the translation that separates two
convex shapes is at most half the sum of their widths along ``u``; taking ``u`` across the
narrower extent of one, the depth is at most ``min(w_A + W_B, w_B + W_A) / 2`` with ``w`` the
narrowest width and ``W`` the widest (:func:`widths`). A result beyond that bound is retried
like a non-finite one: at the default tolerance, then with the shapes swapped; one still
beyond it raises.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from geograsp.errors import SceneError, described

Array = np.ndarray


def widths(shape: Any) -> tuple[float, float]:
    """``(narrowest, widest)`` extent [m] of ``shape``: exact for coal's primitives (the widest
    as the circumscribed sphere's diameter), else from its local bounding box; ``(inf, inf)``
    when coal tells neither."""
    import coal

    if isinstance(shape, coal.Sphere):
        return 2.0 * float(shape.radius), 2.0 * float(shape.radius)
    if isinstance(shape, coal.Box):
        h = np.asarray(shape.halfSide, dtype=float)
        return 2.0 * float(h.min()), 2.0 * float(np.linalg.norm(h))
    if isinstance(shape, (coal.Cylinder, coal.Cone)):
        r, hl = float(shape.radius), float(shape.halfLength)
        return 2.0 * min(r, hl), 2.0 * math.hypot(r, hl)
    if isinstance(shape, coal.Capsule):
        r, hl = float(shape.radius), float(shape.halfLength)
        return 2.0 * r, 2.0 * (r + hl)
    try:
        shape.computeLocalAABB()
        box = shape.aabb_local
        sides = (float(box.width()), float(box.height()), float(box.depth()))
        return min(sides), float(np.linalg.norm(sides))
    except (AttributeError, RuntimeError):
        return math.inf, math.inf


def deepest(a: tuple[float, float], b: tuple[float, float]) -> float:
    """The largest penetration depth [m] two convex shapes of :func:`widths` ``a`` and ``b``
    can have (module docstring), with 1 % and 1 µm to spare: the bound is reached (a thin
    plate centred in a ball), and coal's answer carries its tolerance."""
    return 1.01 * min(a[0] + b[1], b[0] + a[1]) / 2.0 + 1e-6


def _requests() -> list[Any]:
    """Coal distance requests: tolerances 1e-8 (accurate gradients, Pinocchio notes), then the
    default 1e-6 for the retry when the EPA fails on a deep penetration."""
    import coal

    out = []
    for tol in (1e-8, 1e-6):
        req = coal.DistanceRequest()
        req.gjk_tolerance = tol
        req.epa_tolerance = tol
        out.append(req)
    return out


def _possible(d: float, bound: float) -> bool:
    """Whether coal's distance ``d`` [m] is an answer: finite (not a failed EPA's ±1.8e308)
    and no deeper than ``bound`` (:func:`deepest`)."""
    return abs(d) < 1e3 and d > -bound


def _witness(res: Any, bound: float = math.inf) -> tuple[float, Array, Array, Array] | None:
    """Distance, witness points and normal of a coal result, or None when it is no answer
    (:func:`_possible` with ``bound`` [m]; coal's EPA can also leave infinite points). The
    normal comes from the points when coal gives none (``p2 − p1 = d n``, coal's
    convention)."""
    d = float(res.min_distance)
    W = np.array((res.getNearestPoint1(), res.getNearestPoint2(), res.normal))
    if not (_possible(d, bound) and np.isfinite(W[:2]).all()):
        return None
    p1, p2, n = W
    if not np.isfinite(n).all() and abs(d) > 1e-12:
        n = (p2 - p1) / d
    return d, p1, p2, n


def _no_distance(d: float) -> SceneError:
    return SceneError(
        "contacts",
        described(f"a coal distance query returning {d:.3g}"),
        "a finite distance (the geometries interpenetrate too deeply?)",
    )


class DistanceQuery:
    """Signed distances [m] from robot geometries to one fixed shape, for many placements.

    Only the distance is read (no witness points), and coal's request/result objects are made
    once: about 2 µs a query against 15 µs through :func:`_distance`. A non-finite result, or
    one deeper than the two shapes allow, is retried at 1e-6 and then with the shapes swapped
    (module docstring).
    """

    def __init__(self, shape: Any, M: Any) -> None:
        import coal

        self.shape = shape
        self.T = coal.Transform3s(M.rotation, M.translation)
        self.requests = _requests()
        self.result = coal.DistanceResult()
        self._distance = coal.distance
        self.widths = widths(shape)
        self._bounds: dict[int, float] = {}  # id(geometry) → deepest possible overlap

    def __call__(self, geometry: Any, M: Any) -> float:
        """Signed distance from ``geometry`` placed at the SE3 ``M`` (world) to the shape.

        Raises:
            SceneError: coal could not compute the distance (non-finite or impossible).
        """
        d = math.inf
        for req in self.requests:
            self.result.clear()
            # coal takes a Pinocchio SE3 as its transform (one conversion less a query)
            d = float(self._distance(geometry, M, self.shape, self.T, req, self.result))
            # the bound (a dictionary lookup) only for a penetration: most queries are gaps
            if 0 <= d < 1e3 or (d < 0 and _possible(d, self._bound(geometry))):
                return d
        self.result.clear()
        d = float(self._distance(self.shape, self.T, geometry, M, self.requests[-1], self.result))
        if _possible(d, self._bound(geometry)):
            return d
        raise _no_distance(d)

    def _bound(self, geometry: Any) -> float:
        key = id(geometry)
        b = self._bounds.get(key)
        if b is None:
            b = self._bounds[key] = deepest(widths(geometry), self.widths)
        return b

    def witness(self) -> tuple[Array, Array, Array]:
        """Of the last query: the nearest points (on the geometry, on the shape; world) [m] and
        the unit normal from the first towards the second (coal's convention), as
        :func:`_distance` returns them (the normal from the points when coal gives none)."""
        w = _witness(self.result)
        if w is None:
            raise SceneError(
                "contacts",
                described("a coal distance query without witness points"),
                "finite points",
            )
        return w[1], w[2], w[3]


def _distance(shape1: Any, M1: Any, shape2: Any, M2: Any) -> tuple[float, Array, Array, Array]:
    """Signed distance, witness points (on shape 1, on shape 2) and normal (1 → 2) from coal.

    Tolerances 1e-8 give accurate gradients (Pinocchio notes); on deep penetrations coal's
    EPA can fail, with a non-finite result or one deeper than the shapes allow: such a result
    is retried at the default 1e-6, then with the shapes swapped (points exchanged,
    normal reversed), and one still failing raises.

    Raises:
        SceneError: coal could not compute the distance.
    """
    import coal

    T1 = coal.Transform3s(M1.rotation, M1.translation)
    T2 = coal.Transform3s(M2.rotation, M2.translation)
    bound = deepest(widths(shape1), widths(shape2))
    requests = _requests()
    d = math.inf
    for req in requests:
        res = coal.DistanceResult()
        coal.distance(shape1, T1, shape2, T2, req, res)
        w = _witness(res, bound)
        if w is not None:
            return w
        d = float(res.min_distance)
    res = coal.DistanceResult()
    coal.distance(shape2, T2, shape1, T1, requests[-1], res)
    w = _witness(res, bound)
    if w is not None:
        return w[0], w[2], w[1], -w[3]
    raise _no_distance(d)


__all__ = ["DistanceQuery", "deepest", "widths"]
