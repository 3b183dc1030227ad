#!/usr/bin/env bash
# Runs every test: formatting and lints (rustfmt, clippy, ruff), the API docs (cargo doc), the
# Rust unit and end-to-end tests, then the wheel (module and `hopper` command) built from source
# into a fresh virtual environment and its pytest suite.
set -euo pipefail
cd "$(dirname "$0")/.."

cargo fmt --all -- --check
cargo clippy --workspace --all-targets --quiet -- -D warnings
# API docs: every public item documented, every intra-doc link resolved (the Python half is
# tests/python/test_api_docs.py).
RUSTDOCFLAGS="-D warnings -D missing_docs" cargo doc --no-deps --workspace --quiet
# cargo-nextest: every test in its own process, under the time limit of .config/nextest.toml.
cargo nextest --version >/dev/null 2>&1 || cargo install --locked --quiet cargo-nextest
cargo nextest run --workspace --cargo-quiet --status-level slow

venv="${HOPPER_VENV:-target/test-venv}"
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --upgrade pip
"$venv/bin/pip" install --quiet maturin ruff
# Python lints (ruff.toml) over the module, tests, benches, scripts and examples.
"$venv/bin/ruff" check .
# The wheel users install, built once in release (reusing target/): the module and the `hopper`
# console script. The suite runs on it, and tests/python/test_wheel.py installs it again into a
# fresh venv with no cargo on PATH.
venv_bin="$(cd "$venv/bin" && pwd)"
PATH="$venv_bin:$PATH" scripts/build_wheel.sh dist
wheel="$(ls "$PWD"/dist/hopper_sim-*.whl)"
"$venv/bin/pip" install --quiet "$wheel[test,gym]"
# The suite calls the cargo-built CLI too (the console script must match it): build it once in release.
cargo build --release --quiet -p hopper-cli
HOPPER_WHEEL="$wheel" HOPPER_BIN="$PWD/target/release/hopper" "$venv/bin/python" -m pytest -q tests/python benches/peers
