#!/usr/bin/env bash
# The full test suite, from a fresh machine: installs gzmp (one release build of the
# extension) with its test dependencies, then runs the Rust and Python checks and tests.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "install gzmp with test dependencies (builds the Rust extension)"
python -m pip install --quiet --upgrade ".[test]"

step "cargo fmt --check"
cargo fmt --all -- --check
step "cargo clippy (core, and with the python feature)"
cargo clippy --all-targets -- -D warnings
cargo clippy --features python --lib -- -D warnings
step "cargo test"
cargo test

step "ruff"
ruff check python tests benches scripts
ruff format --check python tests benches scripts
step "stubtest gzmp._gzmp against _gzmp.pyi"
python -m mypy.stubtest gzmp._gzmp

step "pytest"
python -m pytest
