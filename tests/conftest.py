"""Test configuration: hypothesis runs derandomized (a fixed seed per test) and without an
example database, so that the suite gives the same verdict on every machine and every run.

``HYPOTHESIS_PROFILE=explore`` draws fresh examples instead (for hunting new failures)."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))
