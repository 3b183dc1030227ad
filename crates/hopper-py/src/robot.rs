//! `Robot` and `Terrain`: validated core values behind Python objects.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use hopper_core::terrain::Step;
use hopper_core::{report, RobotParams};

use crate::convert::{core_err, overrides, read_text};

/// The robot's parameters (every value of the paper's Table I and Appendix, and the
/// reconstruction's choices). `Robot(**overrides)` starts from the default preset.
#[pyclass(module = "hopper._hopper", frozen)]
#[derive(Clone)]
pub struct Robot {
    pub params: RobotParams,
}

#[pymethods]
impl Robot {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let base = RobotParams::preset(hopper_core::params::DEFAULT_PRESET).map_err(core_err)?;
        let params = base.with_overrides(&overrides(kwargs)?).map_err(core_err)?;
        Ok(Robot { params })
    }

    /// A named preset: "paper" or "calibrated".
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        Ok(Robot { params: RobotParams::preset(name).map_err(core_err)? })
    }

    /// Reads `robot.toml`: its keys override `preset` (None: the file's own `preset = NAME`,
    /// else the default preset), as `hopper --robot FILE [--preset NAME]` does.
    #[staticmethod]
    #[pyo3(signature = (path, preset = None))]
    fn from_toml(path: PathBuf, preset: Option<&str>) -> PyResult<Self> {
        let text = read_text(&path)?;
        let params = RobotParams::from_toml_over(preset, &text).map_err(|e| core_err(e).into_value_with_path(&path))?;
        Ok(Robot { params })
    }

    /// Parses `robot.toml` text over `preset`, as [`Robot::from_toml`] does.
    #[staticmethod]
    #[pyo3(signature = (text, preset = None))]
    fn from_toml_str(text: &str, preset: Option<&str>) -> PyResult<Self> {
        Ok(Robot { params: RobotParams::from_toml_over(preset, text).map_err(core_err)? })
    }

    /// A copy with some parameters changed: `robot.replace(mb=0.6)`.
    #[pyo3(signature = (**kwargs))]
    fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Robot { params: self.params.with_overrides(&overrides(kwargs)?).map_err(core_err)? })
    }

    /// Every parameter as JSON, grouped in sections as in `robot.toml`.
    fn to_json(&self) -> String {
        report::to_json(&self.params)
    }

    fn __repr__(&self) -> String {
        format!("Robot(name={:?})", self.params.name)
    }
}

/// Helps name the file in a parse error.
trait WithPath {
    fn into_value_with_path(self, path: &std::path::Path) -> PyErr;
}

impl WithPath for PyErr {
    fn into_value_with_path(self, path: &std::path::Path) -> PyErr {
        Python::attach(|py| {
            let msg = format!("{}: {}", path.display(), self.value(py));
            PyErr::from_type(self.get_type(py), msg)
        })
    }
}

/// Piecewise-constant ground: level 0, then steps `(x, height)` in m.
#[pyclass(module = "hopper._hopper", frozen)]
#[derive(Clone)]
pub struct Terrain {
    pub terrain: hopper_core::Terrain,
}

#[pymethods]
impl Terrain {
    /// Flat ground at height 0.
    #[staticmethod]
    fn flat() -> Self {
        Terrain { terrain: hopper_core::Terrain::flat() }
    }

    /// Steps `[(x, height), …]` in m: from each `x` on the ground is at `height`.
    #[staticmethod]
    #[pyo3(signature = (steps, name = "steps"))]
    fn steps(steps: Vec<(f64, f64)>, name: &str) -> PyResult<Self> {
        let steps = steps.into_iter().map(|(x, height)| Step { x, height }).collect();
        Ok(Terrain { terrain: hopper_core::Terrain::new(name, steps).map_err(core_err)? })
    }

    /// The paper's Fig. 7 course: three steps of `height` m at x = 0.6, 1.2, 1.8 m.
    #[staticmethod]
    fn three_steps(height: f64) -> PyResult<Self> {
        Ok(Terrain { terrain: hopper_core::Terrain::three_steps(height).map_err(core_err)? })
    }

    /// A terrain from the seeded generator, the same as `hopper terrain random` with the same
    /// settings: `kind` steps, stairs, pits, mixed or paper-steps; unset settings take the
    /// generator's defaults (docs/terrains in `hopper_core::terrain::RandomTerrain`).
    // Python keyword arguments, not a Rust API: the count is the user's interface.
    #[allow(clippy::too_many_arguments)]
    #[staticmethod]
    #[pyo3(signature = (seed = 0, kind = "mixed", count = None, max_height = None, min_gap = None, max_gap = None, start = None, height = None))]
    fn random(
        seed: u64,
        kind: &str,
        count: Option<usize>,
        max_height: Option<f64>,
        min_gap: Option<f64>,
        max_gap: Option<f64>,
        start: Option<f64>,
        height: Option<f64>,
    ) -> PyResult<Self> {
        use hopper_core::terrain::{RandomKind, RandomTerrain};
        let d = RandomTerrain::default();
        let spec = RandomTerrain {
            kind: RandomKind::parse(kind).map_err(core_err)?,
            count: count.unwrap_or(d.count),
            max_height: max_height.unwrap_or(d.max_height),
            min_gap: min_gap.unwrap_or(d.min_gap),
            max_gap: max_gap.unwrap_or(d.max_gap),
            start: start.unwrap_or(d.start),
            height: height.unwrap_or(d.height),
        };
        Ok(Terrain { terrain: spec.generate(seed).map_err(core_err)? })
    }

    /// The terrain as `terrain.toml` text (what `hopper terrain random --out` writes).
    fn to_toml(&self) -> String {
        self.terrain.to_toml_string()
    }

    /// Reads `terrain.toml`.
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Self> {
        let text = read_text(&path)?;
        let terrain =
            hopper_core::Terrain::from_toml_str(&text).map_err(|e| core_err(e).into_value_with_path(&path))?;
        Ok(Terrain { terrain })
    }

    /// Parses `terrain.toml` text.
    #[staticmethod]
    fn from_toml_str(text: &str) -> PyResult<Self> {
        Ok(Terrain { terrain: hopper_core::Terrain::from_toml_str(text).map_err(core_err)? })
    }

    /// Ground height under `x` (m), m.
    fn height(&self, x: f64) -> f64 {
        self.terrain.height(x)
    }

    /// The terrain as JSON.
    fn to_json(&self) -> String {
        report::to_json(&self.terrain)
    }

    fn __repr__(&self) -> String {
        format!("Terrain(name={:?}, steps={})", self.terrain.name, self.terrain.steps.len())
    }
}
