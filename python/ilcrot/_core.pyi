# Hand-written stubs of the native module ilcrot._core, checked by `python -m mypy.stubtest`.
# One section per area; keep each in step with crates/ilcrot_py/src/<area>.rs.

__all__: list[str]
__version__: str

# --- kinematics (crates/ilcrot_py/src/kinematics.rs) -------------------------------------

# --- filters and dynamic ILC (crates/ilcrot_py/src/filters.rs) ---------------------------

# --- kinematic ILC (crates/ilcrot_py/src/kinematic_ilc.rs) -------------------------------

# --- OCT geometry (crates/ilcrot_py/src/oct.rs) ------------------------------------------
