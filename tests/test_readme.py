"""The README's Python example runs as printed, and shows what it says it shows."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_example(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert len(blocks) == 1
    monkeypatch.chdir(ROOT)
    namespace: dict[str, object] = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    sim, naive = namespace["sim"], namespace["naive"]
    assert namespace["ctrl"].route == "vstar"  # type: ignore[attr-defined]
    assert sim.metrics.e_uc_max < 1e-12  # type: ignore[attr-defined]
    assert naive.metrics.e_uc_max > 1e-5  # type: ignore[attr-defined]
    assert "H2 (ker" in capsys.readouterr().out
