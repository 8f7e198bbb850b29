#!/usr/bin/env bash
# Install demps with its test extras and run every test: the Rust core's
# unit and physics tests, then the Python suite (which includes a short run
# of every shipped case). Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet '.[test]'
cargo test --release --workspace --exclude demps-py
# Run from a neutral directory's view of the package: the installed one.
python3 -m pytest -q -p no:cacheprovider
