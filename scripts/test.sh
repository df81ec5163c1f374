#!/usr/bin/env bash
# Runs every test of ilcrot on a fresh clone: formatting and lints, the Rust cores' tests
# (cargo test needs no Python), the Python package (built by maturin through pip), its stubs,
# and pytest. Benchmarks are separate: see BENCHMARKS.md.
set -euo pipefail
cd "$(dirname "$0")/.."
export PIP_DISABLE_PIP_VERSION_CHECK=1

step() { printf '\n== %s\n' "$*" >&2; }

step "install ilcrot with its test dependencies"
python3 -m pip install --quiet ".[test]"

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy -D warnings (cores and bindings)"
cargo clippy --workspace --all-targets --quiet -- -D warnings

step "cargo test (pure cores)"
cargo test --quiet

step "mypy.stubtest ilcrot._core"
python3 -m mypy.stubtest ilcrot._core

step "pytest"
python3 -m pytest -q
