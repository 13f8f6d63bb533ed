"""Names a package hands out but loads on first use (PEP 562), so that importing the package,
as the command line's cold start does, pays for none of them."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_names(package: str, names: dict[str, tuple[str, ...]]) -> Callable[[str], Any]:
    """The package's ``__getattr__``: each name of ``names`` (module → its names) from its
    module, imported when the name is first asked for."""
    where = {n: module for module, ns in names.items() for n in ns}

    def attribute(name: str) -> Any:
        if name in where:
            return getattr(importlib.import_module(where[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return attribute
