#!/usr/bin/env bash
# Runs every test of ilcrot on a fresh clone: formatting and lints, the Rust cores' tests
# (cargo test needs no Python), the Python package (built by maturin through pip), its stubs,
# its types (stubtest, mypy --strict), and pytest. Each step prints its name and, when it
# ends, its time. Benchmarks are separate: see BENCHMARKS.md.
set -euo pipefail
cd "$(dirname "$0")/.."
export PIP_DISABLE_PIP_VERSION_CHECK=1

started=$SECONDS
current=""
step_start=0
finish() {
    if [ -n "$current" ]; then
        printf '== %s: %ds\n' "$current" "$((SECONDS - step_start))" >&2
    fi
}
step() {
    finish
    current="$*"
    step_start=$SECONDS
    printf '\n== %s\n' "$current" >&2
}
trap 'status=$?; finish; printf "\n== %s after %ds in all\n" "$([ $status -eq 0 ] && echo "all tests passed" || echo "FAILED (status $status)")" "$((SECONDS - started))" >&2' EXIT

step "install ilcrot with its test dependencies (builds the Rust extension)"
python3 -m pip install --quiet ".[test]"

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy -D warnings (cores and bindings)"
cargo clippy --workspace --all-targets --quiet -- -D warnings

step "cargo test (pure cores)"
cargo test --quiet

step "cargo mutants --in-diff (the change's mutants in the cores; skipped when no core changed)"
bash scripts/mutants.sh diff

step "mypy.stubtest ilcrot._core"
python3 -m mypy.stubtest ilcrot._core

step "mypy --strict python/ilcrot"
python3 -m mypy --strict python/ilcrot

step "pytest"
python3 -m pytest -q
