"""The seeds of the pipeline's random draws: a batch's grasps and a simulation's sensor noise."""

from __future__ import annotations

import numpy as np

from geograsp.errors import InputError, described

MAX_SEED = 2**63 - 1
"""Seeds are whole numbers from 0 to this (numpy's generators take them; a batch with the grasp
id)."""


def seed_value(v: object, fld: str = "seed") -> int:
    """``v`` as a seed (a whole number from 0 to :data:`MAX_SEED`), or one ``InputError``
    naming ``fld``: numpy's generators refuse negative seeds with a ValueError."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= MAX_SEED:
        got: object = v
        if isinstance(v, (int, np.integer)) and v > MAX_SEED:
            got = described(f"a number of {len(str(v))} digits")
        elif isinstance(v, (list, dict)):
            got = described(f"a {type(v).__name__}")
        raise InputError(fld, got, "a whole number from 0 to 2^63 − 1")
    return int(v)


__all__ = ["MAX_SEED", "seed_value"]
