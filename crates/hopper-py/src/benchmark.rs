//! The generalisation benchmark's protocol from Python (`hopper.benchmark_protocol`): its
//! training and test terrains and perturbed starts, made by the core's
//! [`hopper_core::generalization::Protocol`], so a Python trainer or evaluator runs on the very
//! terrains `hopper study generalization` uses.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use hopper_core::generalization::{Protocol, TestTerrain, HEIGHT_BINS};

use crate::error::Result;
use crate::robot::Terrain;

/// The benchmark's protocol with training seeds `train_seeds` and test seeds `test_seeds`
/// (`(first, last)`, both included), obstacles up to `max_height_m` m (seed `s` gets up to
/// `(s mod 5 + 1) / 5` of it) and `max_cycles` motor cycles per episode; the other settings
/// are the benchmark's defaults. Returns a dict of `train_seeds`, `test_seeds` (lists of int),
/// `train_terrains`, `test_terrains` (lists of `Terrain`, in seed order), `test_records` (per
/// test terrain a dict of `seed`, `largest_obstacle_m`, `last_edge_m`), `start` (the terrain
/// episodes' start: a dict of `y0` m, `xdot0` m/s), `starts` (the perturbed starts on flat
/// ground: a list of `(y0, xdot0)`, `y0` outermost), `height_bins` (the benchmark's bins of
/// the largest obstacle: `(label_cm, lo_m, hi_m)`, a terrain in `[lo, hi)`; `0–3` pools the
/// first three), `max_height_m`, `max_cycles`, and
/// `protocol` (the protocol as JSON text, as the benchmark's document records it).
/// ValueError naming the field for a bad protocol (overlapping seeds, a height out of range).
#[pyfunction]
#[pyo3(signature = (train_seeds = (0, 99), test_seeds = (1000, 1099), max_height_m = 0.05, max_cycles = 50))]
pub fn benchmark_protocol<'py>(
    py: Python<'py>,
    train_seeds: (u64, u64),
    test_seeds: (u64, u64),
    max_height_m: f64,
    max_cycles: usize,
) -> Result<Bound<'py, PyDict>> {
    let protocol = Protocol {
        train_seeds: [train_seeds.0, train_seeds.1],
        test_seeds: [test_seeds.0, test_seeds.1],
        max_height: max_height_m,
        max_cycles,
        ..Protocol::default()
    };
    protocol.validate()?;
    let (train, test) =
        py.detach(|| Ok::<_, hopper_core::CoreError>((protocol.train_terrains()?, protocol.test_terrains()?)))?;
    let d = PyDict::new(py);
    let seeds = |[a, b]: [u64; 2]| (a..=b).collect::<Vec<u64>>();
    d.set_item("train_seeds", seeds(protocol.train_seeds))?;
    d.set_item("test_seeds", seeds(protocol.test_seeds))?;
    let mut test_records = Vec::with_capacity(test.len());
    for (seed, terrain) in seeds(protocol.test_seeds).into_iter().zip(&test) {
        let r = TestTerrain::of(seed, terrain);
        let rec = PyDict::new(py);
        rec.set_item("seed", r.seed)?;
        rec.set_item("largest_obstacle_m", r.largest_obstacle_m)?;
        rec.set_item("last_edge_m", r.last_edge_m)?;
        test_records.push(rec);
    }
    let wrap = |v: Vec<hopper_core::Terrain>| v.into_iter().map(|terrain| Terrain { terrain }).collect::<Vec<_>>();
    d.set_item("train_terrains", wrap(train))?;
    d.set_item("test_terrains", wrap(test))?;
    d.set_item("test_records", test_records)?;
    let start = PyDict::new(py);
    start.set_item("y0", protocol.start.y0)?;
    start.set_item("xdot0", protocol.start.xdot0)?;
    d.set_item("start", start)?;
    d.set_item("starts", protocol.starts())?;
    d.set_item("height_bins", HEIGHT_BINS.to_vec())?;
    d.set_item("max_height_m", protocol.max_height)?;
    d.set_item("max_cycles", protocol.max_cycles)?;
    d.set_item("protocol", hopper_core::report::to_json(&protocol))?;
    Ok(d)
}

/// Registers `benchmark_protocol`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(benchmark_protocol, m)?)
}
