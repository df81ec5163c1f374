"""Session hooks shared by the test suite."""

from __future__ import annotations

from typing import Any


def pytest_configure(config: Any) -> None:
    """hypothesis' failure report imports mypy_extensions, whose DeprecationWarning would turn
    every falsified example into an INTERNALERROR under ``filterwarnings = error``."""
    config.addinivalue_line("filterwarnings", "ignore:mypy_extensions.TypedDict is deprecated:DeprecationWarning")


def pytest_terminal_summary(terminalreporter: Any) -> None:
    """Print the bad-input counts of the reliability tests (tests/_reliability.py), if any ran."""
    try:
        import _reliability as rel
    except ImportError:  # pragma: no cover - the harness is always beside this file
        return
    if not rel.CALLS:
        return
    tr = terminalreporter
    tr.section("reliability: inputs tried per entry point")
    width = max(map(len, rel.CALLS))
    for entry in sorted(rel.CALLS):
        tr.write_line(
            f"{entry:<{width}}  {rel.CALLS[entry]:>7} calls  {rel.REJECTED[entry]:>7} rejected  "
            f"{rel.CRASHES[entry]} crashes"
        )
    total = sum(rel.CALLS.values())
    tr.write_line(
        f"{'total':<{width}}  {total:>7} calls  {sum(rel.REJECTED.values()):>7} rejected  "
        f"{sum(rel.CRASHES.values())} crashes (panics included)"
    )
