# Hand-written stubs of the native module ilcrot._core, checked by `python -m mypy.stubtest`.
# One section per area; keep each in step with crates/ilcrot_py/src/<area>.rs.

# pyo3 exports every registered name in __all__; keep this list in step with the sections below.
__all__ = [
    "__version__",
]

__version__: str

# --- kinematics (crates/ilcrot_py/src/kinematics.rs) -------------------------------------

# --- filters and dynamic ILC (crates/ilcrot_py/src/filters.rs) ---------------------------

# --- kinematic ILC (crates/ilcrot_py/src/kinematic_ilc.rs) -------------------------------

# --- OCT geometry (crates/ilcrot_py/src/oct.rs) ------------------------------------------
