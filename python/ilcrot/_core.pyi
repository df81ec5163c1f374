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
    "rotation_from_rotvec",
    # filters and dynamic ILC
    "convergence_certificate",
    "fir_from_step",
    "ilc_update",
    "norm_optimal_step",
    "phase_only_filter",
    "zero_phase_lowpass",
    # servo simulation, saturation projection, path error
    "path_error",
    "project_limits",
    "servo_discretise",
    "servo_simulate",
    # kinematic ILC
    "KinematicUpdate",
    "convergence_contraction",
    "dls_inverse_batch",
    "interpolate_table",
    "jacobian_correction",
    "kinematic_update",
    # safety envelope of the kinematic ILC
    "limit_step",
    "row_fit",
    # oct
    "Cylinder",
    "DegenerateFit",
    "Rigid",
    "TipResult",
    "ToolNotFound",
    "oct_extract_tip",
    "oct_fit_cylinder",
    "oct_pca",
    "oct_register",
    "oct_register_oct_to_robot",
    "oct_simulate_volume",
    # identification
    "IdentifiedModel",
    "identify_iriss",
    "nominal_model",
    # insertion model
    "insertion_columns",
    "insertion_run",
    "insertion_trace",
]

__version__: str

# --- kinematics (crates/ilcrot_py/src/kinematics.rs) -------------------------------------

import numpy as np
from typing import Any, final

from numpy.typing import NDArray

IRISS_HOME: tuple[float, float, float, float]
IRISS_TIP_DISTANCE_MM: float

def iriss_default_errors() -> dict[str, list[float] | float]: ...
def rotation_from_rotvec(rotvec: NDArray[np.float64]) -> NDArray[np.float64]: ...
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
from numpy.typing import ArrayLike

def fir_from_step(g: ArrayLike, taps: int, window: str | None = None) -> NDArray[np.float64]: ...
def phase_only_filter(e: ArrayLike, h: ArrayLike) -> NDArray[np.float64]: ...
def zero_phase_lowpass(
    x: ArrayLike, cutoff_hz: float, fs_hz: float, order: int = 2
) -> NDArray[np.float64]: ...
def ilc_update(
    u: ArrayLike,
    e: ArrayLike,
    h: ArrayLike,
    gain: float = 1.0,
    cutoff_hz: float | None = None,
    fs_hz: float | None = None,
    order: int = 2,
) -> NDArray[np.float64]: ...
def norm_optimal_step(e: ArrayLike, h: ArrayLike, rho: float) -> NDArray[np.float64]: ...
def convergence_certificate(
    h: ArrayLike,
    g_plant: ArrayLike,
    gain: float,
    method: str,
    rho: float,
    cutoff_hz: float | None,
    fs_hz: float,
    order: int,
    n_freq: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]: ...

# --- servo, saturation, path error (crates/ilcrot_py/src/dynamic.rs) ----------------------
def servo_simulate(
    u: ArrayLike,
    natural_freq_hz: ArrayLike,
    damping: ArrayLike,
    delay_samples: ArrayLike,
    rate_limit: ArrayLike,
    position_min: ArrayLike,
    position_max: ArrayLike,
    friction: ArrayLike,
    stiction: ArrayLike,
    backlash: ArrayLike,
    fs_hz: float,
    nonlinear: bool = True,
    start: ArrayLike | None = None,
) -> NDArray[np.float64]: ...
def servo_discretise(
    natural_freq_hz: float, damping: float, fs_hz: float, fraction: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]: ...
def project_limits(
    u: ArrayLike, position_min: ArrayLike, position_max: ArrayLike, max_step: ArrayLike
) -> NDArray[np.float64]: ...
def path_error(desired: ArrayLike, actual: ArrayLike) -> NDArray[np.float64]: ...

# --- kinematic ILC (crates/ilcrot_py/src/kinematic_ilc.rs) -------------------------------

@final
class KinematicUpdate:
    """Every grid point's kinematic ILC update (arrays over points)."""

    @property
    def q(self) -> NDArray[np.float64]: ...
    @property
    def dq(self) -> NDArray[np.float64]: ...
    @property
    def gain(self) -> NDArray[np.float64]: ...
    @property
    def condition(self) -> NDArray[np.float64]: ...
    @property
    def damping(self) -> NDArray[np.float64]: ...
    @property
    def inner_iterations(self) -> NDArray[np.uint64]: ...
    @property
    def residual_mm(self) -> NDArray[np.float64]: ...
    @property
    def converged(self) -> NDArray[np.bool_]: ...

def kinematic_update(
    robot: KinematicChain,
    q: NDArray[np.float64],
    error_mm: NDArray[np.float64],
    learning_gain: float,
    central: bool = True,
    step: list[float] | None = None,
    condition_limit: float | None = None,
    damping: float | None = None,
    tolerance_mm: float | None = None,
    max_inner_iterations: int | None = None,
    correction: NDArray[np.float64] | None = None,
) -> KinematicUpdate: ...
def jacobian_correction(
    dq: NDArray[np.float64],
    residual_mm: NDArray[np.float64],
    weights: NDArray[np.float64],
    scale: NDArray[np.float64],
    regularization_mm2: float,
    excitation_floor_mm2: float,
) -> NDArray[np.float64]: ...
def convergence_contraction(j_star: NDArray[np.float64], gain: NDArray[np.float64]) -> NDArray[np.float64]: ...
def dls_inverse_batch(
    j: NDArray[np.float64], condition_limit: float | None = None, damping: float | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]: ...
def interpolate_table(
    depth_nodes_mm: list[float],
    roll_nodes_rad: list[float],
    values: NDArray[np.float64],
    depth_mm: NDArray[np.float64],
    roll_rad: NDArray[np.float64],
    hermite: bool = False,
) -> NDArray[np.float64]: ...

# --- safety envelope of the kinematic ILC (crates/ilcrot_py/src/envelope.rs) ------------
def row_fit(
    roll_rad: NDArray[np.float64], tips: NDArray[np.float64], valid: NDArray[np.bool_], noise_mm: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None: ...
def limit_step(
    q: NDArray[np.float64],
    q_new: NDArray[np.float64],
    jac: NDArray[np.float64],
    joint_min: list[float],
    joint_max: list[float],
    max_step: list[float],
    max_tip_step_mm: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]: ...

# --- OCT geometry (crates/ilcrot_py/src/oct.rs) ------------------------------------------

from typing import final

class ToolNotFound(ValueError): ...
class DegenerateFit(ValueError): ...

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
    @property
    def shadow_fraction(self) -> float: ...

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
    volume: NDArray[np.float32] | NDArray[np.uint8] | NDArray[np.uint16],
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
    shape: tuple[int, int, int],
    voxel_um: tuple[float, float, float],
    seed: int,
    params: dict[str, float],
    as_uint8: bool = False,
) -> NDArray[np.float32] | NDArray[np.uint8]: ...

# --- identification (crates/ilcrot_py/src/identify.rs) ----------------------------------

@final
class IdentifiedModel:
    """An identified (or nominal) IRISS error model with its uncertainty."""

    @property
    def theta(self) -> NDArray[np.float64]: ...
    @property
    def names(self) -> list[str]: ...
    @property
    def units(self) -> list[str]: ...
    @property
    def typical(self) -> NDArray[np.float64]: ...
    @property
    def covariance(self) -> NDArray[np.float64]: ...
    @property
    def information(self) -> NDArray[np.float64]: ...
    @property
    def residuals_mm(self) -> NDArray[np.float64]: ...
    @property
    def weights(self) -> NDArray[np.float64]: ...
    @property
    def noise_mm(self) -> NDArray[np.float64]: ...
    @property
    def singular_values(self) -> NDArray[np.float64]: ...
    @property
    def directions(self) -> NDArray[np.float64]: ...
    @property
    def effective_params(self) -> float: ...
    @property
    def iterations(self) -> int: ...
    @property
    def converged(self) -> bool: ...
    @property
    def cost(self) -> float: ...
    @property
    def prior_scale(self) -> float: ...
    @property
    def tip_distance_mm(self) -> float: ...
    @property
    def registration(self) -> bool: ...
    @property
    def drift(self) -> bool: ...
    def errors(self) -> dict[str, list[float] | float]: ...
    def predict(self, q: NDArray[np.float64], time: NDArray[np.float64] | None = None) -> NDArray[np.float64]: ...
    def table_uncertainty(
        self, q_table: NDArray[np.float64], q_ref: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], float, float, NDArray[np.float64]]: ...
    def design(
        self,
        candidates: NDArray[np.float64],
        k: int,
        criterion: str = "d_optimal",
        time: NDArray[np.float64] | None = None,
        available: list[bool] | None = None,
        repeats: bool = False,
        table_weight: NDArray[np.float64] | None = None,
        noise_mm: list[float] | None = None,
    ) -> tuple[NDArray[np.uint64], NDArray[np.float64]]: ...

def identify_iriss(
    q: NDArray[np.float64],
    tips_mm: NDArray[np.float64],
    time: NDArray[np.float64] | None = None,
    *,
    tip_distance_mm: float,
    registration: bool,
    drift: bool,
    loss: str,
    loss_parameter: float | None = None,
    prior_scale: float,
    max_iterations: int | None = None,
    tolerance: float | None = None,
    per_axis_noise: bool | None = None,
    min_noise_mm: float | None = None,
    start: list[float] | None = None,
) -> IdentifiedModel: ...
def nominal_model(
    noise_mm: list[float],
    *,
    tip_distance_mm: float,
    registration: bool,
    drift: bool,
    prior_scale: float,
) -> IdentifiedModel: ...

# --- insertion model (crates/insertion) -------------------------------------------------------
def insertion_columns() -> dict[str, list[str]]: ...
def insertion_run(
    eyes: NDArray[np.float64],
    axial_um: NDArray[np.float64],
    commanded_um: NDArray[np.float64],
    lateral_um: NDArray[np.float64],
    roll_rate_rad_s: NDArray[np.float64],
    *,
    dt_s: float,
    tip_radius_um: float,
    slicing_share: float,
    karnopp_band_um_s: float,
    stop_latency_s: float,
    overtravel_um: float,
) -> tuple[NDArray[np.int64], NDArray[np.float64]]: ...
def insertion_trace(
    eye: NDArray[np.float64],
    axial_um: NDArray[np.float64],
    commanded_um: NDArray[np.float64],
    lateral_um: NDArray[np.float64],
    roll_rate_rad_s: NDArray[np.float64],
    *,
    dt_s: float,
    tip_radius_um: float,
    slicing_share: float,
    karnopp_band_um_s: float,
    stop_latency_s: float,
    overtravel_um: float,
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]: ...
