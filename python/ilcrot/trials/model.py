"""The insertion model (Rust, :mod:`ilcrot._core`) over eyes and arms, and its procedure.

The model itself (equations in docs/TRIALS.md) lives in the ``insertion`` crate: this module
holds the procedure's parameters, hands the eyes and the arms' paths to the core and names
what comes back.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ilcrot import _core
from ilcrot._internal.config import param
from ilcrot.trials.eyes import Eyes
from ilcrot.trials.paths import ArmPath

__all__ = ["MODES", "METRICS", "TRACE_COLUMNS", "Procedure", "Outcomes", "Trace", "simulate", "trace"]

_COLUMNS = _core.insertion_columns()
#: Outcome modes, indexed by their code.
MODES: tuple[str, ...] = tuple(_COLUMNS["modes"])
#: Numbers the model reports per insertion.
METRICS: tuple[str, ...] = tuple(_COLUMNS["metrics"])
#: Columns of a trace.
TRACE_COLUMNS: tuple[str, ...] = tuple(_COLUMNS["trace"])


@dataclass(frozen=True)
class Procedure:
    """The tool and the protocol, the same for every eye and arm."""

    tip_radius_um: float = param(30.0, doc="outer radius of the cannula's tip", unit="µm", min=0.0, min_exclusive=True,
                                 source="estimate: 48 G polyimide tip, OD 40-110 µm (no MedOne specification at hand)")
    slicing_share: float = param(0.6, doc="share of puncture and cutting resistance that the rolling rim's slicing relieves",
                                 min=0.0, max=1.0,
                                 source="estimate: 1 for Atkins' ideal edge (Atkins et al. 2004); a blunt-cut rim also tears and rubs")
    karnopp_band_um_s: float = param(5.0, doc="Karnopp's zero-velocity band of the shaft friction", unit="µm/s", min=0.0,
                                     min_exclusive=True, source="estimate: well below the 100-400 µm/s of the insertion")
    stop_latency_s: float = param(0.2, doc="from the tip reaching the target on the OCT to the needle stopping", unit="s",
                                  min=0.0, source="estimate: a live B-scan frame, the surgeon's confirmation and the robot's stop")
    overtravel_um: float = param(200.0, doc="how far the commanded insertion may go past the target seen on the OCT", unit="µm",
                                 min=0.0, source="estimate: the allowance for deformation before an insertion is given up")

    def kwargs(self) -> dict[str, float]:
        """The keyword arguments of the core's insertion functions."""
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class Outcomes:
    """Every eye through every arm: mode codes (eyes, arms) and metrics (eyes, arms, METRICS)."""

    arms: tuple[str, ...]
    codes: NDArray[np.int64]
    metrics: NDArray[np.float64]

    def modes(self, arm: str) -> list[str]:
        """The mode of every eye in ``arm``."""
        return [MODES[c] for c in self.codes[:, self._arm(arm)]]

    def counts(self, arm: str) -> dict[str, int]:
        """How many eyes ended in each mode in ``arm`` (every mode listed)."""
        col = self.codes[:, self._arm(arm)]
        return {m: int(np.sum(col == i)) for i, m in enumerate(MODES)}

    def successes(self, arm: str) -> int:
        """Eyes that ended in success in ``arm``."""
        return self.counts(arm)["success"]

    def metric(self, name: str) -> NDArray[np.float64]:
        """Values of metric ``name``, (eyes, arms)."""
        if name not in METRICS:
            raise ValueError(f"name: expected one of {list(METRICS)}, got {name!r}")
        out: NDArray[np.float64] = self.metrics[:, :, METRICS.index(name)]
        return out

    def _arm(self, arm: str) -> int:
        if arm not in self.arms:
            raise ValueError(f"arm: expected one of {list(self.arms)}, got {arm!r}")
        return self.arms.index(arm)


def _stack(paths: Mapping[str, ArmPath]) -> tuple[tuple[str, ...], dict[str, NDArray[np.float64]], float]:
    if not paths:
        raise ValueError("paths: expected at least one arm")
    arms = tuple(paths)
    first = paths[arms[0]]
    n = first.axial_um.size
    for a in arms:
        p = paths[a]
        if p.axial_um.size != n or p.dt_s != first.dt_s:
            raise ValueError(f"paths: arm {a!r} has {p.axial_um.size} samples every {p.dt_s} s, "
                             f"expected {n} every {first.dt_s} s like {arms[0]!r}")
    arrays = {
        "axial_um": np.ascontiguousarray([paths[a].axial_um for a in arms], dtype=np.float64),
        "commanded_um": np.ascontiguousarray([paths[a].commanded_um for a in arms], dtype=np.float64),
        "lateral_um": np.ascontiguousarray([paths[a].lateral_um for a in arms], dtype=np.float64),
        "roll_rate_rad_s": np.ascontiguousarray([paths[a].roll_rate_rad_s for a in arms], dtype=np.float64),
    }
    return arms, arrays, float(first.dt_s)


def simulate(eyes: Eyes, paths: Mapping[str, ArmPath], procedure: Procedure) -> Outcomes:
    """Every eye through every arm's path (in parallel, in Rust); the same inputs give the same bits."""
    if not isinstance(eyes, Eyes):
        raise TypeError(f"eyes: expected Eyes, got {type(eyes).__name__}")
    if not isinstance(procedure, Procedure):
        raise TypeError(f"procedure: expected a Procedure, got {type(procedure).__name__}")
    arms, arrays, dt = _stack(paths)
    codes, metrics = _core.insertion_run(
        np.ascontiguousarray(eyes.values), arrays["axial_um"], arrays["commanded_um"], arrays["lateral_um"],
        arrays["roll_rate_rad_s"], dt_s=dt, **procedure.kwargs(),
    )
    return Outcomes(arms, np.asarray(codes, dtype=np.int64), np.asarray(metrics, dtype=np.float64))


@dataclass(frozen=True)
class Trace:
    """One insertion sample by sample: ``table`` (n, TRACE_COLUMNS), its mode and metrics."""

    arm: str
    eye: int
    mode: str
    metrics: dict[str, float]
    table: NDArray[np.float64]

    def column(self, name: str) -> NDArray[np.float64]:
        """Column ``name`` of the trace."""
        if name not in TRACE_COLUMNS:
            raise ValueError(f"name: expected one of {list(TRACE_COLUMNS)}, got {name!r}")
        out: NDArray[np.float64] = self.table[:, TRACE_COLUMNS.index(name)]
        return out


def trace(eyes: Eyes, eye: int, path: ArmPath, procedure: Procedure) -> Trace:
    """Eye ``eye`` of ``eyes`` through ``path``, sample by sample."""
    if not 0 <= eye < eyes.n:
        raise ValueError(f"eye: expected an index in [0, {eyes.n}), got {eye}")
    code, metrics, table = _core.insertion_trace(
        np.ascontiguousarray(eyes.values[eye]), path.axial_um, path.commanded_um, path.lateral_um, path.roll_rate_rad_s,
        dt_s=path.dt_s, **procedure.kwargs(),
    )
    return Trace(path.name, eye, MODES[int(code)], dict(zip(METRICS, map(float, metrics))), np.asarray(table))

