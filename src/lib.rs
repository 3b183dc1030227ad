//! The workspace-level benchmarks live in `benches/`; the Python tests in `tests/python/`.
