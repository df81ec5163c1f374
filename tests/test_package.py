"""The package imports, exposes its version and its command line."""

import subprocess
import sys
import tomllib
from pathlib import Path

import ilcrot

ROOT = Path(__file__).resolve().parents[1]


def test_version_is_the_crate_version() -> None:
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text(encoding="utf-8"))
    assert ilcrot.__version__ == cargo["workspace"]["package"]["version"]


def test_command_line_prints_its_version() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "ilcrot", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == f"ilcrot {ilcrot.__version__}"


def test_one_convergence_warning_serves_both_loops() -> None:
    import ilcrot.dynamic
    import ilcrot.dynamic.certificate
    import ilcrot.kinematic

    assert ilcrot.ConvergenceWarning is ilcrot.kinematic.ConvergenceWarning is ilcrot.dynamic.ConvergenceWarning
    assert ilcrot.dynamic.certificate.ConvergenceWarning is ilcrot.ConvergenceWarning
