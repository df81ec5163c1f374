# Hand-written stubs of the native module ilcrot._core, checked by `python -m mypy.stubtest`.
# One section per area; keep each in step with crates/ilcrot_py/src/<area>.rs.

# pyo3 exports every registered name in __all__; keep this list in step with the sections below.
__all__ = [
    "__version__",
    # oct
    "Cylinder",
    "Rigid",
    "TipResult",
    "ToolNotFound",
    "oct_extract_tip",
    "oct_fit_cylinder",
    "oct_pca",
    "oct_register",
    "oct_register_oct_to_robot",
    "oct_simulate_volume",
]

__version__: str

# --- kinematics (crates/ilcrot_py/src/kinematics.rs) -------------------------------------

# --- filters and dynamic ILC (crates/ilcrot_py/src/filters.rs) ---------------------------

# --- kinematic ILC (crates/ilcrot_py/src/kinematic_ilc.rs) -------------------------------

# --- OCT geometry (crates/ilcrot_py/src/oct.rs) ------------------------------------------

import numpy as np
from typing import final
from numpy.typing import NDArray

class ToolNotFound(ValueError): ...

@final
class TipResult:
    @property
    def tip_um(self) -> NDArray[np.float64]: ...
    @property
    def axis(self) -> NDArray[np.float64]: ...
    @property
    def radius_um(self) -> float: ...
    @property
    def n_points(self) -> int: ...
    @property
    def residual_um(self) -> float: ...
    @property
    def inlier_fraction(self) -> float: ...
    @property
    def threshold(self) -> float: ...
    @property
    def noise_floor(self) -> float: ...
    @property
    def noise_spread(self) -> float: ...
    @property
    def arc_deg(self) -> float: ...
    @property
    def length_um(self) -> float: ...
    @property
    def n_components(self) -> int: ...
    @property
    def component_fraction(self) -> float: ...
    @property
    def shaft_at_boundary(self) -> bool: ...

@final
class Cylinder:
    @property
    def point(self) -> NDArray[np.float64]: ...
    @property
    def axis(self) -> NDArray[np.float64]: ...
    @property
    def radius(self) -> float: ...
    @property
    def rms(self) -> float: ...
    @property
    def scale(self) -> float: ...
    @property
    def inliers(self) -> NDArray[np.bool_]: ...
    @property
    def arc_deg(self) -> float: ...

@final
class Rigid:
    @property
    def rotation(self) -> NDArray[np.float64]: ...
    @property
    def translation(self) -> NDArray[np.float64]: ...
    @property
    def rms(self) -> float: ...
    @property
    def scale(self) -> float: ...
    def apply(self, points: NDArray[np.float64]) -> NDArray[np.float64]: ...

def oct_extract_tip(
    volume: NDArray[np.float32],
    voxel_um: tuple[float, float, float],
    threshold: float | None = None,
    radius_prior_um: tuple[float, float] | None = None,
) -> TipResult: ...
def oct_fit_cylinder(
    points: NDArray[np.float64],
    radius_prior: tuple[float, float] | None = None,
    axis_hint: tuple[float, float, float] | None = None,
) -> Cylinder: ...
def oct_pca(
    points: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]: ...
def oct_register(src: NDArray[np.float64], dst: NDArray[np.float64]) -> Rigid: ...
def oct_register_oct_to_robot(
    points_um: NDArray[np.float64], points_mm: NDArray[np.float64]
) -> Rigid: ...
def oct_simulate_volume(
    tip_um: tuple[float, float, float],
    axis: tuple[float, float, float],
    radius_um: float,
    shape: tuple[int, int, int],
    voxel_um: tuple[float, float, float],
    seed: int,
    bevel_deg: float,
    bevel_roll_deg: float,
    tissue_gain: float,
    tool_gain: float,
    tissue_surface_um: float | None,
    noise_floor_db: float,
    tool_db: float,
    tissue_db: float,
    center_nm: float,
    bandwidth_nm: float,
    tool_diffuse_fraction: float,
    curvature_radius_um: float,
    attenuation_per_mm: float,
) -> NDArray[np.float32]: ...
