"""The README's Python examples run as written (from the repository root, with ../shared beside it)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks(section: str) -> list[str]:
    text = README.read_text(encoding="utf-8")
    start = text.index(section)
    end = text.find("\n## ", start + len(section))
    return re.findall(r"```python\n(.*?)```", text[start:end], flags=re.S)


@pytest.mark.slow
@pytest.mark.parametrize("section", ["## Python API", "## Environments (`crossing_env`)",
                                     "## Maintenance environment (`crossing_env:CrossingMaintenance-v0`)"])
def test_readme_examples_run(section, shared_data, monkeypatch):
    from sim_core.geometry import WHEELS

    monkeypatch.chdir(README.parent)
    blocks = _python_blocks(section)
    assert blocks, section
    try:
        for code in blocks:
            exec(compile(code, f"README {section}", "exec"), {"__name__": "readme"})
    finally:
        if "Car7216" in WHEELS:
            WHEELS.unregister("Car7216")
    assert os.getcwd() == str(README.parent)
