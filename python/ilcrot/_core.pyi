# Hand-written stubs of the native module ilcrot._core, checked by `python -m mypy.stubtest`.
# One section per area; keep each in step with crates/ilcrot_py/src/<area>.rs.

# pyo3 exports every registered name in __all__; keep this list in step with the sections below.
__all__ = [
    "__version__",
    # kinematics
    "IRISS_HOME",
    "IRISS_TIP_DISTANCE_MM",
    "KinematicChain",
    "iriss_default_errors",
]

__version__: str

# --- kinematics (crates/ilcrot_py/src/kinematics.rs) -------------------------------------

import numpy as np
from typing import Any, final

from numpy.typing import NDArray

IRISS_HOME: tuple[float, float, float, float]
IRISS_TIP_DISTANCE_MM: float

def iriss_default_errors() -> dict[str, list[float] | float]: ...
@final
class KinematicChain:
    """A serial chain T(q) = base * prod(A_i M_i(s_i q_i + o_i) B_i) * tool (mm, rad)."""

    @staticmethod
    def from_dh(
        kinds: list[str],
        theta: list[float],
        d: list[float],
        a: list[float],
        alpha: list[float],
        modified: bool,
        base: NDArray[np.float64],
        tool: NDArray[np.float64],
    ) -> KinematicChain: ...
    @staticmethod
    def from_links(
        kinds: list[str],
        before: NDArray[np.float64],
        after: NDArray[np.float64],
        scale: list[float],
        offset: list[float],
        base: NDArray[np.float64],
        tool: NDArray[np.float64],
    ) -> KinematicChain: ...
    @staticmethod
    def iriss(tip_distance_mm: float, errors: dict[str, Any] | None = None) -> KinematicChain: ...
    @property
    def n_joints(self) -> int: ...
    @property
    def joint_types(self) -> list[str]: ...
    def poses(self, q: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def tips(self, q: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def jacobians(
        self, q: NDArray[np.float64], central: bool = False, step: list[float] | None = None
    ) -> NDArray[np.float64]: ...
    def tips_jacobians(
        self, q: NDArray[np.float64], central: bool = False, step: list[float] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    def roll_excursion(self, q: NDArray[np.float64], joint: int, range_rad: float) -> NDArray[np.float64]: ...

# --- filters and dynamic ILC (crates/ilcrot_py/src/filters.rs) ---------------------------

# --- kinematic ILC (crates/ilcrot_py/src/kinematic_ilc.rs) -------------------------------

# --- OCT geometry (crates/ilcrot_py/src/oct.rs) ------------------------------------------
