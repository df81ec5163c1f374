"""The fast examples run as written (the slower ones run the same code as the demo test)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("name", ["fig6_tool_in_volume.py", "fig9_dynamic_ilc.py"])
def test_example_runs_and_writes_its_figure(name: str, tmp_path: Path) -> None:
    out = tmp_path / "fig.png"
    subprocess.run([sys.executable, str(EXAMPLES / name), str(out)], check=True, capture_output=True, cwd=tmp_path)
    assert out.stat().st_size > 10_000


def test_every_example_compiles() -> None:
    for path in sorted(EXAMPLES.glob("*.py")):
        compile(path.read_text(encoding="utf-8"), str(path), "exec")
