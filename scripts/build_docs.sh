#!/usr/bin/env bash
# API docs: the crates' (cargo doc, every public item documented and every intra-doc link
# resolved, or it fails) into target/doc/, and the Python module's (pdoc over the docstrings and
# the compiled module's .pyi, warnings and broken cross-references fail it) into
# target/doc/python/. The Python half needs `hopper` installed with pdoc (the test extra).
set -euo pipefail
cd "$(dirname "$0")/.."
RUSTDOCFLAGS="-D warnings -D missing_docs" cargo doc --no-deps --workspace --quiet
echo "target/doc/hopper_core/index.html"
"${PYTHON:-python3}" scripts/python_docs.py target/doc/python
