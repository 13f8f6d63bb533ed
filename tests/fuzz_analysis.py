"""Seeded fuzz of the analysis on random grasps of the shipped robots, with an independent
oracle: every dimension the analysis reports is derived again here from plain SVDs of J, G and
K (no geograsp helper), and the bases are checked against their definitions. A grasp either
agrees with the oracle or raises a typed :class:`~geograsp.errors.GeograspError` (an ambiguous
rank, a scene the model refuses); anything else is a violation.

Grasps: a shipped scene with a random subset of its contacts (1 to all), a random contact model
per contact (frictionless, hard finger, soft finger, complete), stiffness scaled by 10^(−3…5)
and, in space, anisotropic per axis over four decades; sometimes a contact doubled (coincident
contacts). Used by ``tests/test_fuzz_analysis.py`` (a few hundred grasps by default, 10,000 with
``-m slow``) and runnable as ``python tests/fuzz_analysis.py FIRST COUNT``."""

from __future__ import annotations

import copy
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENES = {
    p.stem: yaml.safe_load(p.read_text())
    for p in sorted((ROOT / "urdf" / "scenes").glob("*.yaml"))
    # automatic contacts have no list to take subsets of; the fuzz's seeds name grasps of
    # these four scenes (a scene added later would renumber them)
    if p.stem in ("allegro_cylinder", "baxter_hug", "panda_embrace", "planar_squeeze")
}
MODELS = ("frictionless", "hard_finger", "soft_finger", "complete")
ROWS = {"frictionless": 1, "hard_finger": 3, "soft_finger": 4, "complete": 6}
TOL = 1e-7  # the oracle's rank threshold: inside the analysis' ambiguity band (1e-9, 1e-6)


@dataclass
class Outcome:
    accepted: int = 0
    typed_errors: int = 0
    violations: list[str] | None = None


def random_scene(seed: int) -> tuple[dict[str, Any], Path]:
    """A random grasp (scene dictionary and the path its relative files resolve against)."""
    rng = np.random.default_rng(seed)
    name = sorted(SCENES)[int(rng.integers(len(SCENES)))]
    data = copy.deepcopy(SCENES[name])
    planar = "plane" in data
    cs = data["contacts"]
    keep = rng.choice(len(cs), size=int(rng.integers(1, len(cs) + 1)), replace=False)
    out = []
    for i in sorted(keep):
        c = dict(cs[i])
        if not planar:
            c["model"] = MODELS[int(rng.integers(len(MODELS)))]
        scale = 10.0 ** rng.uniform(-3, 5)
        if not planar and rng.random() < 0.5:
            c["stiffness"] = [
                float(scale * 10.0 ** rng.uniform(-2, 2)) for _ in range(ROWS[c["model"]])
            ]
        else:
            c["stiffness"] = float(scale)
        c["damping"] = float(10.0 ** rng.uniform(-3, 0))
        c.pop("friction", None) if c.get("model") == "frictionless" else None
        out.append(c)
    if rng.random() < 0.15:
        out.append(dict(out[int(rng.integers(len(out)))]))  # coincident contacts
    data["contacts"] = out
    return data, ROOT / "urdf" / "scenes" / f"{name}.yaml"


def _rank(M: np.ndarray, scale: float) -> int:
    if M.size == 0 or scale == 0:
        return 0
    return int(np.sum(np.linalg.svd(M, compute_uv=False) > TOL * scale))


def _orth(M: np.ndarray) -> np.ndarray:
    if M.size == 0:
        return np.zeros((M.shape[0], 0))
    U, s, _ = np.linalg.svd(M, full_matrices=False)
    return U[:, : int(np.sum(s > TOL * s[0]))] if s[0] > 0 else U[:, :0]


def oracle_violations(lin: Any, a: Any) -> list[str]:
    """What the analysis ``a`` of ``lin`` gets wrong by the independent derivation."""
    J, G, K = lin.J, lin.G, lin.K
    t, nv = J.shape
    d = G.shape[0]
    nJ, nG = np.linalg.norm(J, 2), np.linalg.norm(G, 2)
    rJ, rG = _rank(J, nJ), _rank(G, nG)
    # im J + im Gᵀ from orthonormal bases of each (units of J and G do not mix)
    both = _rank(np.hstack([_orth(J), _orth(G.T)]), 1.0)
    coord = rJ + rG - both  # dim(im J ∩ im Gᵀ)
    # Γ = ker [J −Gᵀ] with each block normalized
    gamma = nv + d - _rank(np.hstack([J / max(nJ, 1e-300), -G.T / max(nG, 1e-300)]), 1.0)
    # reachable internal forces: dim im(P K J) = rank(Nᵀ J) (P K J = N W Nᵀ J, W invertible)
    # = dim ker G − dim(ker G ∩ ker Jᵀ), an identity between the counts above (no K in it)
    dim_rti = both - rG
    cl = a.classification
    want = {
        "dim ker J": (cl.dim_ker_J, nv - rJ),
        "dim ker Jᵀ": (cl.dim_ker_JT, t - rJ),
        "dim ker G": (cl.dim_ker_G, t - rG),
        "dim ker Gᵀ": (cl.dim_ker_GT, d - rG),
        "dim ker Jᵀ ∩ ker G": (cl.dim_ker_JT_cap_ker_G, t - both),
        "dim R_ti": (a.internal.dim, dim_rti),
        "dim Γ_uc": (a.rigid.dim_coordinated, coord),
        "dim Γ = r + i + c": (
            a.rigid.Gamma_r.shape[1] + a.rigid.Gamma_i.shape[1] + a.rigid.dim_coordinated,
            gamma,
        ),
        "H1 ⇔ ker Gᵀ = 0": (a.H1.holds, rG == d),
    }
    bad = [f"{k}: reported {r}, oracle {w}" for k, (r, w) in want.items() if r != w]
    B = a.internal.basis
    if B.shape[1]:
        if np.linalg.norm(G @ B, 2) > 1e-7 * nG:
            bad.append(f"G B = {np.linalg.norm(G @ B, 2):.2e}: basis not internal")
        # x ∈ im(P K J) ⇔ G x = 0 and K⁻¹ x ∈ im J + im Gᵀ (x = K J y − K Gᵀ z)
        S = _orth(np.hstack([_orth(J), _orth(G.T)]))
        X = np.linalg.solve(K, B)
        off = X - S @ (S.T @ X)
        worst = float(np.max(np.linalg.norm(off, axis=0) / np.linalg.norm(X, axis=0)))
        if worst > 1e-6:
            bad.append(f"internal-force basis outside im(P K J) (relative {worst:.2e})")
    Gu, Gq = a.rigid.Gamma_uc, a.rigid.Gamma_qc
    if Gu.shape[1]:
        res = np.linalg.norm(J @ Gq - G.T @ Gu, 2) / max(nJ, nG)
        if res > 1e-7:
            bad.append(f"‖J Γ_qc − Gᵀ Γ_uc‖ = {res:.2e}")
        # the object part modulo ker Gᵀ, chosen Mo-orthogonal to it (the same in any units)
        Gi = a.rigid.Gamma_i
        if Gi.shape[1] and np.linalg.norm(Gi.T @ lin.Mo @ Gu) > 1e-7 * np.linalg.norm(lin.Mo, 2):
            bad.append("Γ_uc not Mo-orthogonal to ker Gᵀ")
    return bad


def run(first: int, count: int) -> Outcome:
    """Analyse grasps ``first … first+count−1``; violations name the seed."""
    from geograsp.analysis.analyze import analyze
    from geograsp.errors import GeograspError
    from geograsp.model import build_model, parse_scene

    out = Outcome(violations=[])
    assert out.violations is not None
    for seed in range(first, first + count):
        data, path = random_scene(seed)
        try:
            gm = build_model(parse_scene(data, path))
            lin = gm.linearize()
            a = analyze(lin, [c.rows for c in gm.contacts], repair=False)
        except GeograspError as e:
            assert "\n" not in str(e), str(e)
            out.typed_errors += 1
            continue
        bad = oracle_violations(lin, a)
        out.accepted += 1
        out.violations += [f"seed {seed}: {b}" for b in bad]
    return out


if __name__ == "__main__":
    first, count = (int(x) for x in sys.argv[1:3]) if len(sys.argv) > 2 else (0, 200)
    o = run(first, count)
    bad = o.violations or []
    print(f"accepted {o.accepted}, typed errors {o.typed_errors}, violations {len(bad)}")
    for v in (o.violations or [])[:40]:
        print(v)
