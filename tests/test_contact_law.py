"""The nonlinear plant's contact law (issue #16): a block between two compliant fingers sticks
while its tangential load is below μ f_n, slips exactly at μ f_n (the anchor moves, and it
unloads elastically from there), and separates when pulled away; hand-derived values."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from geograsp.model import build_model, parse_scene
from geograsp.model.contact_law import SEPARATED, SLIP, STICK
from geograsp.model.plant import build_plant

ROOT = Path(__file__).resolve().parents[1]
K_T, K_N, MU, F_N = 100.0, 1000.0, 0.5, 1.0


def _pinch() -> Any:
    """Two planar fingers at (0, 2) and (2, 2) pressing along ±x on the object at (1, 2); no
    load, so the preload is the squeeze F_N on each normal (the smallest balance)."""
    import yaml

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    data = yaml.safe_load(path.read_text())
    data["squeeze"] = F_N
    for c, n in zip(data["contacts"], ([1.0, 0, 0], [-1.0, 0, 0]), strict=True):
        del c["axes"]
        c.update(normal=n, friction=MU, stiffness=[K_T, K_N], damping=0.0)
    gm = build_model(parse_scene(data, path))
    return gm, build_plant(gm)


def _moved(pl: Any, dx: float, dy: float) -> np.ndarray:
    step = np.zeros(pl.nv)
    step[pl.nv_r :] = [dx, dy, 0.0]  # the object's planar joint: x, y, θ (object axes)
    return pl.integrate(pl.x0, step)


def test_preload_is_the_squeeze() -> None:
    gm, _pl = _pinch()
    assert gm.forces.force_closure
    np.testing.assert_allclose(gm.t_o, [0.0, F_N, 0.0, F_N], atol=1e-6)


@pytest.mark.parametrize("frac", [0.2, 0.9, 1.1, 3.0])
def test_slips_exactly_at_mu_fn(frac: float) -> None:
    _gm, pl = _pinch()
    delta = frac * MU * F_N / K_T  # tangential spring load frac · μ f_n
    x = _moved(pl, 0.0, delta)
    law = pl.contact_law(x, np.zeros(pl.nv))
    for i in range(2):
        ft, fn = law.t[2 * i], law.t[2 * i + 1]
        assert fn == pytest.approx(F_N, rel=1e-9)  # sliding along y leaves the normal alone
        if frac < 1:
            assert law.state[i] == STICK and abs(ft) == pytest.approx(K_T * delta, rel=1e-9)
        else:
            assert law.state[i] == SLIP and abs(ft) == pytest.approx(MU * fn, rel=1e-12)
    if frac < 1:
        assert law.slip is None
        return
    # the anchor moved: at the same pose with the new offsets the force sits on the limit and
    # sticks; moving back by ε unloads it elastically by k_t ε
    assert law.slip is not None
    again = pl.contact_law(x, np.zeros(pl.nv), law.slip)
    assert np.all(again.state == STICK)
    np.testing.assert_allclose(np.abs(again.t[[0, 2]]), MU * again.t[[1, 3]], rtol=1e-12)
    eps = 0.1 * MU * F_N / K_T
    back = pl.contact_law(_moved(pl, 0.0, delta - eps), np.zeros(pl.nv), law.slip)
    np.testing.assert_allclose(np.abs(back.t[[0, 2]]), MU * back.t[[1, 3]] - K_T * eps, rtol=1e-9)


def test_separates_when_pulled_and_carries_no_tension() -> None:
    _gm, pl = _pinch()
    gap = F_N / K_N  # the preload's penetration
    for frac, apart in ((0.5, False), (1.5, True), (20.0, True)):
        law = pl.contact_law(_moved(pl, frac * gap, 0.0), np.zeros(pl.nv))
        # contact 0 (normal +x) is left behind; contact 1 (normal −x) is pressed harder
        assert law.t[3] == pytest.approx(F_N + K_N * frac * gap, rel=1e-9)
        if apart:
            assert law.state[0] == SEPARATED and np.all(law.t[:2] == 0.0)
        else:
            assert law.state[0] == STICK
            assert law.t[1] == pytest.approx(F_N - K_N * frac * gap, rel=1e-9)
