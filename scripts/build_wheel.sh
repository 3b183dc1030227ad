#!/usr/bin/env bash
# Builds the Python wheel (abi3: one wheel for every CPython >= 3.9 on this platform) into dist/.
# It holds the module `hopper` and the `hopper` command (the same clap CLI, compiled into the
# extension). Uses the workspace's target folder, so a build after `cargo build --release` reuses
# its compiled dependencies. Needs maturin (pip install maturin).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-dist}"
rm -f "$out"/hopper_sim-*.whl
maturin build --release --quiet -m crates/hopper-py/Cargo.toml --out "$out"
ls "$out"/hopper_sim-*.whl
