"""The typed scenario config beside pydantic v2: the cost of reading the default scenario.

    python benchmarks/config_pydantic.py      # needs pydantic>=2 (not a dependency of ilcrot)

Prints the time to build the default :class:`~ilcrot.experiments.scenario.Scenario` from its
parsed TOML with ``ilcrot._internal.config.from_dict`` (types, ranges, unknown keys, dotted-key
errors), the time pydantic's ``TypeAdapter`` takes to validate the same nested dataclasses
(types only: the ranges of ``param`` are not expressed to it), and the import time of each.
"""

from __future__ import annotations

import subprocess
import sys
import time

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - 3.10 only
    import tomli as tomllib


def _import_ms(module: str) -> float:
    err = subprocess.run([sys.executable, "-X", "importtime", "-c", f"import {module}"],
                         capture_output=True, text=True, check=True).stderr
    return int(err.strip().splitlines()[-1].split("|")[1]) / 1e3


def main() -> None:
    from pydantic import TypeAdapter

    from ilcrot.experiments.scenario import Scenario, scenario_from_dict, scenario_toml

    data = tomllib.loads(scenario_toml())
    n = 100
    t = time.perf_counter()
    for _ in range(n):
        scenario_from_dict(data)
    ours = (time.perf_counter() - t) / n
    adapter = TypeAdapter(Scenario)
    t = time.perf_counter()
    for _ in range(n):
        adapter.validate_python(data)
    theirs = (time.perf_counter() - t) / n
    print(f"from_dict, default scenario:            {ours * 1e3:7.2f} ms")
    print(f"pydantic TypeAdapter, same dataclasses: {theirs * 1e3:7.2f} ms (types only)")
    print(f"import ilcrot._internal.config: {_import_ms('ilcrot._internal.config'):.0f} ms (the ilcrot package with it)")
    print(f"import pydantic:                {_import_ms('pydantic'):.0f} ms")


if __name__ == "__main__":
    main()
